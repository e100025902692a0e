"""The batched closed-form values equal Coal's, one configuration at a time."""

from __future__ import annotations

import coal
import numpy as np

from synth.model.task import Task
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from tests.proximity_reference import cylinder_point_distance, segment_distance
from tests.utils import random_compositions


def _rotation(rng: np.random.Generator) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def test_segment_distance_equals_coal_capsules_and_a_point():
    rng = np.random.default_rng(0)
    request = coal.DistanceRequest()
    half, radius = 0.3, 0.1
    ends = np.array([[0.0, 0.0, -half], [0.0, 0.0, half]]).T
    for parallel in (False, True):
        for _ in range(300):
            R = np.eye(3) if parallel else _rotation(rng)
            o = rng.uniform(-0.8, 0.8, 3)
            other = o[:, None] + R @ ends
            ours = segment_distance(ends[:, :1], ends[:, 1:], other[:, :1], other[:, 1:])[0]
            theirs = coal.distance(
                coal.Capsule(radius, 2 * half),
                coal.Transform3s(),
                coal.Capsule(radius, 2 * half),
                coal.Transform3s(R, o),
                request,
                coal.DistanceResult(),
            )
            assert abs(ours - 2 * radius - theirs) <= 1e-12
    # A point: the distance to the nearest point of the segment.
    point = np.array([[0.2], [0.0], [0.5]])
    d = segment_distance(ends[:, :1], ends[:, 1:], point, point)[0]
    assert np.isclose(d, np.hypot(0.2, 0.2))


def test_cylinder_point_distance_equals_coal_outside_the_cylinder():
    rng = np.random.default_rng(1)
    request = coal.DistanceRequest()
    checked = 0
    for _ in range(2000):
        o = rng.uniform(-0.8, 0.8, 3)
        d, inside = cylinder_point_distance(
            o[:, None], np.array([[0.0], [0.0], [1.0]]), np.array([0.375]), np.array([0.1])
        )
        theirs = coal.distance(
            coal.Cylinder(0.1, 0.75),
            coal.Transform3s(),
            coal.Sphere(0.3),
            coal.Transform3s(np.eye(3), o),
            request,
            coal.DistanceResult(),
        )
        assert bool(inside[0]) == (abs(o[2]) <= 0.375 and np.hypot(o[0], o[1]) <= 0.1)
        if not inside[0]:
            assert abs(d[0] - 0.3 - theirs) <= 1e-12
            checked += 1
    assert checked > 1900


def test_values_along_equal_the_collision_model_one_configuration_at_a_time(library):
    """Obstacle pairs to 1e-12 m; self pairs (capsules, where Pinocchio's Coal call has a
    GJK error of about 1e-6 m) to 1e-5 m; the closest pairs of each kind the same values."""
    task = Task.default()
    rng = np.random.default_rng(2)
    for composition in random_compositions(library, 12, seed=3, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        model = Problem.of(robot, task).collisions
        Q = rng.uniform(robot.lower, robot.upper, size=(60, robot.nq))
        values = model.values_along(Q)
        reference = np.array([model.distances(q) for q in Q])
        split = model.n_obstacle_pairs
        assert np.abs(values[:, :split] - reference[:, :split]).max() <= 1e-12
        assert np.abs(values[:, split:] - reference[:, split:]).max() <= 1e-5
        closest, pairs = model.clearances_along(Q)
        for k, q in enumerate(Q):
            d_world, i_world, d_own, _ = model.clearances(q)
            assert abs(closest[k, 0] - d_world) <= 1e-12
            assert abs(closest[k, 1] - d_own) <= 1e-5
            assert pairs[k, 0] == i_world  # obstacle values do not tie here
            assert abs(reference[k, pairs[k, 1]] - d_own) <= 1e-5  # a closest self pair
        assert np.allclose(model.closest_along(Q), np.minimum(closest[:, 0], closest[:, 1]))


def test_values_with_a_floor_are_exact_up_to_it_and_lower_bounds_above(library):
    """With a floor, every self value that is at most max(floor, REFINE) is the same bits as
    without one; the others are lower bounds (to rounding) that exceed it; the Coal flags are
    the same."""
    task = Task.default()
    rng = np.random.default_rng(11)
    seen_bounds = 0
    for composition in random_compositions(library, 6, seed=13, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        chain, shapes = Problem.of(robot, task).collisions._batched
        Q = rng.uniform(robot.lower, robot.upper, size=(300, robot.nq))
        R, p = chain.frames(Q.T)
        exact, coal_exact = shapes.values(R, p)
        for floor in (0.0, 0.01, 0.05, 0.3):
            values, coal_floor = shapes.values(R, p, floor=floor)
            np.testing.assert_array_equal(coal_floor, coal_exact)
            small = exact <= max(floor, shapes.refine)
            np.testing.assert_array_equal(values[small], exact[small])
            bound = values != exact
            assert np.all(values[bound] <= exact[bound] + 1e-12)  # tight where collinear
            assert np.all(values[bound] > max(floor, shapes.refine))
            seen_bounds += int(bound.sum())
    assert seen_bounds > 0
