"""The collision model's set-up (shared Coal shapes, pairs set at once, the sweep bound's
norms) builds what it built one piece at a time (``tests/collision_reference.py``), bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from synth.model.shapes import Box, Capsule, Cylinder, Floor, Sphere
from synth.model.task import Task
from synth.physics.collision import CollisionModel, Obstacle, base_obstacles
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from tests.collision_reference import ReferenceModel
from tests.utils import random_compositions


def _obstacle_sets(task: Task, robot: Robot) -> list[list[Obstacle]]:
    """The task's obstacles, every shape with a floor, none."""
    shapes = [
        Sphere((0.4, 0.1, 0.9), 0.2, "S"),
        Box((-0.5, 0.3, 0.6), (0.2, 0.3, 0.4), (0.1, 0.2, 0.3), "B"),
        Cylinder((0.2, -0.6, 0.5), 0.1, 0.5, (0.3, 0.0, 0.0), "C"),
        Capsule((-0.3, -0.4, 1.1), 0.08, 0.4, (0.0, 0.4, 0.0), "K"),
    ]
    T = Problem.of(robot, task).T_world_base
    return [
        list(Problem.of(robot, task).obstacles),
        base_obstacles(shapes, Floor(0.05), T),
        [],
    ]


def _same_geometry(ours: pin.GeometryModel, theirs: pin.GeometryModel) -> None:
    assert ours.ngeoms == theirs.ngeoms
    for a, b in zip(ours.geometryObjects, theirs.geometryObjects, strict=True):
        assert (a.name, a.parentJoint, a.parentFrame) == (b.name, b.parentJoint, b.parentFrame)
        np.testing.assert_array_equal(a.placement.homogeneous, b.placement.homogeneous)
        g, h = a.geometry, b.geometry
        assert type(g) is type(h)
        for attribute in ("radius", "halfLength", "halfSide", "n", "d"):
            if hasattr(g, attribute):
                np.testing.assert_array_equal(getattr(g, attribute), getattr(h, attribute))
    pairs = [(p.first, p.second) for p in ours.collisionPairs]
    assert pairs == [(p.first, p.second) for p in theirs.collisionPairs]
    np.testing.assert_array_equal(ours.collisionPairMapping, theirs.collisionPairMapping)


def _same_distances(robot: Robot, ours: pin.GeometryModel, theirs: pin.GeometryModel, Q) -> None:
    """Coal's distances and nearest points of every pair at each configuration in turn
    (the warm starts carried from one to the next)."""
    data = pin.GeometryData(ours), pin.GeometryData(theirs)
    for q in Q:
        read = []
        for model, d in zip((ours, theirs), data, strict=True):
            pin.computeDistances(robot.model, robot.data, model, d, q)
            read.append(
                [
                    (r.min_distance, *r.getNearestPoint1(), *r.getNearestPoint2())
                    for r in d.distanceResults
                ]
            )
        np.testing.assert_array_equal(np.array(read[0]), np.array(read[1]))


@pytest.mark.parametrize("seed", [3, 11])
def test_the_set_up_equals_the_piece_by_piece_one(library, seed):
    task = Task.default()
    rng = np.random.default_rng(seed)
    for composition in random_compositions(library, 6, seed=seed, min_dof=2, max_dof=7):
        robot = Robot.from_composition(composition)
        for obstacles in _obstacle_sets(task, robot):
            ours, theirs = CollisionModel(robot, obstacles), ReferenceModel(robot, obstacles)
            assert ours.bodies == theirs.bodies
            assert ours.pairs == theirs.pairs
            assert all(type(i) is int for pair in ours.pairs for i in pair)
            assert ours._self_pairs == theirs._self_pairs
            assert ours.n_obstacle_pairs == theirs.n_obstacle_pairs
            for name in ("margins", "_self_margin", "_obstacle_margin", "weights"):
                a, b = getattr(ours, name), getattr(theirs, name)
                assert a.dtype == b.dtype and a.shape == b.shape, name
                np.testing.assert_array_equal(a, b, err_msg=name)
            for a, b in zip(
                ours._batched[1].__dict__.values(),
                theirs.batched()[1].__dict__.values(),
                strict=True,
            ):
                np.testing.assert_array_equal(a, b)
            _same_geometry(ours._world, theirs._world)
            _same_geometry(ours._own, theirs._own)
            Q = rng.uniform(robot.lower, robot.upper, size=(20, robot.nq))
            _same_distances(robot, ours._world, theirs._world, Q)
            _same_distances(robot, ours._own, theirs._own, Q)


def test_models_sharing_coal_shapes_give_a_fresh_models_values(library):
    """Coal shapes of the same dimensions are shared between models: values computed with
    the others in between equal those of a model built again afterwards, in another order."""
    task = Task.default()
    rng = np.random.default_rng(5)
    robots = [Robot.from_composition(c) for c in random_compositions(library, 4, seed=7, min_dof=6)]
    models = [CollisionModel(r, list(Problem.of(r, task).obstacles)) for r in robots]
    Qs = [rng.uniform(r.lower, r.upper, size=(15, r.nq)) for r in robots]
    before = [[m.distances(q) for q in Q] for m, Q in zip(models, Qs, strict=True)]
    for robot, Q, values in zip(robots[::-1], Qs[::-1], before[::-1], strict=True):
        fresh = CollisionModel(robot, list(Problem.of(robot, task).obstacles))
        np.testing.assert_array_equal(np.array([fresh.distances(q) for q in Q]), values)


@pytest.mark.parametrize(
    "position, rpy",
    [
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        ((0.3, -0.2, 0.1), (0.0, 0.0, 0.0)),
        ((0.3, -0.2, 0.1), (0.2, -0.1, 0.7)),
    ],
)
def test_tcp_world_equals_the_rotated_tcp_positions(library, position, rpy):
    """``R p + t`` of each TCP position, bit for bit, with and without a base rotation."""
    task = replace(Task.default(), base_position=position, base_rpy=rpy)
    rng = np.random.default_rng(13)
    for composition in random_compositions(library, 4, seed=29, min_dof=3, max_dof=7):
        problem = Problem.of(Robot.from_composition(composition), task)
        robot, T = problem.robot, problem.T_world_base
        Q = rng.uniform(robot.lower, robot.upper, size=(60, robot.nq))
        expected = np.array([T[:3, :3] @ robot.tcp_position(q) + T[:3, 3] for q in Q])
        ours = problem.tcp_world(Q)
        assert ours.shape == expected.shape
        np.testing.assert_array_equal(ours, expected)
        np.testing.assert_array_equal(np.signbit(ours), np.signbit(expected))
