"""Stage 1, reach: the chain must be long enough for every goal (eq. 3)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.model.task import Task
from synth.physics.problem import goal_labels


class ReachStage(Stage):
    """``l >= |P - P_b|`` for every goal P (P_s and P_g in the paper), prismatic joints at their
    maximum (no model)."""

    name = "reach"
    batched = True
    title = "generation: length"

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        labels = goal_labels(task)
        goals = [
            (f"the {label}" if label in ("start", "goal") else label, _distance(task, w.position))
            for label, w in zip(labels, task.waypoints, strict=True)
        ]
        return [self._one(c, goals) for c in candidates]

    @staticmethod
    def _one(candidate: Candidate, goals: list[tuple[str, float]]) -> Verdict:
        length = candidate.composition.reach_length
        for called, distance in goals:
            if length < distance:
                return Verdict(
                    False,
                    f"reach: length l = {length:.3f} m < {distance:.3f} m from the base "
                    f"to {called}",
                    candidate,
                )
        return Verdict(True, "", candidate.but(data={"reach_length": round(length, 9)}))


def _distance(task: Task, position: tuple[float, float, float]) -> float:
    """|P - P_b| [m]."""
    return float(np.linalg.norm(np.subtract(position, task.base_position)))
