"""Solution sets: many distinct verified IK solutions of one composition at one target.

The kinematics stage keeps at most ``max_solutions`` solutions per target, from a few random
seeds. Later tests (payload, collisions, a planner's start and goal sets) need more of the
target's solution set, and on a redundant arm that set is a manifold of self-motion. The
sampler here:

1. runs the batched screen (:func:`synth.ik.solve_batch`) on one chain repeated over many seeds
   (the given starts, then the mid-range configuration and uniform random ones);
2. walks every solution found a random step along the null space of its TCP Jacobian and
   projects the step back onto the target with the same IK, in rounds (a redundant arm's
   self-motion manifold is covered by these walks, not only by the random seeds);
3. keeps a solution only when Pinocchio's FK on the composition's URDF confirms it
   (:func:`synth.ik.verify`: error within the tolerance, within the joint limits), it differs from
   every kept one (:func:`synth.ik.distinct`) and it passes the caller's ``accept`` predicate
   (collision-free, payload held, ...).

The screen is position-only; a target with an orientation is polished with the Pinocchio solver
(:func:`synth.ik.solve_from`) on the full 6-D error, and its walks use the 6-row Jacobian.
Everything random comes from the caller's generator (e.g. :func:`synth.ik.seed_rng` of the
composition), so the same call returns the same set.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from synth.chain import ChainBatch, ChainSpec
from synth.ik import (
    IKSettings,
    Target,
    distinct,
    draw_seeds,
    joint_variables,
    solve_batch,
    solve_from,
    verify,
)
from synth.robot import Robot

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
    chain = chain_of(robot)
    accepted: list[np.ndarray] = []
    rejected: list[np.ndarray] = []
    first = [np.clip(np.asarray(s, dtype=float), robot.lower, robot.upper) for s in starts]
    random = draw_seeds(robot.lower, robot.upper, seeds, rng) if seeds > 0 else np.empty((0, 0))
    q0 = np.array(first + list(random)).reshape(-1, robot.nq)
    tried, best_error = 0, np.inf
    for round_ in range(rounds + 1):
        if len(q0) == 0:
            break
        candidates, error = _project(robot, chain, target, settings, q0)
        tried += len(q0)
        best_error = min(best_error, error)
        for q in candidates:
            if not verify(robot, target, q, settings)[0]:
                continue
            if not (distinct(accepted, q, separation) and distinct(rejected, q, separation)):
                continue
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


def _project(
    robot: Robot, chain: ChainSpec, target: Target, settings: IKSettings, q0: np.ndarray
) -> tuple[list[np.ndarray], float]:
    """IK from every start (k, nq): (converged configurations, smallest position error [m]).

    Position targets run batched on the chain; targets with an orientation are then polished
    one by one with the Pinocchio solver on the 6-D error.
    """
    batch = ChainBatch.stack([chain], len(q0))
    q, err, ok = solve_batch(batch, target.position, q0.T, settings)
    best = float(err.min())
    if target.rotation is None:
        return [q[:, i].copy() for i in np.flatnonzero(ok)], best
    polished = []
    for i in np.argsort(err, kind="stable"):
        start = q[:, i] if ok[i] else q0[i]
        qi, pos, _, success = solve_from(robot, target, start, settings)
        best = min(best, pos)
        if success:
            polished.append(qi)
    return polished, best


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
    var = joint_variables(robot)
    out = []
    for q in origins:
        J = robot.jacobian(q)[:rows]
        _, s, Vt = np.linalg.svd(J)
        rank = int(np.sum(s > 1e-9 * max(1.0, float(s[0]))))
        null = Vt[rank:]  # orthonormal rows spanning the null space
        direction = rng.standard_normal(len(null)) @ null
        size = float(np.max(np.abs(direction)))
        if size < 1e-12:
            continue
        length = rng.uniform(*step)
        moved = var.wrap(q + direction * (length / size))  # full turns wrap, others clip
        out.append(np.clip(moved, robot.lower, robot.upper))
    return np.array(out).reshape(-1, robot.nq)
