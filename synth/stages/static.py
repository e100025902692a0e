"""Stage 3, static: the joints must hold the payload at the start and at the goal (eqs. 4-5).

A redundant chain reaches a target with many configurations, and the load on its joints
differs between them. The IK solutions come from random seeds, so when none of them holds
the payload the stage does not give up: it moves the least loaded ones along the null space of
the TCP Jacobian, down the gradient of a smooth maximum of the joints' load ratios (two
Gauss-Newton steps after each move keep the TCP on the target, a final IK solve brings it
within the tolerance), until one holds or the descent stalls.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from synth.ik import IKSettings, Target, distinct, joint_variables, solve_from, verify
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


def holds_payload(robot: Robot, task: Task, q: np.ndarray) -> bool:
    """|tau_i| <= tau_max_i for every joint at q (eq. 5's test, relative tolerance 1e-9)."""
    tau = holding_torques(robot, task, q)
    return bool(np.all(np.abs(tau) <= robot.effort * (1.0 + LIMIT_RTOL)))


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


RELIEF_TRIES = 2
"""Least loaded IK solutions per target that the null-space descent starts from."""
RELIEF_STEPS = 30
"""Most descent steps per start."""


def _load(robot: Robot, task: Task, q: np.ndarray) -> tuple[float, float]:
    """(smooth maximum (sum r^8)^(1/8), maximum) of the load ratios |tau_i| / tau_max_i."""
    ratio = torque_ratio(holding_torques(robot, task, q), robot.effort)
    return float(np.sum(ratio**8) ** 0.125), float(ratio.max())


def relieve(
    robot: Robot, task: Task, target: Target, settings: IKSettings, q0: np.ndarray
) -> np.ndarray | None:
    """A configuration at the target whose joints hold the payload, found from q0 by descent
    in the null space of the TCP Jacobian; None when the descent stalls first."""
    rows = 3 if target.rotation is None else 6
    var = joint_variables(robot)
    q = np.asarray(q0, dtype=float)
    smooth, peak = _load(robot, task, q)
    step, stalled = 0.3, 0
    for _ in range(RELIEF_STEPS):
        if peak <= 1.0 + LIMIT_RTOL:
            break
        eps = np.where(q + 1e-6 <= robot.upper, 1e-6, -1e-6)
        gradient = np.array(
            [(_load(robot, task, q + e)[0] - smooth) / e[j] for j, e in enumerate(np.diag(eps))]
        )
        J = robot.jacobian(q)[:rows]
        N = np.eye(robot.nq) - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(rows), J)
        direction = -N @ gradient
        size = float(np.max(np.abs(direction)))
        if size < 1e-12:
            break
        for alpha in (step, step / 4, step / 16):
            moved = _back_on_target(robot, target, var.wrap(q + alpha * direction / size), rows)
            s, p = _load(robot, task, moved)
            if s < smooth:
                stalled = stalled + 1 if s > smooth * (1.0 - 1e-3) else 0
                q, smooth, peak, step = moved, s, p, min(0.5, 2 * alpha)
                break
        else:
            break
        if stalled >= 3:
            break
    if peak > 1.0 + LIMIT_RTOL:
        return None
    q, _, _, ok = solve_from(robot, target, q, settings)  # to the IK tolerance
    holds = _load(robot, task, q)[1] <= 1.0 + LIMIT_RTOL
    return q if ok and holds and verify(robot, target, q, settings)[0] else None


def _back_on_target(robot: Robot, target: Target, q: np.ndarray, rows: int) -> np.ndarray:
    """Two Gauss-Newton steps towards the target (a null-space step drifts to second order),
    clipped into the limits."""
    for _ in range(2):
        J = robot.jacobian(q)[:rows]
        pose = robot.tcp_pose(q)
        e = target.position - pose[:3, 3]
        if rows == 6:
            assert target.rotation is not None
            e = np.concatenate([e, pin.log3(target.rotation @ pose[:3, :3].T)])
        q = np.clip(
            q + J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(rows), e), robot.lower, robot.upper
        )
    return q


class StaticStage(PerCandidateStage):
    """Keeps the IK solutions with |tau| <= tau_max at start and goal; needs one of each."""

    name = "static"
    chunk = 64
    title = "generation: static"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        robot = context.robot(candidate.composition)
        kept: dict[str, list[np.ndarray]] = {"start": [], "goal": []}
        margins: dict[str, float] = {}
        relieved = 0
        for label, solutions in (("start", candidate.q_start), ("goal", candidate.q_goal)):
            loads = []
            for q in solutions:
                tau = holding_torques(robot, task, q)
                peak = float(np.max(torque_ratio(tau, robot.effort)))
                if peak <= 1.0 + LIMIT_RTOL:
                    kept[label].append(q)
                loads.append((peak, tau, q))
            assert loads, "the kinematics stage passes only candidates with solutions"
            loads.sort(key=lambda item: item[0])
            worst = loads[0]
            if not kept[label]:
                waypoint = task.start if label == "start" else task.goal
                for _, _, q in loads[:RELIEF_TRIES]:
                    found = relieve(
                        robot, task, task.target(waypoint), task.ik_settings(waypoint), q
                    )
                    if found is not None and distinct(kept[label], found):
                        kept[label].append(found)
                        relieved += 1
                        break
            margins[label] = worst[0]
            if not kept[label]:
                where = (
                    f"at the {label} (least loaded of {len(solutions)} IK solutions; no "
                    "null-space move relieves it)"
                )
                return Verdict(
                    False, "static: " + describe_excess(robot, worst[1], where), candidate
                )
        return Verdict(
            True,
            "",
            candidate.but(
                q_start=tuple(kept["start"]),
                q_goal=tuple(kept["goal"]),
                data={
                    "static_peak_ratio": {k: round(v, 6) for k, v in margins.items()},
                    "static_relieved": relieved,
                },
            ),
        )
