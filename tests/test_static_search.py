"""The static stage's load-aware search: a missed survivor of the paper's task now passes, a
composition that cannot hold the payload (closed form) is still rejected with numbers, and the
batched torques and the minimax refinement agree with independent computations."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth.funnel import Candidate, Context, KinematicsStage, StaticStage
from synth.model.composition import Enumeration, parse_composition
from synth.model.targets import IKSettings, Target
from synth.model.task import Task, Waypoint
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.holding import load_ratios
from synth.physics.minimax import minimise_peak_ratio
from synth.physics.robot import Robot
from tests.utils import yourdfpy_tcp

MISSED = "B-J1-L1-J1-L1-J1-L3-J1-L1-J1-L3-EE1"
"""Issue 7: the 8 goal solutions the kinematics stage keeps all need >= 111 N m; about a
third of the goal's solutions hold the payload."""


def _fd_torques(robot: Robot, q: np.ndarray, force: np.ndarray) -> np.ndarray:
    """-J^T f with J by central differences of the TCP position (virtual work)."""
    h = 1e-6
    J = np.empty((3, robot.nq))
    for j in range(robot.nq):
        e = np.zeros(robot.nq)
        e[j] = h
        J[:, j] = (robot.tcp_position(q + e) - robot.tcp_position(q - e)) / (2 * h)
    return -(J.T @ force)


def test_a_composition_whose_kept_solutions_are_overloaded_now_passes(library):
    task = Task.default()
    candidate = Candidate(Enumeration(library).parse(MISSED))
    context = Context()
    (kinematics,) = KinematicsStage().evaluate([candidate], task, context)
    assert kinematics.passed
    robot = context.robot(candidate.composition)
    force = task.load_base[0]
    kept = kinematics.candidate.q_goal
    assert all(np.max(np.abs(_fd_torques(robot, q, force)) / robot.effort) > 1.0 for q in kept)
    (verdict,) = StaticStage().evaluate([kinematics.candidate], task, context)
    assert verdict.passed, verdict.reason
    names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
    for waypoint, solutions in (
        (task.start, verdict.candidate.q_start),
        (task.goal, verdict.candidate.q_goal),
    ):
        assert solutions
        for q in solutions:
            assert robot.within_limits(q)
            p = yourdfpy_tcp(robot.urdf, names, q)[:3, 3]
            assert np.linalg.norm(p - task.target(waypoint).position) <= waypoint.tolerance
            tau = _fd_torques(robot, q, force)
            assert np.all(np.abs(tau) <= robot.effort * (1 + 1e-6))
    assert verdict.candidate.data["static_search_starts"]["goal"] > 0


@pytest.mark.parametrize("module_gravity", [False, True])
def test_a_composition_that_cannot_hold_the_payload_is_still_rejected(library, module_gravity):
    """Joint 1's axis and origin are fixed in the base frame, so at a TCP position p its torque
    ``-a_1 . ((p - o_1) x f)`` is the same for every configuration: with a horizontal force
    scaled to 1.25 times its limit no configuration holds, however redundant the arm. Joint 1
    is vertical, so the modules' own weight adds nothing to it (the stage's other search path,
    with the modules' weight, must reject as well)."""
    composition = parse_composition(MISSED, library)
    robot = Robot.from_composition(composition)
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper)
    p = robot.tcp_position(q)
    J = robot.jacobian(np.zeros(robot.nq))
    axis = J[3:, 0]
    assert np.allclose(axis, [0.0, 0.0, 1.0])
    origin_to_p = p - robot.model.jointPlacements[1].translation
    per_newton = -axis @ np.cross(origin_to_p, [0.0, 1.0, 0.0])
    force = 1.25 * robot.effort[0] / per_newton
    task = replace(
        Task.default(),
        start=Waypoint(tuple(p)),
        goal=Waypoint(tuple(p)),
        force=(0.0, float(force), 0.0),
        obstacles=(),
        module_gravity=module_gravity,
    )
    context = Context()
    (kinematics,) = KinematicsStage().evaluate([Candidate(composition)], task, context)
    assert kinematics.passed
    (verdict,) = StaticStage().evaluate([kinematics.candidate], task, context)
    assert not verdict.passed
    if not module_gravity:  # joint 1's torque is the same everywhere: rejected before a search
        assert verdict.reason == (
            "static: no configuration at the start can hold the payload: joint 1 needs "
            f"{1.25 * robot.effort[0]:.1f} N m > 80 N m wherever the chain reaches it within "
            "its joint limits (joint 1's frame is fixed: the same in every configuration; "
            "before any search)"
        )
        return
    assert verdict.reason.startswith(
        "static: no configuration found at the start that holds the payload after 8 kept IK "
        "solutions, "
    ), verdict.reason
    ratio = float(verdict.reason.rsplit("(ratio ", 1)[1].rstrip(")"))
    assert ratio >= 1.25 - 1e-3  # joint 1 alone needs 1.25 of its limit everywhere


def test_batched_load_ratios_equal_pinocchio_torques(library):
    composition = parse_composition(MISSED, library)
    robot = Robot.from_composition(composition)
    rng = np.random.default_rng(8)
    Q = rng.uniform(robot.lower, robot.upper, size=(6, robot.nq))
    force, moment = np.array([3.0, -20.0, -50.0]), np.array([1.0, 2.0, -4.0])
    batch = ChainBatch.stack([ChainSpec.from_composition(composition)], len(Q))
    ratios = load_ratios(batch, Q.T, robot.effort[:, None], force, moment)
    for k, q in enumerate(Q):
        tau = robot.static_torques(q, force, moment)
        assert np.allclose(ratios[:, k], np.abs(tau) / robot.effort, atol=1e-12)


def test_minimax_lowers_the_worst_ratio_and_stays_on_the_target(library):
    task = Task.default()
    robot = Robot.from_composition(parse_composition(MISSED, library))
    q0 = np.random.default_rng(2).uniform(robot.lower, robot.upper)
    target = Target(robot.tcp_position(q0))
    force = task.load_base[0]

    def torques(q: np.ndarray) -> np.ndarray:
        return robot.static_torques(q, force)

    start = float(np.max(np.abs(torques(q0)) / robot.effort))
    result = minimise_peak_ratio(robot, target, IKSettings(), torques, q0)
    assert result is not None
    q, ratio = result
    assert ratio < start
    assert np.isclose(ratio, np.max(np.abs(_fd_torques(robot, q, force)) / robot.effort), atol=1e-6)
    assert np.linalg.norm(robot.tcp_position(q) - target.position) <= 1e-4
    assert robot.within_limits(q)
