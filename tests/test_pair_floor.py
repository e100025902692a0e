"""The joint-pair floor: a lower bound on the larger load ratio of joints 2 and 3 over a
target's solution set, checked against sampled configurations (random chains, wrenches and
tolerances; Pinocchio's torques on the paper's compositions) and that it decides cases."""

from __future__ import annotations

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.pair_floor import beyond_pair_floors, pair_floors
from synth.physics.robot import Robot
from tests.test_load_floor import _chain_torques
from tests.test_workspace import _random_batch
from tests.utils import random_compositions


def test_pair_floors_stay_below_the_ratios_of_random_chains():
    """At the TCP of a random configuration (and within the tolerance of it), the floor never
    exceeds that configuration's own max(|tau_2| / tau_max_2, |tau_3| / tau_max_3); with the
    limits set to make the floor bite, it also decides some (it is not vacuous)."""
    rng = np.random.default_rng(5)
    decided = 0
    for n in (3, 4, 6):
        batch = _random_batch(rng, n, 40)
        for _ in range(4):
            f, moment = rng.normal(scale=30.0, size=3), rng.normal(scale=5.0, size=3)
            q = batch.lower + rng.random(batch.lower.shape) * (batch.upper - batch.lower)
            tcp = batch.forward(q)[0]
            tau = np.abs(_chain_torques(batch, q, f, moment))
            effort = np.maximum(tau * rng.uniform(0.8, 1.6, tau.shape), 1e-3)
            ratio = np.max(tau[1:3] / effort[1:3], axis=0)
            for tolerance in (0.0, 1e-3):
                offset = rng.normal(size=(3, batch.size))
                points = tcp + tolerance * offset / np.linalg.norm(offset, axis=0)
                for m in range(batch.size):
                    one = batch.take(np.array([m]))
                    floor = pair_floors(
                        one, effort[:, m : m + 1], points[:, m], f, moment, tolerance
                    )
                    assert floor[0] <= ratio[m] + 1e-9
            lowered = effort * 0.5  # this configuration no longer holds: some floors decide
            floors = [
                pair_floors(
                    batch.take(np.array([m])), lowered[:, m : m + 1], tcp[:, m], f, moment, 0.0
                )[0]
                for m in range(batch.size)
            ]
            decided += sum(x > 1.0 for x in floors)
    assert decided > 0


def test_pair_floors_stay_below_pinocchios_ratios_on_paper_compositions(library):
    rng = np.random.default_rng(6)
    f, moment = np.array([0.0, 0.0, -50.0]), np.zeros(3)
    compositions = random_compositions(library, 24, seed=7, min_dof=3, max_dof=7)
    for composition in compositions:
        robot = Robot.from_composition(composition)
        one = ChainBatch.stack([ChainSpec.from_composition(composition)])
        for _ in range(3):
            q = rng.uniform(robot.lower, robot.upper)
            ratio = np.abs(robot.static_torques(q, f, moment))[1:3] / robot.effort[1:3]
            floor = pair_floors(one, robot.effort[:, None], robot.tcp_position(q), f, moment, 1e-4)
            assert floor[0] <= ratio.max() + 1e-9
    chains = [ChainSpec.from_composition(c) for c in compositions]
    efforts = [Robot.from_composition(c).effort * 1e-3 for c in compositions]
    point = np.array([0.6, 0.2, 0.9])
    hits = beyond_pair_floors(chains, efforts, point, f, moment, 1e-4)
    assert any(h is not None and h > 1.0 for h in hits)
