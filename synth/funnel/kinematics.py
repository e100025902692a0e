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

import numpy as np

from synth.funnel.oriented import Turn, misturned_reason, screen_oriented
from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.model.targets import IKSettings, Target
from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import distinct, draw_seeds, seed_rng, solve_batch, verify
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
        turned: dict[str, dict[int, Turn]] = {}
        alive = np.arange(len(group))
        for label in labels:
            waypoint = task.start if label == "start" else task.goal
            target, settings = task.target(waypoint), task.ik_settings(waypoint)
            columns = (alive[:, None] * S + np.arange(S)).ravel()
            sub = batch if len(alive) == len(group) else batch.take(columns)
            q, err, ok = solve_batch(
                sub,
                target.position,
                seeds[label][:, columns],
                settings,
            )
            err, ok = err.reshape(-1, S), ok.reshape(-1, S)
            converged[label] = {
                int(g): [q[:, row * S + s] for s in np.flatnonzero(ok[row])]
                for row, g in enumerate(alive)
                if ok[row].any()
            }
            closest[label] = {int(g): float(err[row].min()) for row, g in enumerate(alive)}
            if target.rotation is not None and converged[label]:  # position and orientation
                converged[label], turned[label] = screen_oriented(
                    sub, q, ok, alive, sorted(converged[label]), seeds[label], target, settings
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
                    wp = task.start if failed == "start" else task.goal
                    reason = misturned_reason(failed, wp, turn, S)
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
