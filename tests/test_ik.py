"""IK: convergence, limits, determinism, misses, and the two implementations against each other."""

from __future__ import annotations

import numpy as np
import pytest

from synth.model.composition import parse_composition
from synth.model.targets import IKSettings, Target
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import draw_seeds, seed_rng, solve, solve_batch, verify
from synth.physics.robot import Robot
from tests.ik_reference import _solve_sym3, solve_batch_numpy
from tests.utils import LIBM_ONLY, numpy_trig_is_libm, random_compositions

SETTINGS = IKSettings()


def _reachable_targets(library, count: int, seed: int):
    """(composition, robot, target) with the target the FK of a random configuration."""
    rng = np.random.default_rng(seed)
    out = []
    for composition in random_compositions(library, count, seed=seed, min_dof=4):
        robot = Robot.from_composition(composition)
        q = rng.uniform(robot.lower, robot.upper)
        out.append((composition, robot, robot.tcp_position(q)))
    return out


def test_batch_converges_within_limits(library):
    cases = _reachable_targets(library, 40, seed=21)
    solved = 0
    for composition, robot, target in cases:
        spec = ChainSpec.from_composition(composition)
        seeds = draw_seeds(spec.lower, spec.upper, 8, seed_rng(0, composition.name)).T
        q, err, ok = solve_batch(ChainBatch.stack([spec], 8), target, seeds, SETTINGS)
        assert np.all(q >= spec.lower[:, None] - 1e-12) and np.all(q <= spec.upper[:, None] + 1e-12)
        if ok.any():
            solved += 1
            best = q[:, int(np.argmin(err))]
            assert np.linalg.norm(robot.tcp_position(best) - target) <= SETTINGS.tolerance
    assert solved == len(cases)  # every target is the FK of some configuration


def test_pinocchio_solver_converges_within_limits(library):
    for composition, robot, target in _reachable_targets(library, 25, seed=22):
        solutions = solve(robot, Target(target), SETTINGS, rng=np.random.default_rng(0))
        assert solutions, composition.name
        for q in solutions:
            ok, error = verify(robot, Target(target), q, SETTINGS)
            assert ok and error <= 1e-4
            assert robot.within_limits(q)


def test_prismatic_limits_are_respected_without_clipping(library):
    """A target that needs the prismatic joints beyond their range is not reached."""
    robot = Robot.from_composition(parse_composition("B-J2-L2-EE2", library))
    top = robot.tcp_position(robot.upper)
    assert not solve(robot, Target(top + np.array([0.0, 0.0, 0.01])), SETTINGS)
    q = solve(robot, Target(top - np.array([0.0, 0.0, 0.05])), SETTINGS)[0]
    assert robot.within_limits(q) and abs(q.sum() - 0.25) <= 1e-4


def test_unreachable_target_is_reported_with_its_distance(library):
    composition = parse_composition("B-J1-L1-J1-L1-EE1", library)
    spec = ChainSpec.from_composition(composition)
    target = np.array([5.0, 0.0, 0.0])
    seeds = draw_seeds(spec.lower, spec.upper, 8, seed_rng(0, composition.name)).T
    _, err, ok = solve_batch(ChainBatch.stack([spec], 8), target, seeds, SETTINGS)
    assert not ok.any()
    assert err.min() >= 5.0 - composition.reach_length - 1e-9


def test_seeds_are_deterministic_per_composition():
    lower, upper = np.array([-1.0, 0.0]), np.array([1.0, 0.2])
    a = draw_seeds(lower, upper, 5, seed_rng(3, "B-J1-L1-EE1"))
    b = draw_seeds(lower, upper, 5, seed_rng(3, "B-J1-L1-EE1"))
    c = draw_seeds(lower, upper, 5, seed_rng(4, "B-J1-L1-EE1"))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.allclose(a[0], [0.0, 0.1])  # the first seed is mid-range


def test_batch_result_does_not_depend_on_batch_neighbours(library):
    compositions = random_compositions(library, 6, seed=30, min_dof=6, max_dof=6)
    specs = [ChainSpec.from_composition(c) for c in compositions]
    seeds = np.concatenate(
        [
            draw_seeds(s.lower, s.upper, 4, seed_rng(0, c.name))
            for s, c in zip(specs, compositions, strict=True)
        ]
    ).T
    target = np.array([1.5, 1.5, 2.0])
    q_all, err_all, _ = solve_batch(ChainBatch.stack(specs, 4), target, seeds, SETTINGS)
    q_one, err_one, _ = solve_batch(
        ChainBatch.stack(specs[2:3], 4), target, seeds[:, 8:12], SETTINGS
    )
    assert np.array_equal(q_all[:, 8:12], q_one) and np.array_equal(err_all[8:12], err_one)


@pytest.mark.parametrize("share", [0.0, 0.3, 1.0])
def test_the_compiled_solver_is_the_numpy_solver_bit_for_bit(library, share):
    """Every seed's iterate and error as the batched numpy solver gives them (whenever it
    compacts its state: never, 0; at every stop, 1), on chains with prismatic joints, on
    the same chains with some joints given a full turn (wrapped), reachable and unreachable
    targets, one target for all or one per seed."""
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    compositions = random_compositions(library, 40, seed=31, min_dof=3, max_dof=7)
    rng = np.random.default_rng(32)
    checked = wrapped = 0
    for n in sorted({c.dof for c in compositions}):
        specs = [ChainSpec.from_composition(c) for c in compositions if c.dof == n]
        seeds = np.concatenate([draw_seeds(s.lower, s.upper, 8, rng) for s in specs]).T
        batch = ChainBatch.stack(specs, 8)
        lower, upper = batch.lower.copy(), batch.upper.copy()
        turn = (rng.random(lower.shape) < 0.3) & ~batch.prismatic
        lower[turn], upper[turn] = -np.pi, np.pi  # full turns: the wrap's branch
        turned = ChainBatch(batch.R, batch.p, batch.prismatic, lower, upper)
        per_seed = rng.uniform(-1.0, 1.5, size=(3, batch.size))
        for chains in (batch, turned):
            for target in (np.array([0.3, -0.5, 0.6]), np.array([1.5, 1.5, 2.0]), per_seed):
                ours = solve_batch(chains, target, seeds, SETTINGS)
                theirs = solve_batch_numpy(chains, target, seeds, SETTINGS, compact_below=share)
                for a, b in zip(ours, theirs, strict=True):
                    assert a.tobytes() == b.tobytes()
                checked += batch.size
        wrapped += int(turn.sum())
    assert checked > 1000 and wrapped > 50


def test_orientation_target(library):
    robot = Robot.from_composition(
        parse_composition("B-J1-L3-J1-L3-J1-L1-J1-L3-J1-L1-EE1", library)
    )
    rng = np.random.default_rng(5)
    q_true = rng.uniform(robot.lower, robot.upper)
    T = robot.tcp_pose(q_true)
    target = Target(T[:3, 3], T[:3, :3])
    seeds = np.vstack(
        [q_true + rng.normal(scale=0.3, size=robot.nq)]
        + [rng.uniform(robot.lower, robot.upper) for _ in range(15)]
    )
    solutions = solve(robot, target, SETTINGS, seeds=np.clip(seeds, robot.lower, robot.upper))
    assert solutions
    for q in solutions:
        pose = robot.tcp_pose(q)
        assert np.linalg.norm(pose[:3, 3] - T[:3, 3]) <= 1e-4
        angle = np.arccos(np.clip((np.trace(pose[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1))
        assert angle <= SETTINGS.orientation_tolerance


@pytest.mark.parametrize("seed", [40, 41])
def test_batch_and_pinocchio_solvers_agree_on_reachability(library, seed):
    """The screen and the reference solver find the same targets reachable (FK targets are)."""
    for composition, robot, target in _reachable_targets(library, 10, seed=seed):
        spec = ChainSpec.from_composition(composition)
        seeds = draw_seeds(spec.lower, spec.upper, 8, seed_rng(0, composition.name))
        _, _, ok = solve_batch(ChainBatch.stack([spec], 8), target, seeds.T, SETTINGS)
        reference = solve(robot, Target(target), SETTINGS, seeds=seeds)
        assert bool(ok.any()) == bool(reference)


def _sym3_written_out(A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The adjugate solve of (3, 3, M) symmetric systems, term by term."""
    a, b, c, d, e, f = A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2]
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    inv_det = 1.0 / (a * c00 + b * c01 + c * c02)
    return np.stack(
        [
            (c00 * r[0] + c01 * r[1] + c02 * r[2]) * inv_det,
            (c01 * r[0] + c11 * r[1] + c12 * r[2]) * inv_det,
            (c02 * r[0] + c12 * r[1] + c22 * r[2]) * inv_det,
        ]
    )


def test_the_batched_3x3_solve_equals_the_written_out_adjugate_bit_for_bit():
    rng = np.random.default_rng(4)
    for M in (1, 3, 40, 129):
        for _ in range(50):
            J = rng.standard_normal((6, 3, M)) * rng.uniform(0.01, 3.0)
            A = (J[:, :, None, :] * J[:, None, :, :]).sum(axis=0)
            for i in range(3):
                A[i, i] += 1e-4
            r = rng.standard_normal((3, M))
            y = _solve_sym3(A, r)
            assert y.tobytes() == _sym3_written_out(A, r).tobytes()
            assert np.allclose(np.einsum("ijm,jm->im", A, y), r, atol=1e-6)


def test_every_seed_of_a_batch_ends_as_it_does_alone_bit_for_bit(library):
    # seeds stop at different iterations: the stopped ones idle in the batch until half of
    # it has stopped, and none of that may change a running seed's numbers
    for composition, robot, target in _reachable_targets(library, 4, seed=12):
        spec = ChainSpec.from_composition(composition)
        seeds = draw_seeds(robot.lower, robot.upper, 48, seed_rng(3, composition.name)).T
        q, err, ok = solve_batch(ChainBatch.stack([spec], 48), target, seeds, SETTINGS)
        for m in range(48):
            q1, err1, ok1 = solve_batch(
                ChainBatch.stack([spec]), target, seeds[:, m : m + 1], SETTINGS
            )
            assert q[:, m].tobytes() == q1[:, 0].tobytes()
            assert err[m].tobytes() == err1[0].tobytes() and ok[m] == ok1[0]
