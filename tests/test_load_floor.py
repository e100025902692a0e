"""Torque floors: lower bounds on the first two joints' payload torques over a target's whole
solution set, checked against sampled configurations and a hand-made case."""

from __future__ import annotations

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.load_floor import beyond_floors, torque_floors
from synth.physics.robot import Robot
from synth.physics.workspace import WorkspaceBounds
from tests.test_workspace import _random_batch
from tests.utils import random_compositions


def _chain_torques(batch: ChainBatch, q: np.ndarray, f: np.ndarray, n: np.ndarray) -> np.ndarray:
    """-J^T F from the batch's Jacobian columns (revolute: a x r and a; prismatic: a, 0)."""
    p, origins, axes = batch.forward(q)
    J = batch.jacobian(p, origins, axes)
    tau = np.einsum("njm,j->nm", J, f) + np.where(
        batch.prismatic, 0.0, np.einsum("njm,j->nm", axes, n)
    )
    return -tau


def test_gaps_at_many_points_equal_gap():
    rng = np.random.default_rng(1)
    batch = _random_batch(rng, 4, 30)
    bounds = WorkspaceBounds.of(batch)
    points = rng.normal(scale=1.5, size=(3, 5, 30))
    many = bounds.gaps(points)
    for k in range(5):
        for m in range(30):
            assert np.isclose(many[k, m], bounds.gap(points[:, k, m])[m], atol=1e-12)


def test_floors_stay_below_the_torques_of_random_chains():
    """At the TCP of a random configuration (and within the tolerance of it), the floors
    never exceed the configuration's own |tau_1|, |tau_2| (random forces and moments)."""
    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 5):
        batch = _random_batch(rng, n, 40)
        for _ in range(6):
            f, moment = rng.normal(scale=30.0, size=3), rng.normal(scale=5.0, size=3)
            q = batch.lower + rng.random(batch.lower.shape) * (batch.upper - batch.lower)
            tcp = batch.forward(q)[0]
            tau = np.abs(_chain_torques(batch, q, f, moment))
            for m in range(batch.size):
                one = batch.take(np.array([m]))
                for tolerance in (0.0, 1e-3):
                    offset = rng.normal(size=3)
                    point = tcp[:, m] + tolerance * offset / np.linalg.norm(offset)
                    floors = torque_floors(one, point, f, moment, tolerance)[: min(2, n), 0]
                    assert np.all(floors <= tau[: min(2, n), m] + 1e-9)


def test_floors_stay_below_pinocchios_torques_on_paper_compositions(library):
    rng = np.random.default_rng(3)
    f, moment = np.array([0.0, 0.0, -50.0]), np.zeros(3)
    for composition in random_compositions(library, 30, seed=4, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        one = ChainBatch.stack([ChainSpec.from_composition(composition)])
        for _ in range(4):
            q = rng.uniform(robot.lower, robot.upper)
            tau = np.abs(robot.static_torques(q, f, moment))
            floors = torque_floors(one, robot.tcp_position(q), f, moment, 1e-4)[:, 0]
            assert np.all(floors <= tau[:2] + 1e-9)


def test_joint_2s_floor_is_close_on_a_hand_made_chain():
    """Joint 1 turns about the vertical; joint 2, 1 m up on its axis, turns about a horizontal
    axis by at most 0.01 rad and carries the TCP 0.5 m out across it: under 50 N down, joint
    2 needs 50 x 0.5 cos(q_2) >= 24.9988 N m wherever joint 1 is, joint 1 needs nothing."""
    to_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z -> x
    R = np.stack([np.eye(3), to_x, np.eye(3)])[..., None]
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.5, 0.0]])[..., None]
    batch = ChainBatch(
        R, p, np.zeros((2, 1), bool), np.array([[-np.pi], [-0.01]]), np.array([[np.pi], [0.01]])
    )
    f, moment = np.array([0.0, 0.0, -50.0]), np.zeros(3)
    q = np.array([[0.7], [0.005]])
    tcp = batch.forward(q)[0][:, 0]
    assert np.isclose(abs(_chain_torques(batch, q, f, moment)[1, 0]), 25.0 * np.cos(0.005))
    floors = torque_floors(batch, tcp, f, moment, 1e-4)[:, 0]
    assert floors[0] == 0.0
    assert 24.0 <= floors[1] <= 25.0 * np.cos(0.01)
    fixed = np.tile(np.eye(4), (3, 1, 1))
    fixed[:, :3, :3], fixed[:, :3, 3] = R[..., 0], p[..., 0]
    spec = ChainSpec(fixed, np.zeros(2, bool), batch.lower[:, 0], batch.upper[:, 0])
    assert beyond_floors([spec], [np.array([80.0, 30.0])], tcp, f, moment, 1e-4) == [None]
    [hit] = beyond_floors([spec], [np.array([80.0, 20.0])], tcp, f, moment, 1e-4)
    assert hit is not None and hit[0] == 1 and np.isclose(hit[1], floors[1])
