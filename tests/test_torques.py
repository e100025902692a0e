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
