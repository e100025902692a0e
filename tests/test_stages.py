"""Stage logic on hand-made cases: too short, out of the workspace, torque at the limit, paths."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth.funnel import Candidate, Context, KinematicsStage, PathStage, ReachStage, StaticStage
from synth.model.composition import Enumeration, parse_composition
from synth.model.task import Task, Waypoint
from synth.physics.path import JointPath, sample_times
from synth.physics.robot import Robot
from synth.physics.torques import Load, check_path


def _candidate(library, name: str) -> Candidate:
    return Candidate(Enumeration(library).parse(name))


def test_reach_rejects_a_short_composition_with_numbers(library):
    stage = ReachStage()
    verdict = stage.evaluate([_candidate(library, "B-J1-L1-EE1")], Task.default(), Context())[0]
    assert not verdict.passed
    assert verdict.reason == "reach: length l = 1.400 m < 2.915 m from the base to the start"
    long = stage.evaluate(
        [_candidate(library, "B-J1-L1-J1-L1-J1-L1-EE1")], Task.default(), Context()
    )[0]
    assert long.passed


def test_kinematics_rejects_a_target_out_of_the_workspace(library):
    """B-J1-L2-J1-L2-EE1 is a straight column turning about its axis: its TCP stays at
    (0, 0, 2.4), and its workspace bounds say so before any IK: the reason gives the distance
    they prove, here exact."""
    start = (1.0, 0.0, 1.0)
    task = replace(
        Task.default(),
        start=Waypoint(start),
        goal=Waypoint((0.0, 0.0, 2.4)),
        obstacles=(),
    )
    column = _candidate(library, "B-J1-L2-J1-L2-EE1")
    assert ReachStage().evaluate([column], task, Context())[0].passed  # long enough
    verdict = KinematicsStage().evaluate([column], task, Context())[0]
    assert not verdict.passed
    expected = float(np.linalg.norm(np.subtract(start, (0.0, 0.0, 2.4))))
    assert verdict.reason == (
        "kinematics: the start is out of reach: every configuration within the joint limits "
        f"keeps the TCP at least {expected:.4f} m from it (workspace bounds; tolerance 0.0001 m)"
    )
    ok = KinematicsStage().evaluate(
        [column], replace(task, start=Waypoint((0.0, 0.0, 2.4))), Context()
    )[0]
    assert ok.passed and len(ok.candidate.q_start) >= 1 and len(ok.candidate.q_goal) >= 1


def test_kinematics_names_the_goal_when_only_the_goal_is_out_of_reach(library):
    """The column reaches its start (0, 0, 2.4) but never the goal: the reason names the goal
    and the distance, which for a TCP fixed at (0, 0, 2.4) is |goal - (0, 0, 2.4)|."""
    goal = (1.0, 0.0, 1.0)
    task = replace(
        Task.default(), start=Waypoint((0.0, 0.0, 2.4)), goal=Waypoint(goal), obstacles=()
    )
    verdict = KinematicsStage().evaluate(
        [_candidate(library, "B-J1-L2-J1-L2-EE1")], task, Context()
    )[0]
    assert not verdict.passed
    expected = float(np.linalg.norm(np.subtract(goal, (0.0, 0.0, 2.4))))
    assert verdict.reason == (
        "kinematics: the goal is out of reach: every configuration within the joint limits "
        f"keeps the TCP at least {expected:.4f} m from it (workspace bounds; tolerance 0.0001 m)"
    )


def test_kinematics_reason_of_a_paper_composition_that_misses_only_the_goal(library):
    """Issue 7's example: the goal is proven out of reach by more than 0.5 m."""
    candidate = _candidate(library, "B-J2-L1-J1-L1-J1-L3-J2-L2-EE2")
    verdict = KinematicsStage().evaluate([candidate], Task.default(), Context())[0]
    assert not verdict.passed
    head = "kinematics: the goal is out of reach: every configuration within the joint limits "
    assert verdict.reason.startswith(head), verdict.reason
    gap = float(verdict.reason.split("at least ")[1].split(" m")[0])
    assert gap > 0.5  # far out of reach, not a near miss


def test_kinematics_reason_when_the_screened_ik_misses_the_goal(library):
    """Within the workspace bounds but missed by every seed: the IK's reason, with the best
    seed's error and how many seeds reached the start."""
    candidate = _candidate(library, "B-J1-L1-J1-L1-J2-L3-J1-L3-EE2")
    verdict = KinematicsStage().evaluate([candidate], Task.default(), Context())[0]
    assert not verdict.passed
    head = (
        "kinematics: no IK solution at the goal within the joint limits: the best of 8 seeds ends "
    )
    assert verdict.reason.startswith(head), verdict.reason
    assert verdict.reason.endswith("the start is reached by 8 of 8 seeds")


def _horizontal_arm(library):
    """B-J1-L1-J1-L1-EE1 at q = 0 and the force that loads its most loaded joint exactly to
    its limit."""
    composition = parse_composition("B-J1-L1-J1-L1-EE1", library)
    robot = Robot.from_composition(composition)
    q = np.array([0.3, 0.4, 0.0])
    unit = robot.static_torques(q, [1.0, 0.0, 0.0])
    scale = float(np.min(robot.effort / np.abs(np.where(unit == 0, 1e-300, unit))))
    return composition, robot, q, scale


def test_static_passes_a_torque_exactly_at_the_limit(library):
    composition, robot, q, scale = _horizontal_arm(library)
    tcp = tuple(robot.tcp_position(q))
    for factor, passes in ((1.0, True), (1.0 + 1e-6, False)):
        task = replace(
            Task.default(),
            start=Waypoint(tcp),
            goal=Waypoint(tcp),
            obstacles=(),
            force=(scale * factor, 0.0, 0.0),
        )
        candidate = Candidate(replace(composition, index=1), q_start=(q,), q_goal=(q,))
        verdict = StaticStage().evaluate([candidate], task, Context())[0]
        if passes:
            assert verdict.passed, verdict.reason
            assert np.array_equal(verdict.candidate.q_start[0], q)  # kept as it is
            continue
        # q no longer holds; the load-aware search may find another configuration that does
        if verdict.passed:
            for x in verdict.candidate.q_start + verdict.candidate.q_goal:
                assert np.max(np.abs(x - q)) > 1e-3
                tau = robot.static_torques(x, task.force)
                assert np.all(np.abs(tau) <= robot.effort * (1 + 1e-9))
        else:
            assert verdict.reason.startswith("static: no configuration found at the start")


def test_static_keeps_only_the_solutions_that_hold(library):
    composition, robot, q, scale = _horizontal_arm(library)
    light = np.array([0.3, 2.0, 1.0])  # another configuration, with other levers
    task = replace(Task.default(), obstacles=(), force=(scale, 0.0, 0.0))
    taus = [np.max(np.abs(robot.static_torques(x, task.force)) / robot.effort) for x in (q, light)]
    candidate = Candidate(replace(composition, index=1), q_start=(q, light), q_goal=(q,))
    verdict = StaticStage().evaluate([candidate], task, Context())[0]
    assert verdict.passed
    assert len(verdict.candidate.q_start) == sum(t <= 1 + 1e-9 for t in taus)


def test_path_torque_is_certified_between_samples(library):
    """J1 swings a horizontal arm through q1 = 0, where a force along x loads it most: the
    samples of a coarse dt all hold, the peak between them does not."""
    robot = Robot.from_composition(parse_composition("B-J1-L1-EE1", library))
    peak = abs(robot.static_torques(np.zeros(2), [1.0, 0.0, 0.0])[0])
    task = replace(Task.default(), obstacles=(), force=(80.5 / peak, 0.0, 0.0))
    path = JointPath.cubic([-1.0, 0.0], [1.0, 0.0])
    coarse = 0.4
    sampled = [abs(robot.static_torques(q, task.force)[0]) for q in path.at(sample_times(coarse))]
    assert max(sampled) < 80  # a sampled test would pass
    ok, reason, _ = check_path(robot, Load.of(task), path, coarse)
    assert not ok and "joint 1" in reason
    gentle = replace(task, force=(75.0 / peak, 0.0, 0.0))
    assert check_path(robot, Load.of(gentle), path, coarse)[0]


def test_path_stage_uses_the_cubic_between_solutions(library):
    composition = parse_composition("B-J1-L1-EE1", library)
    task = replace(Task.default(), obstacles=(), force=(10.0, 0.0, 0.0))
    candidate = Candidate(
        replace(composition, index=1),
        q_start=(np.array([-1.0, 0.0]),),
        q_goal=(np.array([1.0, 0.5]),),
    )
    verdict = PathStage().evaluate([candidate], task, Context())[0]
    assert verdict.passed
    path = verdict.candidate.path
    assert np.allclose(path.at([0.5])[0], [0.0, 0.25])  # s(0.5) = 0.5
    heavy = replace(task, force=(200.0, 0.0, 0.0))
    failed = PathStage().evaluate([candidate], heavy, Context())[0]
    assert not failed.passed and failed.reason.startswith("path: joint")


@pytest.mark.parametrize("t", [0.0, 0.25, 0.5, 1.0])
def test_cubic_has_zero_end_velocities(t):
    path = JointPath.cubic([0.0, 1.0], [2.0, -1.0])
    h = 1e-6
    if t in (0.0, 1.0):
        speed = (path.at([min(1, t + h)]) - path.at([max(0, t - h)]))[0] / h
        assert np.allclose(speed, 0, atol=1e-5)
    assert np.all(path.at([t])[0] >= [0.0, -1.0]) and np.all(path.at([t])[0] <= [2.0, 1.0])


def test_static_relieves_an_overloaded_redundant_arm(library):
    """A 6-DOF arm whose IK solution is overloaded at the goal has other configurations that
    hold the payload: the null-space descent finds one, at the target, within the limits."""
    from synth.physics.ik import solve
    from synth.physics.torques import holding_torques

    task = Task.default()
    composition = Enumeration(library).parse("B-J1-L1-J1-L1-J1-L1-J1-L1-J1-L1-EE1")
    robot = Robot.from_composition(composition)
    target = task.target(task.goal)
    solutions = solve(robot, target, task.ik, rng=np.random.default_rng(0), max_solutions=16)
    loads = [
        np.max(np.abs(holding_torques(robot, Load.of(task), q)) / robot.effort) for q in solutions
    ]
    over = [(load, q) for load, q in zip(loads, solutions, strict=True) if load > 1.0]
    assert over  # the stage is given only a solution that does not hold
    overloaded = min(over, key=lambda item: item[0])[1]
    start = solve(robot, task.target(task.start), task.ik, rng=np.random.default_rng(1))
    held = [
        q for q in start if np.all(np.abs(holding_torques(robot, Load.of(task), q)) <= robot.effort)
    ]
    candidate = Candidate(composition, q_start=(held[0],), q_goal=(overloaded,))
    verdict = StaticStage().evaluate([candidate], task, Context())[0]
    assert verdict.passed, verdict.reason
    assert verdict.candidate.q_goal
    for relieved in verdict.candidate.q_goal:
        assert np.linalg.norm(robot.tcp_position(relieved) - target.position) <= 1e-4
        assert robot.within_limits(relieved)
        tau = holding_torques(robot, Load.of(task), relieved)
        assert np.all(np.abs(tau) <= robot.effort * (1 + 1e-9))
    assert verdict.candidate.data["static_relieved"] == 1
