"""Solution sets: many distinct verified IK solutions of one composition at one target.

The kinematics stage keeps at most ``max_solutions`` solutions per target, from a few random
seeds. Later tests (payload, collisions, a planner's start and goal sets) need more of the
target's solution set, and on a redundant arm that set is a manifold of self-motion. The
sampler here:

1. runs the batched screen (:func:`synth.physics.ik.solve_batch`) on one chain repeated over many
   seeds (the given starts, then the mid-range configuration and uniform random ones);
2. walks every solution found a random step along the null space of its TCP Jacobian and
   projects the step back onto the target with the same IK, in rounds (a redundant arm's
   self-motion manifold is covered by these walks, not only by the random seeds);
3. keeps a solution only when it differs from every one seen before (as
   :func:`synth.physics.ik.distinct`, on a grid: :class:`Distinct`), Pinocchio's FK on the URDF
   confirms it (:func:`synth.physics.ik.verify`: error within the tolerance, within the joint
   limits) and it passes the caller's ``accept`` predicate (collision-free, payload held, ...).

A target with an orientation goes on from the position screen to the 6-D screen
(:func:`synth.physics.ik.solve_batch_pose`, the same test as Pinocchio's check), and its walks
use the 6-row Jacobian (so they keep the TCP's orientation, also about a free axis).
Everything random comes from the caller's generator (e.g. :func:`synth.physics.ik.seed_rng` of the
composition), so the same call returns the same set.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from synth.model.targets import IKSettings, Target
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import (
    draw_seeds,
    joint_variables,
    solve_batch,
    solve_batch_pose,
    verify_many,
)
from synth.physics.robot import Robot

Accept = Callable[[np.ndarray], bool]
"""A predicate on a configuration q (nq,): True when it may be kept."""


@dataclass(frozen=True)
class SolutionSearch:
    """What one search of a target's solution set found.

    Attributes:
        accepted: Distinct verified solutions that pass ``accept``, in the order found, each
            (nq,) [rad | m].
        rejected: Distinct verified solutions that ``accept`` refused (the same order).
        tried: IK starts run (seeds plus null-space walks).
        best_error: The smallest TCP position error [m] of any start (0 when one reached the
            target): with no solution, how far the search came.
    """

    accepted: tuple[np.ndarray, ...]
    rejected: tuple[np.ndarray, ...]
    tried: int
    best_error: float

    @property
    def verified(self) -> tuple[np.ndarray, ...]:
        """Every distinct verified solution, accepted first."""
        return self.accepted + self.rejected


VERIFY_BLOCK = 16
"""Distinct solutions verified at once (:func:`synth.physics.ik.verify_many`; a search that
stops at its ``count``-th accepted verifies at most this many more than it needs)."""


def chain_of(robot: Robot) -> ChainSpec:
    """The robot's composition as a z-axis chain (kept in ``robot.cache``)."""
    key = "solutions.chain"
    chain = robot.cache.get(key)
    if chain is None:
        if robot.composition is None:
            raise ValueError("the solution sampler needs a robot built from a composition")
        chain = robot.cache[key] = ChainSpec.from_composition(robot.composition)
    assert isinstance(chain, ChainSpec)
    return chain


def search_solutions(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    rng: np.random.Generator,
    count: int,
    *,
    starts: Sequence[npt.ArrayLike] = (),
    accept: Accept | None = None,
    seeds: int = 32,
    rounds: int = 3,
    step: tuple[float, float] = (0.2, 1.0),
    separation: float = 1e-3,
) -> SolutionSearch:
    """Search a target's solution set until ``count`` solutions are accepted or the budget ends.

    Args:
        robot: The composition's Pinocchio model (built from a composition).
        target: Target in the base frame (position, optional orientation).
        settings: IK settings (tolerances, iterations).
        rng: The generator of every random choice (seeds, walk directions and lengths).
        count: Accepted solutions wanted.
        starts: Configurations tried first (e.g. the kinematics stage's solutions), (nq,) each.
        accept: Predicate a verified solution must pass (None: all pass).
        seeds: Random seeds of the first round (the mid-range configuration is the first).
        rounds: Null-space walk rounds after the seeds (0: seeds only); each round walks every
            verified solution once (at most ``4 * seeds`` walks a round).
        step: Range of a walk's length, the largest joint move [rad | m], drawn uniformly.
        separation: Two solutions are distinct when they differ by more than this in some
            joint [rad | m].

    Returns:
        The accepted and refused solutions, the number of IK starts and the best error.
    """
    item = SearchItem(robot, rng, count, tuple(starts), accept)
    (found,) = search_solutions_many(
        [item], target, settings, seeds=seeds, rounds=rounds, step=step, separation=separation
    )
    return found


@dataclass(frozen=True)
class SearchItem:
    """One search of :func:`search_solutions_many` (the arguments of :func:`search_solutions`
    that differ between compositions)."""

    robot: Robot
    rng: np.random.Generator
    count: int
    starts: tuple[npt.ArrayLike, ...] = ()
    accept: Accept | None = None


Projection = tuple[np.ndarray, float]
"""The IK of a round's starts: converged configurations (c, nq) in the starts' order,
smallest position error [m]."""


def search_solutions_many(
    items: Sequence[SearchItem],
    target: Target,
    settings: IKSettings,
    *,
    seeds: int = 32,
    rounds: int = 3,
    step: tuple[float, float] = (0.2, 1.0),
    separation: float = 1e-3,
) -> list[SolutionSearch]:
    """:func:`search_solutions` of several compositions at one target, in lockstep: the
    searches' rounds run together, a round's starts of every search in one batched IK per
    number of joints (its columns are independent, so each search finds what it finds alone,
    bit for bit). Each search draws from its own generator."""
    steps = [
        _search_steps(
            item.robot,
            target,
            settings,
            item.rng,
            item.count,
            item.starts,
            item.accept,
            seeds,
            rounds,
            step,
            separation,
        )
        for item in items
    ]
    found: dict[int, SolutionSearch] = {}
    pending: dict[int, np.ndarray] = {}

    def advance(k: int, projection: Projection | None) -> None:
        try:
            pending[k] = next(steps[k]) if projection is None else steps[k].send(projection)
        except StopIteration as stop:
            found[k] = stop.value

    for k in range(len(items)):
        advance(k, None)
    while pending:
        starts = dict(pending)
        pending.clear()
        chains = {k: chain_of(items[k].robot) for k in starts}
        for k, projection in _project_many(chains, starts, target, settings).items():
            advance(k, projection)
    return [found[k] for k in range(len(items))]


def _search_steps(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    rng: np.random.Generator,
    count: int,
    starts: Sequence[npt.ArrayLike],
    accept: Accept | None,
    seeds: int,
    rounds: int,
    step: tuple[float, float],
    separation: float,
) -> Generator[np.ndarray, Projection, SolutionSearch]:
    """:func:`search_solutions` as a generator: yields each round's starts (k, nq), is sent
    their IK (:func:`_project_many`), returns the search's result."""
    chain = chain_of(robot)
    accepted: list[np.ndarray] = []
    rejected: list[np.ndarray] = []
    first = [np.clip(np.asarray(s, dtype=float), robot.lower, robot.upper) for s in starts]
    random = draw_seeds(robot.lower, robot.upper, seeds, rng) if seeds > 0 else np.empty((0, 0))
    q0 = np.array(first + list(random)).reshape(-1, robot.nq)
    tried, best_error = 0, np.inf
    seen = Distinct(robot.nq, separation)
    for round_ in range(rounds + 1):
        if len(q0) == 0:
            break
        candidates, error = yield q0
        tried += len(q0)
        best_error = min(best_error, error)
        fresh = [candidates[k].copy() for k in seen.add_rows(candidates)]
        for start in range(0, len(fresh), VERIFY_BLOCK):
            block = fresh[start : start + VERIFY_BLOCK]
            verified = verify_many(robot, target, np.array(block), settings).tolist()
            for q in itertools.compress(block, verified):
                (accepted if accept is None or accept(q) else rejected).append(q)
                if len(accepted) >= count:
                    return SolutionSearch(tuple(accepted), tuple(rejected), tried, 0.0)
        if round_ == rounds:
            break
        origins = accepted + rejected
        if len(origins) > 4 * seeds:
            picks = rng.choice(len(origins), 4 * seeds, replace=False)
            origins = [origins[i] for i in sorted(picks)]
        q0 = _walk(robot, chain, target, origins, rng, step)
    found = accepted or rejected
    return SolutionSearch(tuple(accepted), tuple(rejected), tried, 0.0 if found else best_error)


def sample_solutions(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    rng: np.random.Generator,
    count: int,
    *,
    starts: Sequence[npt.ArrayLike] = (),
    accept: Accept | None = None,
    seeds: int = 32,
    rounds: int = 3,
) -> list[np.ndarray]:
    """Up to ``count`` distinct verified IK solutions at ``target`` that pass ``accept``.

    The accepted solutions of :func:`search_solutions` (see there for the arguments).
    """
    found = search_solutions(
        robot,
        target,
        settings,
        rng,
        count,
        starts=starts,
        accept=accept,
        seeds=seeds,
        rounds=rounds,
    )
    return list(found.accepted)


class Distinct:
    """The configurations seen so far, for a quick :func:`synth.physics.ik.distinct`.

    A configuration is within ``separation`` of one seen when every joint differs from that
    one's by at most ``separation`` (``np.max(np.abs(seen - q), axis=1) <= separation`` for
    some row), tested row by row in a compiled loop
    (:func:`synth.physics.kernels.distinct_rows`; a few hundred rows a search).
    """

    def __init__(self, nq: int, separation: float):
        self._q = np.empty((64, nq))
        self._count = 0
        self._separation = float(separation)

    def add(self, q: np.ndarray) -> bool:
        """Record q (nq,); False when it is within ``separation`` of one seen before."""
        return bool(self.add_rows(np.asarray(q, dtype=float).reshape(1, -1)))

    def add_rows(self, Q: np.ndarray) -> list[int]:
        """:meth:`add` of each row of Q (k, nq), in order: the rows recorded (those not within
        ``separation`` of one seen before, nor of an earlier row recorded)."""
        from synth.physics import kernels

        Q = np.ascontiguousarray(Q, dtype=float)
        self._room(len(Q))
        fresh = np.empty(len(Q), dtype=np.int64)
        count = kernels.distinct_rows(Q, self._q, self._count, self._separation, fresh)
        self._count += count
        return fresh[:count].tolist()

    def seen(self, q: np.ndarray) -> bool:
        """q (nq,) is within ``separation`` of one recorded (q is not recorded)."""
        from synth.physics import kernels

        q = np.ascontiguousarray(q, dtype=float)
        return bool(kernels.within(q, self._q, self._count, self._separation))

    def put(self, q: np.ndarray) -> None:
        """Record q without the test."""
        self._room(1)
        self._q[self._count] = q
        self._count += 1

    def _room(self, k: int) -> None:
        """Room for k more rows."""
        if self._count + k > len(self._q):
            size = max(2 * len(self._q), self._count + k)
            grown = np.empty((size, self._q.shape[1]))
            grown[: self._count] = self._q[: self._count]
            self._q = grown


def _project_oriented(
    chain: ChainSpec, target: Target, settings: IKSettings, q0: np.ndarray
) -> Projection:
    """IK from every start (k, nq) to a target with an orientation: (converged configurations,
    smallest position error [m]).

    The position screen first, batched on the chain, then the 6-D screen
    (:func:`synth.physics.ik.solve_batch_pose`) from each start's position solution (or the
    start, where the position screen did not converge), the closest first.
    """
    batch = ChainBatch.stack([chain], len(q0))
    q, err, ok = solve_batch(batch, target.position, q0.T, settings)
    order = np.argsort(err, kind="stable")
    starts = np.where(ok[None], q, q0.T)[:, order]
    q6, pos, _, ok6 = solve_batch_pose(batch, target, starts, settings)
    return q6.T[ok6], min(float(err.min()), float(pos.min()))


def _project_many(
    chains: dict[int, ChainSpec],
    starts: dict[int, np.ndarray],
    target: Target,
    settings: IKSettings,
) -> dict[int, Projection]:
    """IK from the starts of several searches (``starts[k]``, (k, nq), on ``chains[k]``): for
    each, (converged configurations, smallest position error [m]). A target with a position
    alone in one batched IK per number of joints (the columns of each search in a row), one
    with an orientation search by search (:func:`_project_oriented`)."""
    if target.rotation is not None:
        return {k: _project_oriented(chains[k], target, settings, q) for k, q in starts.items()}
    by_dof: dict[int, list[int]] = {}
    for k in starts:
        by_dof.setdefault(chains[k].n, []).append(k)
    out: dict[int, Projection] = {}
    for members in by_dof.values():
        batch = ChainBatch.stack([chains[k] for k in members], [len(starts[k]) for k in members])
        q0 = np.concatenate([starts[k] for k in members])
        q, err, ok = solve_batch(batch, target.position, q0.T, settings)
        first = 0
        for k in members:
            columns = slice(first, first + len(starts[k]))
            first = columns.stop
            converged = columns.start + np.flatnonzero(ok[columns])
            out[k] = np.ascontiguousarray(q[:, converged].T), float(err[columns].min())
    return out


def _walk(
    robot: Robot,
    chain: ChainSpec,
    target: Target,
    origins: Sequence[np.ndarray],
    rng: np.random.Generator,
    step: tuple[float, float],
) -> np.ndarray:
    """One random step from each origin along the null space of its TCP Jacobian (3 rows, or 6
    for a target with an orientation), wrapped or clipped into the limits: (k, nq). An arm without
    redundancy has no null space and gets none."""
    rows = 3 if target.rotation is None else 6
    if robot.nq <= rows or not origins:
        return np.empty((0, robot.nq))
    Q = np.array(origins)
    batch = ChainBatch.stack([chain], len(Q))
    p_tcp, joint_origins, axes = batch.forward(Q.T)
    J = batch.jacobian(p_tcp, joint_origins, axes)  # (n, 3, k), position rows
    if rows == 6:
        J = np.concatenate([J, np.where(batch.prismatic[:, None, :], 0.0, axes)], axis=1)
    _, s, Vt = np.linalg.svd(J.transpose(2, 1, 0), full_matrices=True)  # Vt: (k, n, n)
    null = np.ones((len(Q), robot.nq), dtype=bool)
    null[:, :rows] = s <= 1e-9 * np.maximum(1.0, s[:, :1])
    z = rng.standard_normal((len(Q), robot.nq)) * null
    direction = np.einsum("ki,kij->kj", z, Vt)
    size = np.max(np.abs(direction), axis=1, keepdims=True)
    length = rng.uniform(step[0], step[1], size=(len(Q), 1))
    moved = Q + direction * (length / np.maximum(size, 1e-300))
    var = joint_variables(robot)
    return np.clip(var.wrap(moved), robot.lower, robot.upper)  # full turns wrap, others clip


def solution_pairs(
    q_start: tuple[np.ndarray, ...], q_goal: tuple[np.ndarray, ...]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """All (start, goal) solution pairs, the closest in joint space (inf-norm) first."""
    pairs = list(itertools.product(q_start, q_goal))
    if not pairs:
        return []
    S, G = np.array(q_start), np.array(q_goal)
    distance = np.max(np.abs(G[None] - S[:, None]), axis=2).ravel()  # in product order
    return [pairs[k] for k in np.argsort(distance, kind="stable")]
