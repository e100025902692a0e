"""Oriented goals: a composition that reaches the pick-and-place task's positions but not the
oriented goal is rejected at kinematics with the orientation named, and passes without it."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from synth.funnel import Candidate, Context, KinematicsStage
from synth.model.composition import parse_composition
from synth.model.task import Task
from synth.physics.ik import draw_seeds, solve, verify
from synth.physics.robot import Robot

NAME = "B-J1-L1-J1-L1-J1-L1-EE1"  # 4 DOF: three turns about the chain's axis and the EE's


def _pick_and_place() -> Task:
    """The pick-place task's pick and oriented place, as a two-goal task."""
    task = Task.built_in("pick-place")
    start, goal = replace(task.start, name=""), replace(task.via[0], name="")
    return replace(task, start=start, goal=goal, via=())


def test_a_composition_that_fails_only_the_orientation(library):
    task = _pick_and_place()
    assert task.goal.rpy is not None and task.start.rpy is None
    candidate = Candidate(parse_composition(NAME, library))
    (oriented,) = KinematicsStage().evaluate([candidate], task, Context())
    assert not oriented.passed
    assert "at the goal" in oriented.reason and "orientation" in oriented.reason
    positions = replace(task, goal=replace(task.goal, rpy=None))
    (free,) = KinematicsStage().evaluate([candidate], positions, Context())
    assert free.passed and free.candidate.q_goal
    robot = Robot.from_composition(candidate.composition)
    R_goal = task.target(task.goal).rotation
    angles = []
    for q in free.candidate.q_goal:  # on the goal's position, each misses its orientation
        assert verify(robot, positions.target(positions.goal), q, task.ik_settings(task.goal))[0]
        assert not verify(robot, task.target(task.goal), q, task.ik_settings(task.goal))[0]
        rotvec = Rotation.from_matrix(R_goal @ robot.tcp_pose(q)[:3, :3].T).as_rotvec()
        angles.append(float(np.linalg.norm(rotvec)))
    # The reason's number: the smallest turn of the screen's position solutions (the kept
    # ones among them), well beyond the tolerance.
    off = float(re.search(r"the least turned of them ([0-9.]+) rad", oriented.reason).group(1))
    assert task.goal.orientation_tolerance < off <= min(angles) + 5e-4
    # A second search, far wider (the Pinocchio solver from 128 random seeds), finds none.
    seeds = draw_seeds(robot.lower, robot.upper, 128, np.random.default_rng(7))
    assert not solve(robot, task.target(task.goal), task.ik_settings(task.goal), seeds=seeds)


def test_ts_rrt_ends_at_an_oriented_goal(library):
    """TS-RRT grows through positions; its last configuration meets the goal's orientation."""
    from synth.physics.collision import CollisionModel
    from synth.physics.problem import Problem
    from synth.planning.rrt import ts_rrt

    task = replace(_pick_and_place(), obstacles=(), floor=None)
    candidate = Candidate(parse_composition("B-J1-L3-J1-L3-J1-L1-J1-L1-J1-L3-EE1", library))
    context = Context()
    (kept,) = KinematicsStage().evaluate([candidate], task, context)
    assert kept.passed
    robot = context.robot(candidate.composition)
    result = ts_rrt(
        Problem.of(robot, task).with_collisions(CollisionModel(robot, [])),
        kept.candidate.q_start[0],
        np.random.default_rng(0),
    )
    assert result.ok and result.path is not None
    end = result.path.waypoints[-1]
    assert verify(robot, task.target(task.goal), end, task.ik_settings(task.goal))[0]
