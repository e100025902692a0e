"""The kinematics stage at a target with an orientation: the position and orientation screen
after the position screen, and the reason when it finds nothing.

For the candidates whose position some seed reached, :func:`screen_oriented` runs
:func:`synth.physics.ik.solve_batch_pose` (batched over all of them) from each seed's position
iterate and from the seed itself, 2 S starts per candidate; the stage then checks the
converged ones on the URDF with the same orientation test
(:func:`synth.model.targets.orientation_within`). For a candidate with none, a :class:`Turn`
keeps what the reason says: how many seeds reached the position, how far the least turned
of their solutions is from the orientation, and where the 6-D screen's best start ended.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.targets import (
    IKSettings,
    OrientationTolerance,
    Target,
    describe_error,
    describe_tolerance,
    orientation_error,
    per_axis,
)
from synth.physics.chain import ChainBatch
from synth.physics.ik import solve_batch_pose
from synth.physics.problem import Goal


@dataclass(frozen=True)
class Turn:
    """Why an oriented target's screen failed where its position was reached.

    Attributes:
        reached: Seeds whose position screen converged.
        turn: The orientation error (3,) [rad] of the least turned position solution (rotation
            vector of R_goal^T R_tcp, goal frame).
        position: The position error [m] of the 6-D screen's best iterate.
        rotation: Its orientation error (3,) [rad].
    """

    reached: int
    turn: np.ndarray
    position: float
    rotation: np.ndarray


def screen_oriented(
    batch: ChainBatch,
    q: np.ndarray,
    ok: np.ndarray,
    alive: np.ndarray,
    reached: Sequence[int],
    seeds: np.ndarray,
    target: Target,
    settings: IKSettings,
) -> tuple[dict[int, list[np.ndarray]], dict[int, Turn]]:
    """The 6-D screen of the candidates that reached the target's position.

    Args:
        batch: The position screen's batch: S columns per candidate of ``alive``.
        q: Its iterates (n, S len(alive)); ok: its convergence (len(alive), S).
        alive: The group indices of the batch's candidates, in its order.
        reached: The group indices of those with a converged position seed.
        seeds: The group's seeds at this target (n, S len(group)).
        target: The target (with a rotation), settings: its IK settings.

    Returns:
        (converged 6-D solutions by group index, and a :class:`Turn` for the others).
    """
    assert target.rotation is not None
    S = ok.shape[1]
    n = q.shape[0]
    hit = np.asarray(reached, dtype=int)
    rows = np.flatnonzero(np.isin(alive, hit))
    columns = (rows[:, None] * S + np.arange(S)).ravel()
    sub = batch.take(columns)
    starts = seeds[:, (hit[:, None] * S + np.arange(S)).ravel()]
    doubled = sub.take((np.arange(len(rows))[:, None] * S + np.arange(2 * S) % S).ravel())
    Q0 = np.concatenate(
        [q[:, columns].reshape(n, -1, S), starts.reshape(n, -1, S)], axis=2
    ).reshape(n, -1)
    q6, pos, rot, ok6 = solve_batch_pose(doubled, target, Q0, settings)
    ok6, pos = ok6.reshape(-1, 2 * S), pos.reshape(-1, 2 * S)
    rot = rot.reshape(3, -1, 2 * S)
    turn = orientation_error(target.rotation, sub.pose(q[:, columns])[0]).reshape(3, -1, S)
    tol = settings.orientation_tolerance
    solutions: dict[int, list[np.ndarray]] = {}
    misses: dict[int, Turn] = {}
    for k, (row, g) in enumerate(zip(rows, hit, strict=True)):
        if ok6[k].any():
            solutions[int(g)] = [q6[:, k * 2 * S + s] for s in np.flatnonzero(ok6[k])]
            continue
        at = np.flatnonzero(ok[row])
        least = at[int(np.argmin(_excess(turn[:, k, at], tol)))]
        best = int(np.argmin(pos[k] + _excess(rot[:, k], tol)))
        misses[int(g)] = Turn(len(at), turn[:, k, least], float(pos[k, best]), rot[:, k, best])
    return solutions, misses


def misturned_reason(goal: Goal, turn: Turn, seeds: int) -> str:
    """The reason for an oriented goal whose position is reached but no screened solution
    meets its orientation, the errors in the tolerance's form."""
    tol = goal.settings.orientation_tolerance
    return (
        f"kinematics: no IK solution at {goal.called} meets its orientation within the joint "
        f"limits: {turn.reached} of {seeds} seeds reach its position, the least turned of "
        f"them {describe_error(turn.turn, tol)} from {goal.called}'s orientation "
        f"(tolerance {describe_tolerance(tol)}); the best of {2 * seeds} starts of the "
        f"position and orientation screen ends {turn.position:.4f} m away (tolerance "
        f"{goal.settings.tolerance:g} m), turned {describe_error(turn.rotation, tol)}"
    )


def _excess(error: np.ndarray, tolerance: OrientationTolerance) -> np.ndarray:
    """How far orientation errors (3, k) [rad] exceed the tolerance [rad]: the angle's excess
    for an angle tolerance, the largest component's excess for three (0 when within)."""
    if not per_axis(tolerance):
        angle = np.sqrt((error * error).sum(axis=0))
        return np.maximum(angle - float(tolerance), 0.0)  # type: ignore[arg-type]
    tol = np.asarray(tolerance, dtype=float)[:, None]
    return np.max(np.maximum(np.abs(error) - tol, 0.0), axis=0)
