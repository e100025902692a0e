"""The batched chain kinematics equal Pinocchio's on the same compositions."""

from __future__ import annotations

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.robot import Robot
from tests.utils import random_compositions


def test_batched_fk_and_jacobian_equal_pinocchio(library):
    rng = np.random.default_rng(8)
    compositions = random_compositions(library, 8, seed=9, min_dof=6, max_dof=6)
    specs = [ChainSpec.from_composition(c) for c in compositions]
    batch = ChainBatch.stack(specs, repeat=3)
    q = np.concatenate([rng.uniform(s.lower, s.upper, size=(3, s.n)) for s in specs]).T
    p_tcp, origins, axes = batch.forward(q)
    J = batch.jacobian(p_tcp, origins, axes)
    for m in range(batch.size):
        robot = Robot.from_composition(compositions[m // 3])
        assert np.allclose(p_tcp[:, m], robot.tcp_position(q[:, m]), atol=1e-12)
        assert np.allclose(J[:, :, m].T, robot.jacobian(q[:, m])[:3], atol=1e-12)
        revolute = ~robot.prismatic  # a prismatic joint's origin slides with it in Pinocchio
        levers = batch.take(np.array([m])).levers(q[:, m : m + 1])[:, 0]
        assert np.allclose(levers[revolute], robot.levers(q[:, m])[revolute], atol=1e-12)
