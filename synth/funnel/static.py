"""Stage 3, static: the joints must hold the load at every goal (eqs. 4-5).

At a goal where the load changes (a pick or a place), a configuration must hold both the load
it arrives with and the load it leaves with.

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
from synth.physics.load_floor import beyond_floors
from synth.physics.minimax import minimise_peak_ratio
from synth.physics.pair_floor import beyond_pair_floors
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.solutions import chain_of, search_solutions
from synth.physics.torques import (
    LIMIT_RTOL,
    Load,
    describe_excess,
    holding_torques,
    holds_payload,
    torque_ratio,
    unit,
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


def _ratios(robot: Robot, loads: Sequence[Load], q: np.ndarray) -> np.ndarray:
    """The load ratios |tau_i| / tau_max_i per joint, the largest over the loads."""
    return np.max(
        [torque_ratio(holding_torques(robot, load, q), robot.effort) for load in loads], 0
    )


def _load(robot: Robot, loads: Sequence[Load], q: np.ndarray) -> tuple[float, float]:
    """(smooth maximum (sum r^8)^(1/8), maximum) of the load ratios |tau_i| / tau_max_i."""
    ratio = _ratios(robot, loads, q)
    return float(np.sum(ratio**8) ** 0.125), float(ratio.max())


def relieve(
    robot: Robot, loads: Sequence[Load], target: Target, settings: IKSettings, q0: np.ndarray
) -> np.ndarray | None:
    """A configuration at the target whose joints hold the loads, found from q0 by descent
    in the null space of the TCP Jacobian; None when the descent stalls first."""
    rows = 3 if target.rotation is None else 6
    var = joint_variables(robot)
    q = np.asarray(q0, dtype=float)
    smooth, peak = _load(robot, loads, q)
    step, stalled = 0.3, 0
    for _ in range(RELIEF_STEPS):
        if peak <= 1.0 + LIMIT_RTOL:
            break
        eps = np.where(q + 1e-6 <= robot.upper, 1e-6, -1e-6)
        gradient = np.array(
            [(_load(robot, loads, q + e)[0] - smooth) / e[j] for j, e in enumerate(np.diag(eps))]
        )
        J = pose_rows(robot, target, settings, q)[1]  # a free axis's row is zero: it may turn
        N = np.eye(robot.nq) - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(rows), J)
        direction = -N @ gradient
        size = float(np.max(np.abs(direction)))
        if size < 1e-12:
            break
        for alpha in (step, step / 4, step / 16):
            moved = _back_on_target(robot, target, settings, var.wrap(q + alpha * direction / size))
            s, p = _load(robot, loads, moved)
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
    holds = _load(robot, loads, q)[1] <= 1.0 + LIMIT_RTOL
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


def _peak(robot: Robot, loads: Sequence[Load], q: np.ndarray) -> float:
    return float(np.max(_ratios(robot, loads, q)))


def _peaks(robot: Robot, loads: Sequence[Load], solutions: Sequence[np.ndarray]) -> list[float]:
    """:func:`_peak` of each solution (the same values, in one batched call per load)."""
    Q = np.array(solutions).reshape(-1, robot.nq)
    ratios = [
        torque_ratio(
            robot.static_torques_many(Q, load.force, load.moment, gravity=load.gravity),
            robot.effort,
        )
        for load in loads
    ]
    return np.max(ratios, axis=(0, 2)).tolist()


def _worst_torques(robot: Robot, loads: Sequence[Load], q: np.ndarray) -> np.ndarray:
    """The holding torques at q under the load that needs the largest ratio."""
    taus = [holding_torques(robot, load, q) for load in loads]
    return max(taus, key=lambda tau: float(np.max(torque_ratio(tau, robot.effort))))


def search_holding(
    problem: Problem,
    goal: int,
    solutions: tuple[np.ndarray, ...],
    rng: np.random.Generator,
) -> HoldSearch:
    """Search the solution set of a goal (its index) for a configuration that holds its
    loads, from IK solutions of which none does (the module docstring's three steps)."""
    robot, loads = problem.robot, problem.goal_loads(goal)
    target, settings = problem.goals[goal].target, problem.goals[goal].settings
    ranked = sorted(solutions, key=lambda q: _peak(robot, loads, q))
    descents = 0

    def descend(pool: list[np.ndarray]) -> np.ndarray | None:
        nonlocal descents
        for q in pool[:RELIEF_TRIES]:
            descents += 1
            found = relieve(robot, loads, target, settings, q)
            if found is not None:
                return found
        return None

    def outcome(found: np.ndarray | None, pool: list[np.ndarray], starts: int) -> HoldSearch:
        least = found if found is not None else pool[0]
        tau = _worst_torques(robot, loads, least)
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
        accept=lambda q: problem.holds_at(goal, q),
        seeds=SEARCH_SEEDS,
        rounds=SEARCH_ROUNDS,
    )
    if search.accepted:
        return outcome(search.accepted[0], list(search.verified), search.tried)
    pool = sorted(search.rejected or ranked, key=lambda q: _peak(robot, loads, q))
    fresh = [q for q in pool if distinct(ranked[:RELIEF_TRIES], q)]
    return outcome(descend(fresh), pool, search.tried)


def search_holding_many(
    items: Sequence[tuple[Problem, tuple[np.ndarray, ...], np.random.Generator]],
    goal: int,
    budget: HoldingBudget = BUDGET,
) -> list[HoldSearch]:
    """:func:`search_holding` for many problems at one position-only goal with one load, batched.

    The batched load-aware search (:func:`synth.physics.holding.search_holding_batch`, from the
    given solutions and new seeds, one batch per DOF) runs first; its holding configurations are
    confirmed on the URDF (Pinocchio FK and torques) in order, least loaded first; where none
    is confirmed, a null-space descent (:func:`relieve`) starts from the ``RELIEF_AFTER``
    least loaded configurations found. ``items``: (problem, its IK solutions, its generator).
    """
    by_dof: dict[int, list[int]] = {}
    for k, (problem, _, _) in enumerate(items):
        by_dof.setdefault(problem.robot.nq, []).append(k)
    if not items:
        return []
    first = items[0][0]
    target, settings = first.goals[goal].target, first.goals[goal].settings
    (load,) = first.goal_loads(goal)
    assert target.rotation is None and load.gravity is None
    force, moment = load.force, load.moment
    found: dict[int, HoldingResult] = {}
    for members in by_dof.values():
        targets = [
            HoldingTarget(
                chain_of(items[k][0].robot),
                target.position,
                items[k][0].robot.effort,
                np.array(items[k][1]).reshape(-1, items[k][0].robot.nq),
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
    for k, (problem, solutions, _) in enumerate(items):
        robot = problem.robot
        result = found[k]
        held: list[np.ndarray] = []
        for q in result.holding:
            if len(held) == settings.max_solutions:
                break
            ok = verify(robot, target, q, settings)[0] and holds_payload(robot, load, q)
            if ok and distinct(held, q, KEEP_SEPARATION):
                held.append(q)
        confirmed = held[0] if held else None
        pool = list(result.least) or list(solutions)
        descents = 0
        if confirmed is None and result.ratio <= RELIEF_BELOW:
            for q in pool[:RELIEF_AFTER]:
                descents += 1
                refined = minimise_peak_ratio(
                    robot, target, settings, functools.partial(holding_torques, robot, load), q
                )
                if refined is not None and holds_payload(robot, load, refined[0]):
                    confirmed = refined[0]
                    held = [confirmed]
                    break
        least = confirmed if confirmed is not None else pool[0]
        tau = holding_torques(robot, load, least)
        out.append(
            HoldSearch(tuple(held), least, tau, result.solutions, result.starts, descents, method)
        )
    return out


def _beyond_floors(
    overloaded: list[int],
    problems: list[Problem],
    goal: int,
    solutions: Sequence[Sequence[np.ndarray]],
) -> dict[int, str]:
    """Reasons for the overloaded candidates whose first or second joint, or joints 2 and 3
    together, cannot hold a load of the goal anywhere there (:mod:`synth.physics.load_floor`,
    :mod:`synth.physics.pair_floor`, batched), without a search (``solutions``: each
    candidate's kept ones at the goal)."""
    reasons: dict[int, str] = {}
    if not overloaded:
        return reasons
    first = problems[overloaded[0]].goals[goal]  # the candidates of a unit share the task
    loads = problems[overloaded[0]].goal_loads(goal)
    held = "the payload" if len(loads) == 1 else "both loads (before and after its change)"
    for load in loads:
        if load.gravity is not None:  # the modules' weight: not bounded
            continue
        open_ = [i for i in overloaded if i not in reasons]
        robots = [problems[i].robot for i in open_]
        hits = beyond_floors(
            [chain_of(r) for r in robots],
            [r.effort for r in robots],
            first.target.position,
            load.force,
            load.moment,
            first.settings.tolerance,
        )
        for i, robot, hit in zip(open_, robots, hits, strict=True):
            if hit is not None:
                reasons[i] = _floor_reason(robot, first.called, held, *hit)
        pair = [
            i
            for i in overloaded
            if i not in reasons and not _holds_joints_2_3(problems[i].robot, load, solutions[i])
        ]
        robots = [problems[i].robot for i in pair]
        floors = beyond_pair_floors(
            [chain_of(r) for r in robots],
            [r.effort for r in robots],
            first.target.position,
            load.force,
            load.moment,
            first.settings.tolerance,
        )
        for i, floor in zip(pair, floors, strict=True):
            if floor is not None:
                reasons[i] = _pair_reason(first.called, held, floor)
    return reasons


def _holds_joints_2_3(robot: Robot, load: Load, solutions: Sequence[np.ndarray]) -> bool:
    """Whether a solution's joints 2 and 3 both hold the load (then the pair floor, a bound
    on the larger of their ratios, cannot exceed 1: no need to compute it)."""
    if robot.nq < 3:
        return True
    Q = np.array(solutions).reshape(-1, robot.nq)
    tau = robot.static_torques_many(Q, load.force, load.moment, gravity=load.gravity)
    limit = robot.effort[1:3] * (1.0 + LIMIT_RTOL)
    return bool(np.any(np.all(np.abs(tau[:, 1:3]) <= limit, axis=1)))


def _pair_reason(called: str, held: str, floor: float) -> str:
    digits = 3
    while digits < 12 and float(f"{floor:.{digits}f}") <= 1.0:
        digits += 1
    return (
        f"static: no configuration at {called} can hold {held}: joint 2 or joint 3 needs at "
        f"least {floor:.{digits}f} times its limit wherever the chain reaches it within its "
        "joint limits (a bound over cells of joints 1 and 2's ranges; before any search)"
    )


def _floor_reason(robot: Robot, called: str, held: str, j: int, floor: float) -> str:
    u, limit = unit(robot, j), float(robot.effort[j])
    digits = 1
    while digits < 9 and f"{floor:.{digits}f}" == f"{limit:.{digits}f}":
        digits += 1
    how = (
        "joint 1's frame is fixed: the same in every configuration"
        if j == 0
        else "a bound over joint 1's range"
    )
    return (
        f"static: no configuration at {called} can hold {held}: joint {j + 1} needs "
        f"{'' if j == 0 else 'at least '}{floor:.{digits}f} {u} > {limit:g} {u} wherever the "
        f"chain reaches it within its joint limits ({how}; before any search)"
    )


class StaticStage(Stage):
    """Keeps the IK solutions with |tau| <= tau_max under the loads of each goal; needs one at
    every goal, searching the solution set of a goal where none of the kept ones holds (batched
    over the candidates of a chunk, goal by goal: each for those that hold at the earlier
    goals)."""

    name = "static"
    chunk = 64
    title = "generation: static"
    # the minimax (0.7 s and 42 MB to import), the batched FK's compiled walk
    imports = ("scipy.optimize", "synth.physics.kernels")

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        # Without the modules' weight only wrenches at the TCP load the joints: no masses.
        masses = task.module_gravity
        problems = [context.problem(c.composition, task, masses=masses) for c in candidates]
        goals = problems[0].goals if problems else ()
        kept: list[list[list[np.ndarray]]] = [[] for _ in candidates]
        margins: list[dict[str, float]] = [{} for _ in candidates]
        searched: list[dict[str, int]] = [{} for _ in candidates]
        rejected: dict[int, str] = {}
        for k, goal in enumerate(goals):
            overloaded = []
            for i, c in enumerate(candidates):
                if i in rejected:
                    continue
                solutions = c.solutions[k]
                assert solutions, "the kinematics stage passes only candidates with solutions"
                loads = problems[i].goal_loads(k)
                peaks = _peaks(problems[i].robot, loads, solutions)
                kept[i].append(
                    [q for q, p in zip(solutions, peaks, strict=True) if p <= 1.0 + LIMIT_RTOL]
                )
                margins[i][goal.label] = min(peaks)
                if not kept[i][k]:
                    overloaded.append(i)
            sets = [c.solutions[k] for c in candidates]
            for i, reason in _beyond_floors(overloaded, problems, k, sets).items():
                rejected[i] = reason
            overloaded = [i for i in overloaded if i not in rejected]
            for i, search in zip(
                overloaded, self._search(overloaded, candidates, problems, k), strict=True
            ):
                searched[i][goal.label] = search.starts
                if not search.found:
                    kept_count = len(candidates[i].solutions[k])
                    rejected[i] = self._reason(problems[i], k, kept_count, search)
                else:
                    kept[i][k] = list(search.found)
                    margins[i][goal.label] = _peak(
                        problems[i].robot, problems[i].goal_loads(k), search.found[0]
                    )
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
            verdicts.append(Verdict(True, "", c.with_solutions(kept[i], data=data)))
        return verdicts

    @staticmethod
    def _search(
        overloaded: list[int],
        candidates: Sequence[Candidate],
        problems: list[Problem],
        goal: int,
    ) -> list[HoldSearch]:
        """The load-aware search at one goal for the candidates overloaded there: batched
        for position goals with one load without the modules' weight, one by one otherwise."""
        if not overloaded:
            return []
        label = problems[overloaded[0]].goals[goal].label
        items = [
            (
                problems[i],
                candidates[i].solutions[goal],
                seed_rng(problems[i].seed, f"{candidates[i].name}/static/{label}"),
            )
            for i in overloaded
        ]
        first = problems[overloaded[0]]
        loads = first.goal_loads(goal)
        if first.goals[goal].waypoint.rpy is None and len(loads) == 1 and loads[0].gravity is None:
            return search_holding_many(items, goal)
        return [search_holding(problem, goal, sols, rng) for problem, sols, rng in items]

    @staticmethod
    def _reason(problem: Problem, goal: int, kept: int, search: HoldSearch) -> str:
        robot = problem.robot
        ratio = float(np.max(torque_ratio(search.tau, robot.effort)))
        loads = problem.goal_loads(goal)
        held = "the payload" if len(loads) == 1 else "both loads (before and after its change)"
        return (
            f"static: no configuration found at {problem.goals[goal].called} that holds {held} "
            f"after {kept} kept IK solutions, {search.starts} IK starts of a load-aware "
            f"solution-set search ({search.method}) and {search.descents} null-space descents; "
            f"the least loaded of {search.solutions} solutions: "
            f"{describe_excess(robot, search.tau, f'(ratio {ratio:.3f})')}"
        )
