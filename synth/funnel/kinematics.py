"""Stage 2, kinematics: IK solutions at every goal within the joint limits.

First a necessary condition, without IK: a target farther than its tolerance outside the
chain's workspace bounds (:class:`synth.physics.workspace.WorkspaceBounds`, a proven superset
of the TCP positions over the joint ranges) cannot be reached, so no IK can succeed there;
those compositions are rejected with the distance the bounds prove. Then the screen runs
:func:`synth.physics.ik.solve_batch` over all candidates of a batch with the same DOF and all
their seeds at once, goal by goal (each only for those that reached the earlier goals). Each
converged seed is then checked on the composition's URDF with Pinocchio (FK error and limits;
:class:`~synth.physics.robot.KinematicModel`, the URDF's model without masses, the same FK bit
for bit): only verified solutions count. A target with an orientation is screened on its
position first and then, for the candidates whose position is reached, on position and
orientation at once (:func:`synth.physics.ik.solve_batch_pose`, batched as the position
screen, :mod:`synth.funnel.oriented`) from the position screen's iterates and the same seeds;
Pinocchio's check applies the same orientation test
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
from synth.physics.ik import draw_seeds, first_distinct, seed_rng, solve_batch, verify_many
from synth.physics.problem import Goal, task_goals
from synth.physics.robot import KinematicModel
from synth.physics.workspace import WorkspaceBounds


class KinematicsStage(Stage):
    """Needs at least one verified solution at every goal."""

    name = "kinematics"
    batched = True
    title = "generation: kinematics"
    imports = ("synth.physics.kernels",)  # the batched FK's compiled walk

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
        """The reason for each chain with a goal provably out of reach ('' for the others):
        the goal's distance from the workspace bounds exceeds its tolerance."""
        bounds = WorkspaceBounds.of(ChainBatch.stack(chains))
        reasons = [""] * len(chains)
        for goal in reversed(task_goals(task)):  # the earliest goal's reason wins
            tolerance = goal.settings.tolerance
            gap = bounds.gap(goal.target.position)
            for g in np.flatnonzero(gap > tolerance):
                reasons[g] = (
                    f"kinematics: {goal.called} is out of reach: every configuration within the "
                    f"joint limits keeps the TCP at least {gap[g]:.4f} m from it (workspace "
                    f"bounds; tolerance {tolerance:g} m)"
                )
        return reasons

    def _group(
        self, group: list[Candidate], chains: list[ChainSpec], task: Task, context: Context
    ) -> list[Verdict]:
        S = task.ik.seeds
        rngs = [seed_rng(task.seed, c.name) for c in group]
        goals = task_goals(task)
        seeds = [
            np.concatenate(
                [
                    draw_seeds(ch.lower, ch.upper, S, rng)
                    for ch, rng in zip(chains, rngs, strict=True)
                ]
            ).T
            for _ in goals
        ]
        batch = ChainBatch.stack(chains, S)
        # The screen, goal by goal: each only for the candidates that reached the earlier ones.
        converged: list[dict[int, list[np.ndarray]]] = []
        closest: list[dict[int, float]] = []
        turned: list[dict[int, Turn]] = []
        alive = np.arange(len(group))
        for k, goal in enumerate(goals):
            columns = (alive[:, None] * S + np.arange(S)).ravel()
            sub = batch if len(alive) == len(group) else batch.take(columns)
            turned.append({})
            if not len(alive):
                converged.append({})
                closest.append({})
                continue
            q, err, ok = solve_batch(sub, goal.target.position, seeds[k][:, columns], goal.settings)
            err, ok = err.reshape(-1, S), ok.reshape(-1, S)
            converged.append(
                {
                    int(g): [q[:, row * S + s] for s in np.flatnonzero(ok[row])]
                    for row, g in enumerate(alive)
                    if ok[row].any()
                }
            )
            closest.append({int(g): float(err[row].min()) for row, g in enumerate(alive)})
            if goal.target.rotation is not None and converged[k]:  # position and orientation
                converged[k], turned[k] = screen_oriented(
                    sub, q, ok, alive, sorted(converged[k]), seeds[k], goal.target, goal.settings
                )
            alive = np.array(sorted(converged[k]), dtype=int)
        # The check: each solution on the composition's URDF, through Pinocchio.
        verdicts = []
        for g, c in enumerate(group):
            failed = next((k for k in range(len(goals)) if g not in converged[k]), None)
            if failed is not None:
                reached = len(converged[failed - 1].get(g, ())) if failed else None
                turn = turned[failed].get(g)
                if turn is not None:
                    reason = misturned_reason(goals[failed], turn, S)
                else:
                    reason = self._unreachable(goals, failed, closest[failed][g], S, reached)
                verdicts.append(Verdict(False, reason, c))
                continue
            found: list[list[np.ndarray]] = []
            model = KinematicModel(c.composition)
            for k, goal in enumerate(goals):
                found.append(self._verified(model, goal.target, goal.settings, converged[k][g]))
                if not found[k]:
                    reason = self._unverified(goal, len(converged[k][g]), S)
                    verdicts.append(Verdict(False, reason, c))
                    break
            else:
                verdicts.append(Verdict(True, "", c.with_solutions(found)))
        return verdicts

    @staticmethod
    def _verified(
        model: KinematicModel,
        target: Target,
        settings: IKSettings,
        screened: list[np.ndarray],
    ) -> list[np.ndarray]:
        """Solutions that pass Pinocchio's FK check (position, orientation, limits), distinct,
        at most max_solutions."""
        Q = np.array(screened)
        ok = verify_many(model, target, Q, settings)
        return [screened[i] for i in first_distinct(Q, ok, settings.max_solutions)]

    @staticmethod
    def _unreachable(
        goals: tuple[Goal, ...], failed: int, closest: float, seeds: int, reached: int | None
    ) -> str:
        """The reason for a goal no seed reached: which one, how close the best came, and
        how many seeds reached the goal before it."""
        goal = goals[failed]
        reason = (
            f"kinematics: no IK solution at {goal.called} within the joint limits: the best of "
            f"{seeds} seeds ends {closest:.4f} m away (tolerance {goal.settings.tolerance:g} m)"
        )
        if reached is not None:
            reason += f"; {goals[failed - 1].called} is reached by {reached} of {seeds} seeds"
        return reason

    @staticmethod
    def _unverified(goal: Goal, converged: int, seeds: int) -> str:
        """The reason for a goal whose screened solutions all fail the check on the URDF."""
        wp = goal.waypoint
        check = "Pinocchio FK, limits" + (", orientation" if wp.rpy is not None else "")
        return (
            f"kinematics: no IK solution at {goal.called} passes the check on the URDF "
            f"({check}): {converged} of {seeds} seeds reach it in the screen, none is confirmed"
        )
