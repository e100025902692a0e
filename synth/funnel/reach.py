"""Stage 1, reach: the chain must be long enough for the start and the goal (eq. 3)."""

from __future__ import annotations

from synth.funnel.stage import Candidate, Context, PerCandidateStage, Verdict
from synth.model.task import Task


class ReachStage(PerCandidateStage):
    """``l >= |P - P_b|`` for P = P_s and P_g, prismatic joints at their maximum (no model)."""

    name = "reach"
    batched = True
    title = "generation: length"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        length = candidate.composition.reach_length
        for label, distance in (("start", task.distance_to_start), ("goal", task.distance_to_goal)):
            if length < distance:
                return Verdict(
                    False,
                    f"reach: length l = {length:.3f} m < {distance:.3f} m from "
                    f"the base to the {label}",
                    candidate,
                )
        return Verdict(True, "", candidate.but(data={"reach_length": round(length, 9)}))
