"""Robot: FK, Jacobian, static torques, limits and reach, checked by independent means."""

from __future__ import annotations

import numpy as np
import pytest

from synth.model.composition import parse_composition
from synth.physics.robot import Robot
from tests.utils import random_compositions


def _fd_jacobian(robot: Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    J = np.zeros((3, robot.nq))
    for i in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[i] = h
        J[:, i] = (robot.tcp_position(q + dq) - robot.tcp_position(q - dq)) / (2 * h)
    return J


def _fd_angular(robot: Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    W = np.zeros((3, robot.nq))
    for i in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[i] = h
        R1, R0 = robot.tcp_pose(q + dq)[:3, :3], robot.tcp_pose(q - dq)[:3, :3]
        S = (R1 @ R0.T - R0 @ R1.T) / (4 * h)  # skew part of dR R^T
        W[:, i] = [S[2, 1], S[0, 2], S[1, 0]]
    return W


def test_jacobian_equals_finite_differences(library):
    rng = np.random.default_rng(1)
    for composition in random_compositions(library, 15, seed=2):
        robot = Robot.from_composition(composition)
        q = rng.uniform(robot.lower + 0.01, robot.upper - 0.01)
        J = robot.jacobian(q)
        assert np.allclose(J[:3], _fd_jacobian(robot, q), atol=1e-6)
        assert np.allclose(J[3:], _fd_angular(robot, q), atol=1e-6)


def test_static_torques_equal_virtual_work(library):
    """tau_i = -(F . dp/dq_i + n . dtheta/dq_i): the work of the payload on a virtual motion."""
    rng = np.random.default_rng(3)
    force, moment = np.array([3.0, -20.0, -50.0]), np.array([1.0, 2.0, -4.0])
    for composition in random_compositions(library, 10, seed=4):
        robot = Robot.from_composition(composition)
        q = rng.uniform(robot.lower + 0.01, robot.upper - 0.01)
        expected = -(_fd_jacobian(robot, q).T @ force + _fd_angular(robot, q).T @ moment)
        assert np.allclose(robot.static_torques(q, force, moment), expected, atol=1e-5)


def test_gravity_torques_equal_potential_gradient(library):
    """With the modules' weight: tau = dV/dq with V = -sum m_k g . c_k (central differences)."""
    import pinocchio as pin

    rng = np.random.default_rng(5)
    g = np.array([0.0, 0.0, -9.81])
    for composition in random_compositions(library, 5, seed=6):
        robot = Robot.from_composition(composition)
        q = rng.uniform(robot.lower + 0.01, robot.upper - 0.01)

        def potential(q: np.ndarray, robot: Robot = robot) -> float:
            pin.forwardKinematics(robot.model, robot.data, q)
            total = 0.0
            for j in range(1, robot.model.njoints):
                inertia = robot.model.inertias[j]
                com = robot.data.oMi[j].act(inertia.lever)
                total -= inertia.mass * g @ com
            return total

        h = 1e-6
        grad = np.array(
            [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(robot.nq)]
        )
        tau = robot.static_torques(q, np.zeros(3), gravity=g)
        assert np.allclose(tau, grad, atol=1e-5)


def test_limits_and_efforts(library):
    robot = Robot.from_composition(parse_composition("B-J1-L1-J2-L2-EE2", library))
    assert np.allclose(robot.lower, [-np.pi, 0.0, 0.0])
    assert np.allclose(robot.upper, [np.pi, 0.2, 0.1])
    assert np.allclose(robot.effort, [80, 75, 70])
    assert list(robot.prismatic) == [False, True, True]


def test_reach_length_eq_3(library):
    composition = parse_composition("B-J1-L1-J2-L2-EE2", library)
    assert composition.reach_length == pytest.approx(0.2 + 0.25 + 0.75 + 0.45 + 0.75 + 0.3)
    robot = Robot.from_composition(composition)
    # Straight up at q = upper: the TCP is exactly one reach length above the base.
    straight = Robot.from_composition(parse_composition("B-J1-L2-J2-L2-EE2", library))
    assert np.allclose(straight.tcp_position(straight.upper), [0, 0, straight.reach_length])
    assert robot.reach_length == composition.reach_length


def test_segments_of_a_straight_chain(library):
    robot = Robot.from_composition(parse_composition("B-J1-L2-J1-L2-EE1", library))
    segments = robot.segments(np.zeros(robot.nq))
    # base 0-0.2, J1 0.2-0.45, L2 0.45-1.2, J1 1.2-1.45, L2 1.45-2.2, EE1 2.2-2.4, all on z.
    expected = [(0, 0.2), (0.2, 0.45), (0.45, 1.2), (1.2, 1.45), (1.45, 2.2), (2.2, 2.4)]
    assert np.allclose(segments[:, :, :2], 0)
    assert np.allclose(segments[:, :, 2], expected)
    assert np.allclose(robot.joint_positions(np.zeros(3))[:, 2], [0.325, 1.325])
    assert robot.link_segments(np.zeros(3)).shape == (2, 2, 3)


def test_static_torques_many_equal_static_torques_bit_for_bit(library):
    rng = np.random.default_rng(12)
    for composition in random_compositions(library, 4, seed=13, min_dof=3, max_dof=6):
        robot = Robot.from_composition(composition)
        Q = rng.uniform(robot.lower, robot.upper, size=(20, robot.nq))
        force, moment, gravity = (3.0, -4.0, -50.0), (1.0, 0.5, -2.0), (0.0, 0.0, -9.81)
        for g in (None, gravity):
            one = np.array([robot.static_torques(q, force, moment, gravity=g) for q in Q])
            assert np.array_equal(robot.static_torques_many(Q, force, moment, gravity=g), one)


def test_a_force_alone_is_held_by_the_payload_models_gravity(library):
    """A force alone goes through one Pinocchio call (the generalised gravity of a model whose
    only mass is 1 kg at the TCP, under the force as its field): equal to the Jacobian's
    -J^T f to 1e-12 on random compositions and forces, the batched call bit for bit."""
    import pinocchio as pin

    rng = np.random.default_rng(21)
    for composition in random_compositions(library, 12, seed=22, min_dof=1, max_dof=7):
        robot = Robot.from_composition(composition)
        force = rng.normal(size=3) * 60.0
        Q = rng.uniform(robot.lower, robot.upper, size=(30, robot.nq))
        jacobians = [
            pin.computeFrameJacobian(
                robot.model, robot.data, q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
            )
            for q in Q
        ]
        expected = np.array([-(J[:3].T @ force) for J in jacobians])
        one = np.array([robot.static_torques(q, force) for q in Q])
        assert np.max(np.abs(one - expected)) <= 1e-12 * np.linalg.norm(force)
        assert np.array_equal(robot.static_torques_many(Q, force), one)
        assert np.array_equal(robot.force_torques(Q[0], force), one[0])
        assert robot.static_torques_many(Q[:0], force).shape == (0, robot.nq)
