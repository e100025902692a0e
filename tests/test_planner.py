"""The avoidance planner (Sec. III-C 5) and the TS-RRT baseline on hand-built scenes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from synth.funnel.obstacles import verify_path
from synth.model.composition import parse_composition
from synth.model.task import Waypoint
from synth.physics.collision import CollisionModel, Obstacle
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.planning.avoidance import intermediate_points, plan_avoiding
from synth.planning.rrt import ts_rrt
from tests.utils import small_task

NAME = "B-J1-L3-J1-L3-J1-L1-EE1"
Q_START = np.array([-2.731, 2.105, -0.743, -1.096])
Q_GOAL = np.array([3.104, 1.767, -0.091, -0.486])


def _scene(library, obstacles=None):
    robot = Robot.from_composition(parse_composition(NAME, library))
    path = JointPath.cubic(Q_START, Q_GOAL)
    middle = robot.tcp_position(path.at([0.5])[0])  # on the straight path's TCP trace
    obstacles = obstacles if obstacles is not None else [Obstacle(middle, 0.08, "O")]
    task = replace(
        small_task(),
        start=Waypoint(tuple(robot.tcp_position(Q_START))),
        goal=Waypoint(tuple(robot.tcp_position(Q_GOAL))),
        obstacles=(),
    )
    return robot, CollisionModel(robot, obstacles), task, path


def test_intermediate_points_follow_fig_2():
    center, goal, hit = np.zeros(3), np.array([2.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0])
    first, second = intermediate_points(hit, goal, center, 0.5)
    bisector = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    assert np.allclose(first, 0.5 * bisector) and np.allclose(second, -0.5 * bisector)
    assert np.linalg.norm(goal - first) < np.linalg.norm(goal - second)  # eq. (6)


def test_planner_goes_around_an_obstacle(library):
    robot, collisions, task, straight = _scene(library)
    check = collisions.check_path(straight, task.dt)
    assert not check.free and check.contact.kind == "end_effector"  # the straight path hits
    result = plan_avoiding(
        Problem.of(robot, task).with_collisions(collisions),
        Q_START,
        Q_GOAL,
        np.random.default_rng(1),
    )
    assert result.ok, result.reason
    assert len(result.points) >= 1 and len(result.path.waypoints) == len(result.points) + 2
    assert np.allclose(result.path.waypoints[[0, -1]], [Q_START, Q_GOAL])
    report = verify_path(
        Problem.of(robot, task).with_collisions(collisions), result.path
    )  # raises on any violation
    assert report["min_clearance"] > 0


def test_planner_rejects_other_collision_types(library):
    robot, _, task, straight = _scene(library)
    mid = straight.at([0.5])[0]
    link = robot.link_segments(mid)[1].mean(axis=0)  # the second link's middle
    collisions = CollisionModel(robot, [Obstacle(link, 0.05, "post")])
    result = plan_avoiding(
        Problem.of(robot, task).with_collisions(collisions),
        Q_START,
        Q_GOAL,
        np.random.default_rng(1),
    )
    assert (
        not result.ok
        and "link" in result.reason
        and "only end-effector collisions" in result.reason
    )


def test_rrt_solves_an_open_scene(library):
    robot, _, task, _ = _scene(library)
    collisions = CollisionModel(robot, [])
    result = ts_rrt(
        Problem.of(robot, task).with_collisions(collisions), Q_START, np.random.default_rng(2)
    )
    assert result.ok, result.reason
    assert np.allclose(result.path.waypoints[0], Q_START)
    goal = np.array(task.goal.position)
    assert np.linalg.norm(robot.tcp_position(result.path.waypoints[-1]) - goal) <= 1e-4
    parents, children = np.array(result.edges).T
    steps = np.linalg.norm(result.points[children] - result.points[parents], axis=1)
    assert np.all(steps <= task.planner.rrt_step + 2e-4)  # one step, up to the IK tolerance
    assert len(result.edges) + 1 <= task.planner.rrt_max_nodes
    assert (
        verify_path(Problem.of(robot, task).with_collisions(collisions), result.path)["samples"] > 0
    )


def test_rrt_reports_a_walled_in_goal(library):
    robot, _, task, _ = _scene(library)
    goal = np.array(task.goal.position)
    walls = [
        Obstacle(goal + 0.25 * d, 0.2, f"wall{i}")
        for i, d in enumerate(np.vstack([np.eye(3), -np.eye(3)]))
    ]
    collisions = CollisionModel(robot, walls)
    limited = replace(task, planner=replace(task.planner, rrt_max_nodes=60, rrt_max_samples=300))
    result = ts_rrt(
        Problem.of(robot, limited).with_collisions(collisions), Q_START, np.random.default_rng(3)
    )
    assert not result.ok and result.path is None
    assert "no path" in result.reason


def test_rrt_is_deterministic_with_a_seed(library):
    robot, _, task, _ = _scene(library)
    collisions = CollisionModel(robot, [])
    a = ts_rrt(
        Problem.of(robot, task).with_collisions(collisions), Q_START, np.random.default_rng(5)
    )
    b = ts_rrt(
        Problem.of(robot, task).with_collisions(collisions), Q_START, np.random.default_rng(5)
    )
    c = ts_rrt(
        Problem.of(robot, task).with_collisions(collisions), Q_START, np.random.default_rng(6)
    )
    assert np.array_equal(a.points, b.points) and np.array_equal(a.path.waypoints, b.path.waypoints)
    assert not np.array_equal(a.points, c.points)
