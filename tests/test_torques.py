"""Holding torques and the limit test: the quick paths against the plain formulas."""

from __future__ import annotations

import numpy as np

from synth.physics.robot import Robot
from synth.physics.torques import LIMIT_RTOL, Load, holding_torques, holds_payload
from tests.utils import random_compositions


def test_holds_payload_is_eq5s_test_on_random_loads(library):
    rng = np.random.default_rng(31)
    seen = {True: 0, False: 0}
    for composition in random_compositions(library, 10, seed=32, min_dof=2, max_dof=7):
        robot = Robot.from_composition(composition)
        loads = [
            Load(rng.normal(size=3) * 40.0, np.zeros(3)),
            Load(rng.normal(size=3) * 40.0, rng.normal(size=3) * 5.0),
            Load(rng.normal(size=3) * 40.0, np.zeros(3), np.array([0.0, 0.0, -9.81])),
        ]
        assert loads[0].force_only and not loads[1].force_only and not loads[2].force_only
        for load in loads:
            for q in rng.uniform(robot.lower, robot.upper, size=(20, robot.nq)):
                tau = robot.static_torques(q, load.force, load.moment, gravity=load.gravity)
                assert np.array_equal(holding_torques(robot, load, q), tau)
                expected = bool(np.all(np.abs(tau) <= robot.effort * (1.0 + LIMIT_RTOL)))
                assert holds_payload(robot, load, q) == expected
                seen[expected] += 1
    assert seen[True] and seen[False]


def test_check_path_finds_the_first_excess_as_every_sample_would(library):
    """check_path looks at every COARSE-th sample first; its verdict, reason and ratio equal
    those from the torques at every sample (the first excess), on random paths and loads."""
    from synth.physics.path import sample_times
    from synth.physics.torques import check_path, describe_excess, torque_ratio

    outcomes = {True: 0, False: 0}
    for robot, load, path in _loaded_paths(library, 33, 34):
        ok, reason, peak = check_path(robot, load, path, 0.004)
        times = np.union1d(sample_times(0.004), path.breaks)
        tau = robot.static_torques_many(path.at(times), load.force)
        over = np.flatnonzero(np.any(np.abs(tau) > robot.effort * (1.0 + LIMIT_RTOL), axis=1))
        if len(over):
            k = over[0]
            assert not ok
            assert reason == describe_excess(robot, tau[k], f"at t = {times[k]:.3f}")
            assert peak == float(np.max(torque_ratio(tau[k], robot.effort)))
        else:
            assert peak == float(np.max(torque_ratio(tau, robot.effort)))
        outcomes[bool(len(over))] += 1
    assert outcomes[True] and outcomes[False]


def _loaded_paths(library, seed: int, compositions_seed: int):
    """(robot, load, path): cubic paths between random configurations of 12 random
    compositions (2 to 7 DOF), each under 20, 60 and 120 N down at the TCP."""
    from synth.physics.path import JointPath

    rng = np.random.default_rng(seed)
    for composition in random_compositions(
        library, 12, seed=compositions_seed, min_dof=2, max_dof=7
    ):
        robot = Robot.from_composition(composition)
        for scale in (20.0, 60.0, 120.0):
            load = Load(np.array([0.0, 0.0, -scale]), np.zeros(3))
            a, b = rng.uniform(robot.lower, robot.upper, size=(2, robot.nq))
            yield robot, load, JointPath.cubic(a, b)


def test_the_bound_at_the_chain_length_equals_the_general_bound(library):
    from synth.physics.torques import TorqueCertifier

    rng = np.random.default_rng(35)
    for composition in random_compositions(library, 10, seed=36, min_dof=2, max_dof=7):
        robot = Robot.from_composition(composition)
        for load in (
            Load(np.array([0.0, 0.0, -50.0]), np.zeros(3)),
            Load(np.array([0.0, 3.0, -50.0]), np.array([1.0, 0.0, 2.0]), np.array([0, 0, -9.81])),
        ):
            certifier = TorqueCertifier(robot, load)
            dq = np.abs(rng.normal(size=(40, robot.nq))) * 0.05
            L = np.broadcast_to(certifier.L, dq.shape)
            assert np.array_equal(certifier.bound(dq, L, L), certifier._bound_at_length(dq))


def test_a_coarse_excess_is_a_failure_of_check_path(library):
    """fails_at_coarse is True exactly when a coarse sample's torques exceed a limit, and
    then check_path fails; on random paths and loads both ways occur."""
    from synth.physics.path import times_with
    from synth.physics.torques import COARSE, check_path, fails_at_coarse

    seen = {True: 0, False: 0}
    for robot, load, path in _loaded_paths(library, 37, 38):
        coarse = fails_at_coarse(robot, load, path, 0.004)
        Q = path.at(times_with(0.004, path.breaks))[::COARSE]
        tau = robot.static_torques_many(Q, load.force)
        assert coarse == bool(np.any(np.abs(tau) > robot.effort * (1.0 + LIMIT_RTOL)))
        if coarse:
            assert not check_path(robot, load, path, 0.004)[0]
        seen[coarse] += 1
    assert seen[True] and seen[False]


def test_the_batched_levers_are_pinocchios(library):
    """The certifier's levers of many intervals (its chain, built when first needed) against
    Pinocchio's of each configuration."""
    from synth.physics.torques import TorqueCertifier

    rng = np.random.default_rng(37)
    for composition in random_compositions(library, 10, seed=38, min_dof=2, max_dof=7):
        robot = Robot.from_composition(composition)
        certifier = TorqueCertifier(robot, Load(np.array([0.0, 0.0, -50.0]), np.zeros(3)))
        assert "chain" not in certifier.__dict__
        Q = rng.uniform(robot.lower, robot.upper, (12, robot.nq))
        batched = certifier._levers(Q)
        assert certifier.chain is not None
        revolute = ~robot.prismatic
        single = np.array([robot.levers(q) for q in Q])
        assert np.allclose(batched[:, revolute], single[:, revolute], rtol=0, atol=1e-12)
