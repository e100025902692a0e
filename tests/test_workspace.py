"""Workspace bounds contain every reachable TCP position, and reject only unreachable targets."""

from __future__ import annotations

import numpy as np

from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import draw_seeds, solve_batch
from synth.physics.workspace import WorkspaceBounds
from tests.utils import random_compositions


def _random_batch(rng: np.random.Generator, n: int, M: int) -> ChainBatch:
    """M chains of n joints with random fixed transforms, joint types and limits."""
    Q, _ = np.linalg.qr(rng.normal(size=(n + 1, M, 3, 3)))
    R = np.ascontiguousarray(Q.transpose(0, 2, 3, 1))  # (n+1, 3, 3, M)
    p = rng.normal(scale=0.4, size=(n + 1, 3, M))
    prismatic = rng.random((n, M)) < 0.3
    lower = np.where(prismatic, rng.uniform(-0.3, 0.1, (n, M)), rng.uniform(-np.pi, 0, (n, M)))
    upper = lower + np.where(prismatic, rng.uniform(0, 0.4, (n, M)), rng.uniform(0, np.pi, (n, M)))
    return ChainBatch(R, p, prismatic, lower, upper)


def _sampled_tcp(batch: ChainBatch, rng: np.random.Generator, count: int) -> np.ndarray:
    """TCP positions (count, 3, M) at random configurations, limits included."""
    out = []
    for k in range(count):
        u = rng.random(batch.lower.shape)
        if k % 4 == 0:  # corners of the ranges too
            u = np.round(u)
        q = batch.lower + u * (batch.upper - batch.lower)
        out.append(batch.forward(q)[0])
    return np.array(out)


def test_bounds_contain_every_sampled_tcp_of_random_chains():
    rng = np.random.default_rng(3)
    for n in (1, 2, 4, 7):
        batch = _random_batch(rng, n, 300)
        bounds = WorkspaceBounds.of(batch)
        for p in _sampled_tcp(batch, rng, 40):
            for m in range(0, batch.size, 37):  # gap() takes one point for all chains
                assert bounds.gap(p[:, m])[m] <= 1e-9


def test_bounds_contain_every_sampled_tcp_of_paper_compositions(library):
    rng = np.random.default_rng(4)
    for dof in (2, 4, 6, 7):
        compositions = random_compositions(library, 60, seed=dof, min_dof=dof, max_dof=dof)
        batch = ChainBatch.stack([ChainSpec.from_composition(c) for c in compositions])
        bounds = WorkspaceBounds.of(batch)
        for p in _sampled_tcp(batch, rng, 30):
            gaps = np.array([bounds.gap(p[:, m])[m] for m in range(batch.size)])
            assert gaps.max() <= 1e-9


def test_bounds_are_exact_for_one_revolute_joint():
    """One joint turning an offset point: the TCP's circle, rho and z exact."""
    R = np.tile(np.eye(3)[:, :, None], (2, 1, 1, 1))
    p = np.array([[0.0, 0.0, 0.5], [0.3, 0.4, 0.2]])[:, :, None]
    batch = ChainBatch(R, p, np.zeros((1, 1), bool), np.full((1, 1), -1.0), np.full((1, 1), 1.0))
    bounds = WorkspaceBounds.of(batch)
    assert np.allclose(bounds.rho[:, 0], [0.5, 0.5])
    assert np.allclose(bounds.z[:, 0], [0.2, 0.2])
    # A point on the circle's axis, 0.1 above it: 0.5 m away radially, 0.1 m up.
    assert np.isclose(bounds.gap(np.array([0.0, 0.0, 0.8]))[0], 0.5)
    assert bounds.gap(np.array([0.5, 0.0, 0.7]))[0] <= 1e-12  # on the circle


def test_screened_targets_defeat_ik_from_many_seeds(library):
    """The screen against the full test: what it rejects, 64-seed IK never reaches."""
    paper_task = Task.default()
    rng = np.random.default_rng(5)
    compositions = random_compositions(library, 200, seed=11, min_dof=5, max_dof=5)
    specs = [ChainSpec.from_composition(c) for c in compositions]
    target = paper_task.target(paper_task.start)
    gap = WorkspaceBounds.of(ChainBatch.stack(specs)).gap(target.position)
    rejected = np.flatnonzero(gap > 1e-4)
    kept = np.flatnonzero(gap <= 1e-4)
    assert len(rejected) > 50 and len(kept) > 5  # the sample exercises both sides
    S = 64
    batch = ChainBatch.stack([specs[i] for i in rejected], repeat=S)
    seeds = np.concatenate([draw_seeds(specs[i].lower, specs[i].upper, S, rng) for i in rejected])
    _, err, ok = solve_batch(
        batch, target.position, seeds.T, paper_task.ik_settings(paper_task.start)
    )
    assert not ok.any()
    # The bound is a lower bound on the error any seed ends with.
    assert np.all(err.reshape(-1, S).min(axis=1) >= gap[rejected] - 1e-9)
