"""The compiled kernels give the numpy closed forms' values bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.problem import Problem
from synth.physics.proximity import BatchedShapes
from synth.physics.robot import Robot
from tests import proximity_reference as reference
from tests.utils import LIBM_ONLY, numpy_trig_is_libm, random_compositions


def _cases(library, count: int, seed: int) -> list[tuple[BatchedShapes, np.ndarray, np.ndarray]]:
    """Shapes and frames of random compositions at random configurations, with the task's
    obstacles and with obstacles moved near the bodies (contacts, centres inside cylinders,
    self pairs within REFINE)."""
    task = Task.default()
    rng = np.random.default_rng(seed)
    cases = []
    for composition in random_compositions(library, count, seed=seed, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        chain, shapes = Problem.of(robot, task).collisions._batched
        Q = rng.uniform(robot.lower, robot.upper, size=(400, robot.nq))
        R, p = chain.frames(Q.T)
        cases.append((shapes, R, p))
        near = rng.uniform(-0.6, 0.6, size=(5, 3)) * [1.0, 1.0, 0.5] + [0.0, 0.0, 0.4]
        moved = replace(shapes, obstacle_centres=near, obstacle_radii=rng.uniform(0, 0.1, 5))
        cases.append((moved, R, p))
        cases.append(
            (replace(moved, obstacle_radii=np.zeros(0), obstacle_centres=np.zeros((0, 3))), R, p)
        )
    return cases


def _equal(ours: tuple[np.ndarray, ...], theirs: tuple[np.ndarray, ...]) -> None:
    for a, b in zip(ours, theirs, strict=True):
        assert a.shape == b.shape
        np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def cases(library):
    return _cases(library, 8, seed=17)


def test_closest_equals_the_numpy_closed_forms_bit_for_bit(cases):
    flagged = 0
    for shapes, R, p in cases:
        for overall in (False, True):
            ours = shapes.closest(R, p, overall=overall)
            _equal(ours, reference.closest(shapes, R, p, overall))
            flagged += int(ours[-1].sum())
    assert flagged > 0  # configurations handed to Coal were among them


def test_values_equal_the_numpy_closed_forms_bit_for_bit(cases):
    for shapes, R, p in cases:
        for floor in (None, 0.0, 0.01, 0.05, 0.3):
            _equal(shapes.values(R, p, floor=floor), reference.values(shapes, R, p, floor))
        _equal(shapes.obstacle_values(R, p), reference.obstacle_values(shapes, R, p))


def test_frames_equal_the_numpy_chain_walk_bit_for_bit(library):
    """One chain at many configurations (the collision model's case) and many chains at one
    configuration each."""
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    rng = np.random.default_rng(19)
    specs = [
        ChainSpec.from_composition(c)
        for c in random_compositions(library, 12, seed=23, min_dof=5, max_dof=5)
    ]
    for spec in specs:
        chain = ChainBatch.stack([spec])
        q = rng.uniform(spec.lower, spec.upper, size=(300, spec.n)).T
        _equal(chain.frames(q), reference.frames(chain, q))
    chains = ChainBatch.stack(specs, repeat=3)
    q = rng.uniform(chains.lower, chains.upper)
    _equal(chains.frames(q), reference.frames(chains, q))


def test_walk_equals_the_numpy_chain_walk_bit_for_bit(library):
    """``forward`` and ``pose`` (the IK's FK): one chain at many configurations and many
    chains at one configuration each, 2 to 7 joints, revolute and prismatic."""
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    rng = np.random.default_rng(29)
    for dof in range(2, 8):
        specs = [
            ChainSpec.from_composition(c)
            for c in random_compositions(library, 8, seed=31 + dof, min_dof=dof, max_dof=dof)
        ]
        for spec in specs[:3]:
            chain = ChainBatch.stack([spec])
            q = rng.uniform(spec.lower, spec.upper, size=(200, spec.n)).T
            _equal(chain.pose(q), reference.walk(chain, q, True))
        chains = ChainBatch.stack(specs, repeat=4)
        q = rng.uniform(chains.lower, chains.upper)
        q[:, ::5] = 0.0
        _equal(chains.pose(q), reference.walk(chains, q, True))
        p, origins, axes = chains.forward(q)
        _, p_ref, origins_ref, axes_ref = reference.walk(chains, q, False)
        _equal((p, origins, axes), (p_ref, origins_ref, axes_ref))
