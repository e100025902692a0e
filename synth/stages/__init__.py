"""The funnel's stages, cheapest first."""

from synth.stages.base import Candidate, Context, PerCandidateStage, Stage, Verdict
from synth.stages.kinematics import KinematicsStage
from synth.stages.path import PathStage
from synth.stages.reach import ReachStage
from synth.stages.static import StaticStage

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
