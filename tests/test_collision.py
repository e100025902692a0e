"""Collision model: Coal's distances against closed-form ones, and certified paths."""

from __future__ import annotations

import numpy as np
import pytest

from synth.collision import CollisionModel, Obstacle
from synth.composition import parse_composition
from synth.path import JointPath, sample_times
from synth.recheck import _point_segment, _segment_segment
from synth.robot import Robot
from tests.utils import random_compositions


def test_straight_chain_closed_form(library):
    """Vertical chain at q = 0: link 1 is the segment z in [0.45, 1.2], radius 0.1."""
    robot = Robot.from_composition(parse_composition("B-J1-L2-J1-L2-EE1", library))
    model = CollisionModel(robot, [Obstacle(np.array([0.5, 0.0, 1.0]), 0.1, "O")])
    d = dict(
        zip(
            [model.bodies[b].label for b, o in model.pairs if o == 0],
            model.distances(np.zeros(3))[: len(model.bodies)],
            strict=True,
        )
    )
    assert d["link 1 (L2)"] == pytest.approx(0.5 - 0.1 - 0.1)
    assert d["joint 2 (J1)"] == pytest.approx(np.hypot(0.5, 1.325 - 1.0) - 0.2)
    assert d["end effector (EE1)"] == pytest.approx(np.hypot(0.5, 2.4 - 1.0) - 0.2)
    assert d["base (B)"] == pytest.approx(np.hypot(0.5, 1.0 - 0.2) - 0.2)
    assert model.first_contact(np.zeros(3)) is None


def test_every_pair_equals_closed_form_distances(library):
    """Sphere-capsule, capsule-capsule, sphere-sphere: Coal vs point/segment formulas."""
    rng = np.random.default_rng(12)
    for composition in random_compositions(library, 12, seed=13):
        robot = Robot.from_composition(composition)
        obstacles = [
            Obstacle(rng.uniform(-1.5, 1.5, 3), float(rng.uniform(0.1, 0.4)), f"O{i}")
            for i in range(2)
        ]
        model = CollisionModel(robot, obstacles)
        q = rng.uniform(robot.lower, robot.upper)
        segments = robot.segments(q)
        shapes = []
        for body, (a, b) in zip(model.bodies, segments, strict=True):
            if body.kind == "end_effector":
                a = b = robot.tcp_position(q)
            elif body.kind == "joint":
                a = b = (a + b) / 2
            shapes.append((a, b, body.radius))
        coal = model.distances(q)
        for k, (b, other) in enumerate(model.pairs):
            a1, b1, r1 = shapes[b]
            if other >= 0:
                o = obstacles[other]
                expected = _point_segment(o.center[None], a1[None], b1[None])[0] - r1 - o.radius
            else:
                a2, b2, r2 = shapes[-1 - other]
                expected = _segment_segment(a1[None], b1[None], a2[None], b2[None])[0] - r1 - r2
            assert coal[k] == pytest.approx(expected, abs=1e-9), (composition.name, k)


def _sweeping_arm(library):
    """B-J1-L1-EE1: J1 swings the horizontal link L1 from -2 to 2 rad."""
    robot = Robot.from_composition(parse_composition("B-J1-L1-EE1", library))
    path = JointPath.cubic([-2.0, 0.0], [2.0, 0.0])
    middle = robot.segments(np.zeros(2))[2].mean(axis=0)  # link L1's midpoint at q1 = 0
    return robot, path, middle


def test_contact_between_samples_is_found(library):
    robot, path, middle = _sweeping_arm(library)
    model = CollisionModel(robot, [Obstacle(middle, 0.05, "pin")])
    coarse = 0.4
    samples = path.at(sample_times(coarse))
    assert all(model.first_contact(q) is None for q in samples)  # every sample is free ...
    check = model.check_path(path, coarse)
    assert not check.free  # ... but the link sweeps through the obstacle in between
    assert check.contact is not None and check.contact.kind == "link"
    assert 0.4 < check.t < 0.6


def test_free_path_is_certified(library):
    robot, path, middle = _sweeping_arm(library)
    model = CollisionModel(robot, [Obstacle(middle + np.array([0.0, 0.0, 0.5]), 0.05, "above")])
    check = model.check_path(path, 0.4)
    assert check.free and check.contact is None
    fine = [model.first_contact(q) for q in path.at(np.linspace(0, 1, 2001))]
    assert all(c is None for c in fine)


def test_self_collision_pairs_skip_neighbours(library):
    robot = Robot.from_composition(parse_composition("B-J1-L1-J1-L1-EE1", library))
    model = CollisionModel(robot, [])
    self_pairs = [(a, -1 - o) for a, o in model.pairs if o < 0]
    assert self_pairs and all(b - a >= 2 for a, b in self_pairs)
    assert len(self_pairs) == sum(1 for a in range(6) for b in range(a + 2, 6))
