"""Stage 3, static: the joints must hold the payload at the start and at the goal (eqs. 4-5).

A redundant chain reaches a target with many configurations, and the load on its joints
differs between them. The kinematics stage's IK solutions come from a few random seeds, so when
none of them holds the payload the stage searches the target's solution set, cheapest first:

1. a null-space descent from the least loaded kept solutions (:func:`relieve`: the TCP Jacobian's
   null space, down the gradient of a smooth maximum of the joints' load ratios, two
   Gauss-Newton steps after each move to stay on the target, a final IK solve to the tolerance);
2. a solution-set search (:func:`synth.physics.solutions.search_solutions`: batched IK from
   ``SEARCH_SEEDS`` new seeds and the kept solutions, then ``SEARCH_ROUNDS`` rounds of random
   null-space walks re-projected onto the target) until a verified solution holds the payload;
3. the descent again from the least loaded solutions of that search.

A rejection therefore means "no configuration found that holds the payload after this search",
and its reason gives the search's size and the least loaded configuration found.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.model.targets import IKSettings, Target
from synth.model.task import Task
from synth.physics.holding import HoldingBudget, HoldingResult, HoldingTarget, search_holding_batch
from synth.physics.ik import distinct, joint_variables, pose_rows, seed_rng, solve_from, verify
from synth.physics.minimax import minimise_peak_ratio
from synth.physics.robot import Robot
from synth.physics.solutions import chain_of, search_solutions
from synth.physics.torques import (
    LIMIT_RTOL,
    describe_excess,
    holding_torques,
    holds_payload,
    torque_ratio,
)

RELIEF_TRIES = 2
"""Least loaded IK solutions per target that the null-space descent starts from (before and
after the solution-set search)."""
SEARCH_SEEDS = 32
"""Random seeds of the solution-set search per overloaded target."""
SEARCH_ROUNDS = 2
"""Null-space walk rounds of the solution-set search (orientation targets, modules' weight)."""
BUDGET = HoldingBudget()
"""The batched load-aware search's budget per overloaded target (position targets)."""
KEEP_SEPARATION = 0.05
"""The search goes on until ``max_solutions`` configurations hold (or its budget ends); those
kept differ by more than this in some joint [rad | m], so that the path stage gets different
pairs to try."""
RELIEF_AFTER = 2
"""Local minimax refinements (SLSQP, :mod:`synth.physics.minimax`) from the least loaded
configurations the batched search found..."""
RELIEF_BELOW = 1.05
"""... when the least loaded one's worst load ratio is at most this (the batched search's walks
already lower the ratio locally; the refinement finishes near-misses at the limit)."""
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
        J = pose_rows(robot, target, settings, q)[1]  # a free axis's row is zero: it may turn
        N = np.eye(robot.nq) - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(rows), J)
        direction = -N @ gradient
        size = float(np.max(np.abs(direction)))
        if size < 1e-12:
            break
        for alpha in (step, step / 4, step / 16):
            moved = _back_on_target(robot, target, settings, var.wrap(q + alpha * direction / size))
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


def _back_on_target(
    robot: Robot, target: Target, settings: IKSettings, q: np.ndarray
) -> np.ndarray:
    """Two Gauss-Newton steps towards the target on the IK's rows (a null-space step drifts
    to second order; a free orientation axis is not driven), clipped into the limits."""
    for _ in range(2):
        e, J = pose_rows(robot, target, settings, q)
        rows = len(e)
        q = np.clip(
            q + J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(rows), e), robot.lower, robot.upper
        )
    return q


@dataclass(frozen=True)
class HoldSearch:
    """The outcome of the load-aware search at one target.

    Attributes:
        found: Verified configurations at the target that hold the payload, least loaded
            first (empty when none was found).
        least: The least loaded verified configuration seen (``found[0]`` when there is one).
        tau: Its holding torques [N m | N].
        solutions: Distinct verified solutions whose loads were compared.
        starts: IK starts run by the solution-set search (0 when a descent succeeded first).
        descents: Null-space descents run.
        method: The search's budget in words, for reasons.
    """

    found: tuple[np.ndarray, ...]
    least: np.ndarray
    tau: np.ndarray
    solutions: int
    starts: int
    descents: int
    method: str


def _peak(robot: Robot, task: Task, q: np.ndarray) -> float:
    return float(np.max(torque_ratio(holding_torques(robot, task, q), robot.effort)))


def search_holding(
    robot: Robot,
    task: Task,
    label: str,
    solutions: tuple[np.ndarray, ...],
    rng: np.random.Generator,
) -> HoldSearch:
    """Search the solution set of a target (``label``: start or goal) for a configuration
    that holds the payload, from IK solutions of which none does (the module docstring's
    three steps)."""
    waypoint = task.start if label == "start" else task.goal
    target, settings = task.target(waypoint), task.ik_settings(waypoint)
    ranked = sorted(solutions, key=lambda q: _peak(robot, task, q))
    descents = 0

    def descend(pool: list[np.ndarray]) -> np.ndarray | None:
        nonlocal descents
        for q in pool[:RELIEF_TRIES]:
            descents += 1
            found = relieve(robot, task, target, settings, q)
            if found is not None:
                return found
        return None

    def outcome(found: np.ndarray | None, pool: list[np.ndarray], starts: int) -> HoldSearch:
        least = found if found is not None else pool[0]
        tau = holding_torques(robot, task, least)
        method = f"{SEARCH_SEEDS} seeds, {SEARCH_ROUNDS} null-space walk rounds"
        held = () if found is None else (found,)
        return HoldSearch(held, least, tau, len(pool), starts, descents, method)

    found = descend(ranked)
    if found is not None:
        return outcome(found, ranked, 0)
    search = search_solutions(
        robot,
        target,
        settings,
        rng,
        1,
        starts=ranked,
        accept=lambda q: holds_payload(robot, task, q),
        seeds=SEARCH_SEEDS,
        rounds=SEARCH_ROUNDS,
    )
    if search.accepted:
        return outcome(search.accepted[0], list(search.verified), search.tried)
    pool = sorted(search.rejected or ranked, key=lambda q: _peak(robot, task, q))
    fresh = [q for q in pool if distinct(ranked[:RELIEF_TRIES], q)]
    return outcome(descend(fresh), pool, search.tried)


def search_holding_many(
    items: Sequence[tuple[Robot, tuple[np.ndarray, ...], np.random.Generator]],
    task: Task,
    label: str,
    budget: HoldingBudget = BUDGET,
) -> list[HoldSearch]:
    """:func:`search_holding` for many robots at one position-only target, batched.

    The batched load-aware search (:func:`synth.physics.holding.search_holding_batch`, from the
    given solutions and new seeds, one batch per DOF) runs first; its holding configurations are
    confirmed on the URDF (Pinocchio FK and torques) in order, least loaded first; where none
    is confirmed, a null-space descent (:func:`relieve`) starts from the ``RELIEF_AFTER``
    least loaded configurations found. ``items``: (robot, its IK solutions, its generator).
    """
    waypoint = task.start if label == "start" else task.goal
    target, settings = task.target(waypoint), task.ik_settings(waypoint)
    assert target.rotation is None and task.load_base[2] is None
    force, moment, _ = task.load_base
    by_dof: dict[int, list[int]] = {}
    for k, (robot, _, _) in enumerate(items):
        by_dof.setdefault(robot.nq, []).append(k)
    found: dict[int, HoldingResult] = {}
    for members in by_dof.values():
        targets = [
            HoldingTarget(
                chain_of(items[k][0]),
                target.position,
                items[k][0].effort,
                np.array(items[k][1]).reshape(-1, items[k][0].nq),
                items[k][2],
            )
            for k in members
        ]
        results = search_holding_batch(
            targets, force, moment, settings, budget, want=settings.max_solutions
        )
        found.update(zip(members, results, strict=True))
    method = (
        f"{budget.seeds} seeds, {budget.rounds} rounds of {budget.elite} x {budget.walks} "
        f"null-space walks from the least loaded, {budget.spread:g} apart"
    )
    out = []
    for k, (robot, solutions, _) in enumerate(items):
        result = found[k]
        held: list[np.ndarray] = []
        for q in result.holding:
            if len(held) == settings.max_solutions:
                break
            ok = verify(robot, target, q, settings)[0] and holds_payload(robot, task, q)
            if ok and distinct(held, q, KEEP_SEPARATION):
                held.append(q)
        confirmed = held[0] if held else None
        pool = list(result.least) or list(solutions)
        descents = 0
        if confirmed is None and result.ratio <= RELIEF_BELOW:
            for q in pool[:RELIEF_AFTER]:
                descents += 1
                refined = minimise_peak_ratio(
                    robot, target, settings, functools.partial(holding_torques, robot, task), q
                )
                if refined is not None and holds_payload(robot, task, refined[0]):
                    confirmed = refined[0]
                    held = [confirmed]
                    break
        least = confirmed if confirmed is not None else pool[0]
        tau = holding_torques(robot, task, least)
        out.append(
            HoldSearch(tuple(held), least, tau, result.solutions, result.starts, descents, method)
        )
    return out


class StaticStage(Stage):
    """Keeps the IK solutions with |tau| <= tau_max at start and goal; needs one of each,
    searching the solution set of a target where none of the kept ones holds (batched over
    the candidates of a chunk: the start first, then the goal of those that hold at the
    start)."""

    name = "static"
    chunk = 64
    title = "generation: static"

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        robots = [context.robot(c.composition) for c in candidates]
        kept: list[dict[str, list[np.ndarray]]] = [{} for _ in candidates]
        margins: list[dict[str, float]] = [{} for _ in candidates]
        searched: list[dict[str, int]] = [{} for _ in candidates]
        rejected: dict[int, str] = {}
        for label in ("start", "goal"):
            overloaded = []
            for i, c in enumerate(candidates):
                if i in rejected:
                    continue
                solutions = c.q_start if label == "start" else c.q_goal
                assert solutions, "the kinematics stage passes only candidates with solutions"
                peaks = [_peak(robots[i], task, q) for q in solutions]
                kept[i][label] = [
                    q for q, p in zip(solutions, peaks, strict=True) if p <= 1.0 + LIMIT_RTOL
                ]
                margins[i][label] = min(peaks)
                if not kept[i][label]:
                    overloaded.append(i)
            for i, search in zip(
                overloaded, self._search(overloaded, candidates, robots, task, label), strict=True
            ):
                searched[i][label] = search.starts
                if not search.found:
                    solutions = candidates[i].q_start if label == "start" else candidates[i].q_goal
                    rejected[i] = self._reason(robots[i], label, len(solutions), search)
                else:
                    kept[i][label] = list(search.found)
                    margins[i][label] = _peak(robots[i], task, search.found[0])
        verdicts = []
        for i, c in enumerate(candidates):
            if i in rejected:
                verdicts.append(Verdict(False, rejected[i], c))
                continue
            data = {
                "static_peak_ratio": {k: round(v, 6) for k, v in margins[i].items()},
                "static_relieved": len(searched[i]),
                "static_search_starts": searched[i],
            }
            changed = c.but(
                q_start=tuple(kept[i]["start"]), q_goal=tuple(kept[i]["goal"]), data=data
            )
            verdicts.append(Verdict(True, "", changed))
        return verdicts

    @staticmethod
    def _search(
        overloaded: list[int],
        candidates: Sequence[Candidate],
        robots: list[Robot],
        task: Task,
        label: str,
    ) -> list[HoldSearch]:
        """The load-aware search at one target for the candidates overloaded there: batched
        for position targets without the modules' weight, one by one otherwise."""
        items = [
            (
                robots[i],
                candidates[i].q_start if label == "start" else candidates[i].q_goal,
                seed_rng(task.seed, f"{candidates[i].name}/static/{label}"),
            )
            for i in overloaded
        ]
        waypoint = task.start if label == "start" else task.goal
        if waypoint.rpy is None and task.load_base[2] is None:
            return search_holding_many(items, task, label)
        return [search_holding(robot, task, label, sols, rng) for robot, sols, rng in items]

    @staticmethod
    def _reason(robot: Robot, label: str, kept: int, search: HoldSearch) -> str:
        ratio = float(np.max(torque_ratio(search.tau, robot.effort)))
        return (
            f"static: no configuration found at the {label} that holds the payload after "
            f"{kept} kept IK solutions, {search.starts} IK starts of a load-aware solution-set "
            f"search ({search.method}) and {search.descents} null-space descents; the least "
            f"loaded of {search.solutions} solutions: "
            f"{describe_excess(robot, search.tau, f'(ratio {ratio:.3f})')}"
        )
