"""Load-aware IK, batched: configurations at a target that hold a payload, for many chains at once.

For each target (a chain, a TCP position, the joints' limits tau_max) the search looks for a
configuration q on the target (TCP within the tolerance) that minimises the worst load ratio
``max_i |tau_i(q)| / tau_max_i`` with ``tau = -J(q)^T F``, the torques that hold the wrench
``F = (f, n)`` at the TCP. It is an elitist random search over the target's solution set:

1. IK (:func:`synth.physics.ik.solve_batch`) from the given starts and ``seeds`` seeds per target
   (the mid-range configuration, then uniform random ones);
2. ``rounds`` times: the ``elite`` least loaded solutions of each target that differ from each
   other by more than ``spread`` in some joint (the least loaded of its neighbourhood each:
   several branches of the solution set stay in the search, not only the neighbours of the
   best one) each take ``walks`` random steps along the null space of their TCP Jacobian
   (lengths log-uniform in ``step``), and the steps are projected back onto the target with
   the same IK;
3. a target stops as soon as ``want`` of its solutions hold (ratio <= 1 + 1e-9).

Every target of one call shares the batch (all chains have the same number of joints), so a
round costs one batched IK whatever the number of targets. The torques here come from the
batched chain kinematics; callers confirm what they keep with Pinocchio.
Each target draws from its own generator, so its result does not depend on the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.targets import IKSettings
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import FULL_TURN, draw_seeds, solve_batch

LIMIT_RTOL = 1e-9
"""Relative tolerance on the limits (as :data:`synth.funnel.stage.LIMIT_RTOL`)."""


@dataclass(frozen=True)
class HoldingBudget:
    """The size of the search per target.

    Attributes:
        seeds: Random seeds (the first is the mid-range configuration).
        rounds: Null-space walk rounds.
        elite: Least loaded solutions walked from in each round.
        walks: Walks per elite solution and round.
        step: Range of a walk's length, its largest joint move [rad | m], drawn log-uniformly
            (large steps explore, small ones refine).
        spread: Elite solutions differ by more than this in some joint [rad | m].
    """

    seeds: int = 32
    rounds: int = 4
    elite: int = 4
    walks: int = 8
    step: tuple[float, float] = (0.01, 0.8)
    spread: float = 0.3

    @property
    def starts(self) -> int:
        """The most IK starts per target (besides the given ones)."""
        return self.seeds + self.rounds * self.elite * self.walks


@dataclass(frozen=True)
class HoldingTarget:
    """One target of the search.

    Attributes:
        chain: The composition's chain.
        position: p_base_target [m], shape (3,).
        effort: tau_max [N m | N], shape (n,).
        starts: Configurations tried first, (k, n) (e.g. the kinematics stage's solutions).
        rng: The generator of this target's seeds and walks.
    """

    chain: ChainSpec
    position: np.ndarray
    effort: np.ndarray
    starts: np.ndarray
    rng: np.random.Generator


@dataclass(frozen=True)
class HoldingResult:
    """What the search found at one target.

    Attributes:
        holding: Configurations that hold the payload by the chain's torques, least loaded
            first, each (n,) (empty when none was found).
        least: The least loaded distinct configurations on the target found, least loaded
            first (at most ``elite`` of them; empty when none reached the target).
        ratio: The first one's worst load ratio max_i |tau_i| / tau_max_i (inf: none).
        solutions: Configurations on the target whose loads were compared.
        starts: IK starts run.
    """

    holding: tuple[np.ndarray, ...]
    least: tuple[np.ndarray, ...]
    ratio: float
    solutions: int
    starts: int


def load_ratios(
    batch: ChainBatch,
    q: np.ndarray,
    effort: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
) -> np.ndarray:
    """|tau_i| / tau_max_i for configurations q (n, M) of a batch, shape (n, M).

    ``tau_i = -(J_lin_i . f + J_ang_i . n)`` with the TCP Jacobian's columns: for a revolute
    joint ``a_i x (p_tcp - o_i)`` and ``a_i``, for a prismatic one ``a_i`` and 0.
    """
    p_tcp, origins, axes = batch.forward(q)
    J = batch.jacobian(p_tcp, origins, axes)  # (n, 3, M)
    tau = np.einsum("njm,j->nm", J, force)
    tau += np.where(batch.prismatic, 0.0, np.einsum("njm,j->nm", axes, moment))
    return np.abs(tau) / effort


def null_walks(
    batch: ChainBatch,
    q: np.ndarray,
    rngs: Sequence[np.random.Generator],
    step: tuple[float, float],
) -> np.ndarray:
    """One random step from each configuration q (n, M) along the null space of its TCP
    position Jacobian, wrapped (full-turn joints) or clipped into the limits: (n, M).
    Column m draws from ``rngs[m]``."""
    n, M = q.shape
    p_tcp, origins, axes = batch.forward(q)
    J = batch.jacobian(p_tcp, origins, axes).transpose(2, 1, 0)  # (M, 3, n)
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    null = np.ones((M, n), dtype=bool)
    null[:, :3] = s <= 1e-9 * np.maximum(1.0, s[:, :1])
    runs = _runs(rngs)  # each generator draws as it would column by column, in one call
    z = np.concatenate([r.standard_normal((k, n)) for r, k in runs]).reshape(M, n) * null
    low, high = np.log(step[0]), np.log(step[1])
    length = np.exp(np.concatenate([r.uniform(low, high, k) for r, k in runs]).reshape(M))
    direction = np.einsum("mi,mij->mj", z, Vt).T  # (n, M)
    size = np.maximum(np.max(np.abs(direction), axis=0), 1e-300)
    moved = q + direction * (length / size)
    full = (batch.upper - batch.lower) >= FULL_TURN
    wrapped = (moved - batch.lower) % (2.0 * np.pi) + batch.lower
    return np.clip(np.where(full, wrapped, moved), batch.lower, batch.upper)


def _runs(rngs: Sequence[np.random.Generator]) -> list[tuple[np.random.Generator, int]]:
    """Consecutive columns that draw from the same generator: (generator, count), in order."""
    runs: list[tuple[np.random.Generator, int]] = []
    for r in rngs:
        if runs and runs[-1][0] is r:
            runs[-1] = (r, runs[-1][1] + 1)
        else:
            runs.append((r, 1))
    return runs


def search_holding_batch(
    targets: Sequence[HoldingTarget],
    force: np.ndarray,
    moment: np.ndarray,
    settings: IKSettings,
    budget: HoldingBudget = HoldingBudget(),
    want: int = 1,
) -> list[HoldingResult]:
    """The least loaded configurations at each target (chains with the same number of joints).

    Args:
        targets: The targets.
        force: f [N], the force the payload exerts on the TCP, base axes.
        moment: n [N m], its moment.
        settings: IK tolerance and iterations (shared by all targets).
        budget: Seeds and walks per target.
        want: A target stops once this many of its solutions hold.

    Returns:
        One result per target, in order.
    """
    T = len(targets)
    every = ChainBatch.stack([t.chain for t in targets])  # column i: target i's chain
    holding: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(T)]
    pool: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(T)]  # on target, by ratio
    starts = [0] * T
    q0 = [
        np.concatenate([t.starts.reshape(-1, t.chain.n), _seeds(t, budget.seeds)]) for t in targets
    ]
    for round_ in range(budget.rounds + 1):
        open_ = [i for i in range(T) if len(holding[i]) < want and len(q0[i])]
        if not open_:
            break
        owner = np.concatenate([np.full(len(q0[i]), i) for i in open_])
        batch = every.take(owner)
        Q0 = np.concatenate([q0[i] for i in open_]).T
        position = np.stack([targets[i].position for i in owner], axis=1)
        q, _, ok = solve_batch(batch, position, Q0, settings)
        effort = np.stack([targets[i].effort for i in owner], axis=1)
        ratio = load_ratios(batch, q, effort, force, moment).max(axis=0)
        for i in open_:
            starts[i] += len(q0[i])
        for m in np.flatnonzero(ok):
            i = int(owner[m])
            entry = (float(ratio[m]), q[:, m].copy())
            pool[i].append(entry)
            if entry[0] <= 1.0 + LIMIT_RTOL:
                holding[i].append(entry)
        if round_ == budget.rounds:
            break
        q0 = [np.empty((0, t.chain.n)) for t in targets]
        elites = {
            i: _elite(pool[i], budget.elite, budget.spread) for i in open_ if len(holding[i]) < want
        }
        walkers = [i for i, e in elites.items() if e and targets[i].chain.n > 3]
        if not walkers:
            continue
        owner = np.concatenate([np.full(len(elites[i]) * budget.walks, i) for i in walkers])
        origins = np.concatenate([np.repeat(np.array(elites[i]), budget.walks, 0) for i in walkers])
        rngs = [targets[i].rng for i in owner]
        batch = every.take(owner)
        moved = null_walks(batch, origins.T, rngs, budget.step).T
        for i in walkers:
            q0[i] = moved[owner == i]
    results = []
    for i in range(T):
        holding[i].sort(key=lambda e: e[0])
        least = tuple(_elite(pool[i], budget.elite, budget.spread))
        ratio = pool[i][0][0] if pool[i] else np.inf
        held = tuple(q for _, q in holding[i])
        results.append(HoldingResult(held, least, ratio, len(pool[i]), starts[i]))
    return results


def _seeds(target: HoldingTarget, count: int) -> np.ndarray:
    if count <= 0:
        return np.empty((0, target.chain.n))
    return draw_seeds(target.chain.lower, target.chain.upper, count, target.rng)


def _elite(pool: list[tuple[float, np.ndarray]], count: int, separation: float) -> list[np.ndarray]:
    """The ``count`` least loaded configurations of a pool that differ from each other by more
    than ``separation`` in some joint (sorts the pool): in order of load, each one farther than
    ``separation`` from all chosen before it (compared a slice of 32 at a time)."""
    pool.sort(key=lambda e: e[0])
    chosen: list[np.ndarray] = []
    for start in range(0, len(pool), 32):
        if len(chosen) >= count:
            break
        Q = np.array([q for _, q in pool[start : start + 32]])
        free = np.ones(len(Q), dtype=bool)
        for c in chosen:
            free &= np.max(np.abs(Q - c), axis=1) > separation
        for k in np.flatnonzero(free):
            if not free[k]:
                continue
            chosen.append(Q[k])
            if len(chosen) == count:
                break
            free[k:] &= np.max(np.abs(Q[k:] - Q[k]), axis=1) > separation
    return chosen
