"""Stage 3, static: the joints must hold the payload at the start and at the goal (eqs. 4-5)."""

from __future__ import annotations

import numpy as np

from synth.robot import Robot
from synth.stages.base import (
    LIMIT_RTOL,
    Candidate,
    Context,
    PerCandidateStage,
    Verdict,
    torque_ratio,
    unit,
)
from synth.task import Task


def holding_torques(robot: Robot, task: Task, q: np.ndarray) -> np.ndarray:
    """Joint torques/forces [N m | N] that hold the task's payload at q (base frame)."""
    force, moment, gravity = task.load_base
    return robot.static_torques(q, force, moment, gravity=gravity)


def describe_excess(robot: Robot, tau: np.ndarray, where: str) -> str:
    """'joint 3 needs 97.4 N m > 80 N m at the goal' for the most overloaded joint."""
    ratio = torque_ratio(tau, robot.effort)
    j = int(np.argmax(ratio))
    u = unit(robot, j)
    need, limit = abs(float(tau[j])), float(robot.effort[j])
    digits = 1
    while digits < 9 and f"{need:.{digits}f}" == f"{limit:.{digits}f}":
        digits += 1
    return f"joint {j + 1} needs {need:.{digits}f} {u} > {limit:g} {u} {where}"


class StaticStage(PerCandidateStage):
    """Keeps the IK solutions with |tau| <= tau_max at start and goal; needs one of each."""

    name = "static"
    chunk = 64
    title = "generation: static"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        robot = context.robot(candidate.composition)
        kept: dict[str, list[np.ndarray]] = {"start": [], "goal": []}
        margins: dict[str, float] = {}
        for label, solutions in (("start", candidate.q_start), ("goal", candidate.q_goal)):
            worst: tuple[float, np.ndarray] | None = None
            for q in solutions:
                tau = holding_torques(robot, task, q)
                peak = float(np.max(torque_ratio(tau, robot.effort)))
                if peak <= 1.0 + LIMIT_RTOL:
                    kept[label].append(q)
                if worst is None or peak < worst[0]:
                    worst = (peak, tau)
            assert worst is not None, "the kinematics stage passes only candidates with solutions"
            margins[label] = worst[0]
            if not kept[label]:
                where = f"at the {label} (least loaded of {len(solutions)} IK solutions)"
                return Verdict(
                    False, "static: " + describe_excess(robot, worst[1], where), candidate
                )
        return Verdict(
            True,
            "",
            candidate.but(
                q_start=tuple(kept["start"]),
                q_goal=tuple(kept["goal"]),
                data={"static_peak_ratio": {k: round(v, 6) for k, v in margins.items()}},
            ),
        )
