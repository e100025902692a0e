"""Stage 2, kinematics: IK solutions at the start and at the goal within the joint limits.

First a necessary condition, without IK: a target farther than its tolerance outside the
chain's workspace bounds (:class:`synth.physics.workspace.WorkspaceBounds`, a proven superset
of the TCP positions over the joint ranges) cannot be reached, so no IK can succeed there;
those compositions are rejected with the distance the bounds prove. Then the screen runs
:func:`synth.physics.ik.solve_batch` over all candidates of a batch with the same DOF and all
their seeds at once (start first, goal only for those that reach the start). Each
converged seed is then checked on the composition's URDF with Pinocchio (FK error and limits):
only verified solutions count. A target with an orientation is screened on its position first
and then, for the candidates whose position is reached, on position and orientation at once
(:func:`synth.physics.ik.solve_batch_pose`, batched as the position screen) from the position
screen's iterates and the same seeds; Pinocchio's check applies the same orientation test
(:func:`synth.model.targets.orientation_within`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.model.targets import (
    IKSettings,
    OrientationTolerance,
    Target,
    describe_error,
    describe_tolerance,
    orientation_error,
    per_axis,
)
from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import distinct, draw_seeds, seed_rng, solve_batch, solve_batch_pose, verify
from synth.physics.robot import Robot
from synth.physics.workspace import WorkspaceBounds

LABELS = ("start", "goal")


class KinematicsStage(Stage):
    """Needs at least one verified solution at the start and one at the goal."""

    name = "kinematics"
    batched = True
    title = "generation: kinematics"

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        verdicts: dict[int, Verdict] = {}
        by_dof: dict[int, list[int]] = {}
        for i, c in enumerate(candidates):
            by_dof.setdefault(c.composition.dof, []).append(i)
        for members in by_dof.values():
            group = [candidates[i] for i in members]
            chains = [ChainSpec.from_composition(c.composition) for c in group]
            live = []
            for i, c, chain, reason in zip(
                members, group, chains, self._screen(chains, task), strict=True
            ):
                if reason:
                    verdicts[i] = Verdict(False, reason, c)
                else:
                    live.append((i, c, chain))
            if live:
                indices, kept, kept_chains = zip(*live, strict=True)
                solved = self._group(list(kept), list(kept_chains), task, context)
                for i, verdict in zip(indices, solved, strict=True):
                    verdicts[i] = verdict
        return [verdicts[i] for i in range(len(candidates))]

    @staticmethod
    def _screen(chains: list[ChainSpec], task: Task) -> list[str]:
        """The reason for each chain with a target provably out of reach ('' for the others):
        the target's distance from the workspace bounds exceeds its tolerance."""
        bounds = WorkspaceBounds.of(ChainBatch.stack(chains))
        reasons = [""] * len(chains)
        for label in reversed(LABELS):  # the start's reason wins
            waypoint = task.start if label == "start" else task.goal
            gap = bounds.gap(task.target(waypoint).position)
            for g in np.flatnonzero(gap > waypoint.tolerance):
                reasons[g] = (
                    f"kinematics: the {label} is out of reach: every configuration within the "
                    f"joint limits keeps the TCP at least {gap[g]:.4f} m from it (workspace "
                    f"bounds; tolerance {waypoint.tolerance:g} m)"
                )
        return reasons

    def _group(
        self, group: list[Candidate], chains: list[ChainSpec], task: Task, context: Context
    ) -> list[Verdict]:
        S = task.ik.seeds
        rngs = [seed_rng(task.seed, c.name) for c in group]
        labels = LABELS
        seeds = {
            label: np.concatenate(
                [
                    draw_seeds(ch.lower, ch.upper, S, rng)
                    for ch, rng in zip(chains, rngs, strict=True)
                ]
            ).T
            for label in labels
        }
        batch = ChainBatch.stack(chains, S)
        # The screen: the goal only for the candidates that reach the start.
        converged: dict[str, dict[int, list[np.ndarray]]] = {}
        closest: dict[str, dict[int, float]] = {}
        turned: dict[str, dict[int, _Turn]] = {}
        alive = np.arange(len(group))
        for label in labels:
            waypoint = task.start if label == "start" else task.goal
            target, settings = task.target(waypoint), task.ik_settings(waypoint)
            columns = (alive[:, None] * S + np.arange(S)).ravel()
            sub = batch if len(alive) == len(group) else batch.take(columns)
            q, err, ok = solve_batch(sub, target.position, seeds[label][:, columns], settings)
            err, ok = err.reshape(-1, S), ok.reshape(-1, S)
            converged[label] = {
                int(g): [q[:, row * S + s] for s in np.flatnonzero(ok[row])]
                for row, g in enumerate(alive)
                if ok[row].any()
            }
            closest[label] = {int(g): float(err[row].min()) for row, g in enumerate(alive)}
            if target.rotation is not None and converged[label]:
                hit = np.array(sorted(converged[label]), dtype=int)
                rows = np.flatnonzero(np.isin(alive, hit))
                converged[label], turned[label] = self._oriented(
                    sub, q, ok, rows, hit, seeds[label], target, settings, S
                )
            alive = np.array(sorted(converged[label]), dtype=int)
        # The check: each solution on the composition's URDF, through Pinocchio.
        verdicts = []
        for g, c in enumerate(group):
            failed = next((label for label in labels if g not in converged[label]), None)
            if failed is not None:
                reached = len(converged["start"].get(g, ())) if failed == "goal" else None
                turn = turned.get(failed, {}).get(g)
                if turn is not None:
                    reason = self._misturned(failed, task, turn, S)
                else:
                    reason = self._unreachable(failed, task, closest[failed][g], S, reached)
                verdicts.append(Verdict(False, reason, c))
                continue
            found: dict[str, list[np.ndarray]] = {}
            robot = context.robot(c.composition)
            for label in labels:
                waypoint = task.start if label == "start" else task.goal
                found[label] = self._verified(
                    robot, task.target(waypoint), task.ik_settings(waypoint), converged[label][g]
                )
                if not found[label]:
                    reason = self._unverified(label, task, len(converged[label][g]), S)
                    verdicts.append(Verdict(False, reason, c))
                    break
            else:
                verdicts.append(
                    Verdict(
                        True, "", c.but(q_start=tuple(found["start"]), q_goal=tuple(found["goal"]))
                    )
                )
        return verdicts

    @staticmethod
    def _oriented(
        batch: ChainBatch,
        q: np.ndarray,
        ok: np.ndarray,
        rows: np.ndarray,
        reached: np.ndarray,
        seeds: np.ndarray,
        target: Target,
        settings: IKSettings,
        S: int,
    ) -> tuple[dict[int, list[np.ndarray]], dict[int, _Turn]]:
        """The 6-D screen of the candidates ``reached`` (rows ``rows`` of the position screen's
        batch): from each seed's position iterate and from the seed itself (2 S starts).

        Returns:
            (converged 6-D solutions by candidate, and for the others what the reason says:
            the position solutions' least turn from the target and the 6-D screen's best).
        """
        columns = (rows[:, None] * S + np.arange(S)).ravel()
        sub = batch.take(columns)
        starts = seeds[:, (reached[:, None] * S + np.arange(S)).ravel()]
        n = q.shape[0]
        doubled = sub.take((np.arange(len(rows))[:, None] * S + np.arange(2 * S) % S).ravel())
        Q0 = np.concatenate(
            [q[:, columns].reshape(n, -1, S), starts.reshape(n, -1, S)], axis=2
        ).reshape(n, -1)
        q6, pos, rot, ok6 = solve_batch_pose(doubled, target, Q0, settings)
        ok6, pos = ok6.reshape(-1, 2 * S), pos.reshape(-1, 2 * S)
        rot = rot.reshape(3, -1, 2 * S)
        assert target.rotation is not None
        R_tcp = sub.pose(q[:, columns])[0]
        turn = orientation_error(target.rotation, R_tcp).reshape(3, -1, S)
        solutions: dict[int, list[np.ndarray]] = {}
        misses: dict[int, _Turn] = {}
        tol = settings.orientation_tolerance
        for k, (row, g) in enumerate(zip(rows, reached, strict=True)):
            if ok6[k].any():
                solutions[int(g)] = [q6[:, k * 2 * S + s] for s in np.flatnonzero(ok6[k])]
                continue
            at = np.flatnonzero(ok[row])
            least = at[int(np.argmin(_excess(turn[:, k, at], tol)))]
            best = int(np.argmin(pos[k] + _excess(rot[:, k], tol)))
            misses[int(g)] = _Turn(len(at), turn[:, k, least], float(pos[k, best]), rot[:, k, best])
        return solutions, misses

    @staticmethod
    def _verified(
        robot: Robot, target: Target, settings: IKSettings, screened: list[np.ndarray]
    ) -> list[np.ndarray]:
        """Solutions that pass Pinocchio's FK check (position, orientation, limits), distinct,
        at most max_solutions."""
        kept: list[np.ndarray] = []
        for q in screened:
            ok, _ = verify(robot, target, q, settings)
            if ok and distinct(kept, q):
                kept.append(q)
            if len(kept) >= settings.max_solutions:
                break
        return kept

    @staticmethod
    def _unreachable(
        label: str, task: Task, closest: float, seeds: int, start_reached: int | None
    ) -> str:
        """The reason for a target no seed reached: which one, and how close the best came."""
        wp = task.start if label == "start" else task.goal
        reason = (
            f"kinematics: no IK solution at the {label} within the joint limits: the best of "
            f"{seeds} seeds ends {closest:.4f} m away (tolerance {wp.tolerance:g} m)"
        )
        if start_reached is not None:
            reason += f"; the start is reached by {start_reached} of {seeds} seeds"
        return reason

    @staticmethod
    def _unverified(label: str, task: Task, converged: int, seeds: int) -> str:
        """The reason for a target whose screened solutions all fail the check on the URDF."""
        wp = task.start if label == "start" else task.goal
        check = "Pinocchio FK, limits" + (", orientation" if wp.rpy is not None else "")
        return (
            f"kinematics: no IK solution at the {label} passes the check on the URDF ({check}): "
            f"{converged} of {seeds} seeds reach it in the screen, none is confirmed"
        )

    @staticmethod
    def _misturned(label: str, task: Task, turn: _Turn, seeds: int) -> str:
        """The reason for an oriented target whose position is reached but no screened
        solution meets its orientation: how far the position solutions are turned from it,
        and how close the position and orientation screen came."""
        wp = task.start if label == "start" else task.goal
        tol = wp.orientation_tolerance
        return (
            f"kinematics: no IK solution at the {label} meets its orientation within the joint "
            f"limits: {turn.reached} of {seeds} seeds reach its position, the least turned of "
            f"them {describe_error(turn.turn, tol)} from the {label}'s orientation "
            f"(tolerance {describe_tolerance(tol)}); the best of {2 * seeds} starts of the "
            f"position and orientation screen ends {turn.position:.4f} m away (tolerance "
            f"{wp.tolerance:g} m), turned {describe_error(turn.rotation, tol)}"
        )


@dataclass(frozen=True)
class _Turn:
    """Why an oriented target's screen failed where its position was reached.

    Attributes:
        reached: Seeds whose position screen converged.
        turn: The orientation error (3,) [rad] of the least turned position solution.
        position: The position error [m] of the 6-D screen's best iterate.
        rotation: Its orientation error (3,) [rad].
    """

    reached: int
    turn: np.ndarray
    position: float
    rotation: np.ndarray


def _excess(error: np.ndarray, tolerance: OrientationTolerance) -> np.ndarray:
    """How far orientation errors (3, k) [rad] exceed the tolerance [rad]: the angle's excess
    for an angle tolerance, the largest component's excess for three (0 when within)."""
    if not per_axis(tolerance):
        return np.maximum(np.sqrt((error * error).sum(axis=0)) - float(tolerance), 0.0)  # type: ignore[arg-type]
    tol = np.asarray(tolerance, dtype=float)[:, None]
    return np.max(np.maximum(np.abs(error) - tol, 0.0), axis=0)
