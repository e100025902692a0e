"""synth: task-driven configuration synthesis of modular robot manipulators."""

from synth._version import __version__
from synth.exceptions import (
    CompositionError,
    LibraryError,
    MissingDependencyError,
    MissingExtraError,
    ModelError,
    ModuleError,
    ResultsError,
    SchedulerError,
    SynthError,
    TaskError,
    VerificationError,
    WorkerError,
)
from synth.funnel.best import SearchReport
from synth.funnel.synthesis import SynthesisResult, funnel_stages, synthesize
from synth.io.ranking import rank_results
from synth.io.recheck import RecheckReport, recheck_results
from synth.io.results import Record, StageSummary, read_records, read_summary
from synth.model.assembly import assemble_urdf
from synth.model.composition import Composition, Enumeration, count_compositions, parse_composition
from synth.model.costs import Objective, Ranked, Term
from synth.model.library import ModuleLibrary, load_library
from synth.model.module import JointSpec, ModuleSpec, parse_module
from synth.model.targets import IKSettings, Target
from synth.model.task import PlannerSettings, Sphere, Task, Waypoint
from synth.physics.collision import CollisionModel, Contact, Obstacle
from synth.physics.path import JointPath
from synth.physics.robot import Robot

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
    "SchedulerError",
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
    "WorkerError",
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
