"""The funnel: the stages (cheapest first), the executors and `synthesize()`."""

from synth.funnel.kinematics import KinematicsStage
from synth.funnel.path import PathStage
from synth.funnel.reach import ReachStage
from synth.funnel.stage import Candidate, Context, PerCandidateStage, Stage, Verdict
from synth.funnel.static import StaticStage

__all__ = [
    "Candidate",
    "Context",
    "KinematicsStage",
    "PathStage",
    "PerCandidateStage",
    "ReachStage",
    "Stage",
    "StaticStage",
    "Verdict",
]
