"""synth: task-driven configuration synthesis of modular robot manipulators."""

from synth._version import __version__
from synth.assembly import assemble_urdf
from synth.best import SearchReport
from synth.collision import CollisionModel, Contact, Obstacle
from synth.composition import Composition, Enumeration, count_compositions, parse_composition
from synth.costs import Objective, Ranked, Term
from synth.exceptions import (
    CompositionError,
    LibraryError,
    MissingDependencyError,
    MissingExtraError,
    ModelError,
    ModuleError,
    ResultsError,
    SynthError,
    TaskError,
    VerificationError,
)
from synth.ik import IKSettings, Target
from synth.library import ModuleLibrary, load_library
from synth.module import JointSpec, ModuleSpec, parse_module
from synth.path import JointPath
from synth.ranking import rank_results
from synth.recheck import RecheckReport, recheck_results
from synth.results import Record, StageSummary, read_records, read_summary
from synth.robot import Robot
from synth.synthesis import SynthesisResult, funnel_stages, synthesize
from synth.task import PlannerSettings, Sphere, Task, Waypoint

__all__ = [
    "CollisionModel",
    "Composition",
    "CompositionError",
    "Contact",
    "Enumeration",
    "IKSettings",
    "JointPath",
    "JointSpec",
    "LibraryError",
    "MissingDependencyError",
    "MissingExtraError",
    "ModelError",
    "ModuleError",
    "ModuleLibrary",
    "ModuleSpec",
    "Objective",
    "Obstacle",
    "PlannerSettings",
    "Ranked",
    "RecheckReport",
    "Record",
    "ResultsError",
    "Robot",
    "SearchReport",
    "Sphere",
    "StageSummary",
    "SynthError",
    "SynthesisResult",
    "Target",
    "Task",
    "TaskError",
    "Term",
    "VerificationError",
    "Waypoint",
    "__version__",
    "assemble_urdf",
    "count_compositions",
    "funnel_stages",
    "load_library",
    "parse_composition",
    "parse_module",
    "rank_results",
    "read_records",
    "read_summary",
    "recheck_results",
    "synthesize",
]
