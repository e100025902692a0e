"""The orientation test and its rows in the IK: the goal-frame rotation error, its Jacobian
(finite differences), per-axis tolerances (a planar arm whose tool turns freely about z, in
closed form), the task file's forms, and the 6-D screen against the Pinocchio solver."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from synth.exceptions import TaskError
from synth.model.targets import (
    IKSettings,
    Target,
    describe_tolerance,
    orientation_error,
    orientation_within,
    rotation_vector,
)
from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import draw_seeds, pose_rows, solve, solve_batch_pose, verify
from synth.physics.orientation import error_jacobian, left_jacobian_inverse, residual
from synth.physics.robot import Robot
from tests.utils import random_compositions

EPS = 1e-3
FREE_YAW = (EPS, EPS, math.pi + 0.01)


def _rotations(rng: np.random.Generator) -> np.ndarray:
    """Random rotations (k, 3, 3), with angles near 0 and near pi among them."""
    axes = rng.normal(size=(300, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    angles = np.concatenate(
        [
            rng.uniform(0.0, math.pi, 100),
            math.pi - 10.0 ** rng.uniform(-12, -1, 100),
            10.0 ** rng.uniform(-12, -2, 100),
        ]
    )
    return Rotation.from_rotvec(axes * angles[:, None]).as_matrix()


def test_rotation_vector_inverts_the_exponential():
    R = _rotations(np.random.default_rng(0))
    ours = rotation_vector(R.transpose(1, 2, 0)).T  # batched
    assert np.abs(Rotation.from_rotvec(ours).as_matrix() - R).max() < 1e-12
    assert np.all(np.linalg.norm(ours, axis=1) <= math.pi + 1e-12)
    reference = np.array([pin.log3(r) for r in R])  # away from pi the vector is unique
    away = np.linalg.norm(reference, axis=1) < math.pi - 1e-6
    assert np.abs(ours[away] - reference[away]).max() < 1e-9
    for r, v in zip(R[:5], ours[:5], strict=True):  # one rotation at a time
        assert np.allclose(rotation_vector(r), v, atol=1e-15)


def test_orientation_error_is_in_the_goal_frame():
    """A turn t about the goal's own x axis is (t, 0, 0), whatever the goal."""
    R_goal = Rotation.from_rotvec([0.3, -1.1, 2.0]).as_matrix()
    R_tcp = R_goal @ Rotation.from_rotvec([0.2, 0.0, 0.0]).as_matrix()
    assert np.allclose(orientation_error(R_goal, R_tcp), [0.2, 0.0, 0.0], atol=1e-14)


def test_left_jacobian_inverse_by_finite_differences():
    """d/dd log(exp(d) exp(e)) at d = 0 is J_l^-1(e), from tiny to almost pi."""
    rng = np.random.default_rng(1)
    h = 1e-6
    for angle in (1e-8, 1e-4, 0.5, 2.0, 3.0, math.pi - 1e-3):
        axis = rng.normal(size=3)
        e = axis / np.linalg.norm(axis) * angle
        R = Rotation.from_rotvec(e).as_matrix()
        columns = []
        for k in range(3):
            d = np.zeros(3)
            d[k] = h
            plus = rotation_vector(Rotation.from_rotvec(d).as_matrix() @ R)
            minus = rotation_vector(Rotation.from_rotvec(-d).as_matrix() @ R)
            columns.append((plus - minus) / (2 * h))
        assert np.abs(np.array(columns).T - left_jacobian_inverse(e)).max() < 1e-6, angle


def test_error_jacobian_of_chains_by_finite_differences(library):
    """The chain's goal-frame error Jacobian against central differences of its FK, and the
    chain's pose and angular Jacobian against Pinocchio's."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for composition in random_compositions(library, 12, seed=3, min_dof=3):
        spec = ChainSpec.from_composition(composition)
        batch = ChainBatch.stack([spec])
        robot = Robot.from_composition(composition)
        R_goal = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        q = rng.uniform(spec.lower, spec.upper)
        R_tcp, p_tcp, _, axes = batch.pose(q[:, None])
        T = robot.tcp_pose(q)
        assert np.abs(R_tcp[..., 0] - T[:3, :3]).max() < 1e-12
        assert np.abs(p_tcp[:, 0] - T[:3, 3]).max() < 1e-12
        J_ang = batch.angular_jacobian(axes)[..., 0].T  # (3, n)
        assert np.abs(J_ang - robot.jacobian(q)[3:]).max() < 1e-12
        e = orientation_error(R_goal, R_tcp)[:, 0]
        J = error_jacobian(e, R_goal, J_ang)
        numeric = np.empty_like(J)
        for j in range(spec.n):
            dq = np.zeros(spec.n)
            dq[j] = h
            plus = orientation_error(R_goal, batch.pose((q + dq)[:, None])[0])[:, 0]
            minus = orientation_error(R_goal, batch.pose((q - dq)[:, None])[0])[:, 0]
            numeric[:, j] = (plus - minus) / (2 * h)
        assert np.abs(J - numeric).max() < 1e-6, composition.name


def test_pose_rows_by_finite_differences(library):
    """The Pinocchio solver's rows: J is d(p_tcp, e)/dq (e = -the orientation rows' error), a
    free axis's row zero."""
    rng = np.random.default_rng(11)
    h = 1e-6
    (composition,) = random_compositions(library, 1, seed=12, min_dof=5)
    robot = Robot.from_composition(composition)
    q = rng.uniform(robot.lower, robot.upper)
    target = Target(np.zeros(3), Rotation.random(random_state=13).as_matrix())
    angle = IKSettings(orientation_tolerance=EPS)
    _, J = pose_rows(robot, target, angle, q)
    numeric = np.empty_like(J)
    for j in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[j] = h
        plus, minus = (
            pose_rows(robot, target, angle, q + dq)[0],
            pose_rows(robot, target, angle, q - dq)[0],
        )
        numeric[:, j] = -(plus - minus) / (2 * h)  # e = target - f(q): J = -de/dq
    assert np.abs(J - numeric).max() < 1e-6
    _, J_free = pose_rows(robot, target, IKSettings(orientation_tolerance=(EPS, EPS, 4.0)), q)
    assert np.all(J_free[5] == 0.0)


def test_the_orientation_test_in_both_forms():
    e = np.array([1e-3 * 0.9, -1e-3 * 0.9, 2.5])
    assert not orientation_within(e, EPS)  # the angle is 2.5 rad
    assert orientation_within(e, FREE_YAW)
    assert not orientation_within(e * [1.2, 1.0, 1.0], FREE_YAW)
    assert orientation_within(e * [0, 0, 1e-4], EPS)  # |e| = 2.5e-4
    batch = np.stack([e, e * [2, 1, 1]], axis=1)
    assert orientation_within(batch, FREE_YAW).tolist() == [True, False]
    assert describe_tolerance(FREE_YAW) == "[0.001, 0.001, free] rad about the goal's x, y, z"


def test_residual_drops_free_axes_and_dead_zones_loose_ones():
    r, rows = residual(np.array([2e-3, 2e-4, 3.0]), (1e-3, 1e-3, math.pi))
    assert np.allclose(r, [1.5e-3, 0.0, 0.0]) and rows.tolist() == [1.0, 0.0, 0.0]
    r, rows = residual(np.array([2e-3, 2e-4, 3.0]), 1e-3)  # an angle: all driven to zero
    assert np.allclose(r, [2e-3, 2e-4, 3.0]) and rows.tolist() == [1.0, 1.0, 1.0]


# ------------------------------------------------------------------ a planar arm, closed form

_PLANAR = """<robot name="planar">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tcp"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tcp"/>
    <origin xyz="1 0 0"/></joint>
</robot>"""
"""Two unit links turning about z: at (cos a + cos(a + b), sin a + sin(a + b), 0) the tool's
yaw is a + b, so a position fixes the yaw (two branches: here 1.2 and 0.3 rad)."""

Q_STAR = np.array([0.3, 0.9])
POSITION = np.array([math.cos(0.3) + math.cos(1.2), math.sin(0.3) + math.sin(1.2), 0.0])
YAWS = (1.2, 0.3)


def _planar_chain() -> ChainBatch:
    fixed = np.stack([np.eye(4)] * 3)
    fixed[1, 0, 3] = fixed[2, 0, 3] = 1.0
    spec = ChainSpec(fixed, np.zeros(2, bool), np.full(2, -3.0), np.full(2, 3.0))
    return ChainBatch.stack([spec], 16)


def _yaw_target(yaw: float) -> Target:
    return Target(POSITION, Rotation.from_euler("z", yaw).as_matrix())


@pytest.mark.parametrize("yaw", [2.5, -2.0, 1.2 + 0.02])
def test_a_free_yaw_is_accepted_at_any_yaw_an_angle_only_at_the_arms_own(yaw):
    robot = Robot(_PLANAR)
    target = _yaw_target(yaw)
    batch = _planar_chain()
    seeds = draw_seeds(batch.lower[:, 0], batch.upper[:, 0], 16, np.random.default_rng(4))
    tight = IKSettings(orientation_tolerance=EPS)
    free = IKSettings(orientation_tolerance=FREE_YAW)
    # The angle: the least turn over both branches is far beyond 1 mrad, nothing passes.
    assert min(abs(yaw - y) for y in YAWS) > 10 * EPS
    q, _, _, ok = solve_batch_pose(batch, target, seeds.T, tight)
    assert not ok.any()
    assert not solve(robot, target, tight, seeds=seeds)
    # Free about z: the position alone decides; both solvers converge, Pinocchio confirms.
    q, pos, rot, ok = solve_batch_pose(batch, target, seeds.T, free)
    assert ok.sum() >= 8 and np.all(pos[ok] <= free.tolerance)
    for i in np.flatnonzero(ok):
        assert verify(robot, target, q[:, i], free)[0]
        assert not verify(robot, target, q[:, i], tight)[0]
        yaw_tcp = q[0, i] + q[1, i]  # the closed form: the tool's yaw is a + b
        assert min(abs(yaw_tcp - y) for y in YAWS) < 1e-3
        assert abs(rot[2, i] - math.remainder(yaw_tcp - yaw, 2 * math.pi)) < 1e-3
    assert solve(robot, target, free, seeds=seeds)


def test_the_arms_own_yaw_passes_both_forms():
    robot = Robot(_PLANAR)
    batch = _planar_chain()
    seeds = draw_seeds(batch.lower[:, 0], batch.upper[:, 0], 16, np.random.default_rng(5))
    for tolerance in (EPS, FREE_YAW):
        settings = IKSettings(orientation_tolerance=tolerance)
        q, _, _, ok = solve_batch_pose(batch, _yaw_target(1.2), seeds.T, settings)
        assert ok.any()
        assert all(
            verify(robot, _yaw_target(1.2), q[:, i], settings)[0] for i in np.flatnonzero(ok)
        )
        assert solve(robot, _yaw_target(1.2), settings, seeds=seeds)


def test_a_loose_axis_is_not_driven_to_zero():
    """Tilt tolerance 0.05 rad about x: a 3-D goal the arm can only meet tilted by 0.03 rad
    about the goal's x is met (the dead zone), while 0.01 rad about x is not."""
    robot = Robot(_PLANAR)
    batch = _planar_chain()
    seeds = draw_seeds(batch.lower[:, 0], batch.upper[:, 0], 16, np.random.default_rng(6))
    R_goal = Rotation.from_euler("z", 1.2).as_matrix() @ Rotation.from_euler("x", 0.03).as_matrix()
    target = Target(POSITION, R_goal)
    loose = IKSettings(orientation_tolerance=(0.05, EPS, EPS), max_iterations=200)
    _, _, rot, ok = solve_batch_pose(batch, target, seeds.T, loose)
    assert ok.any() and np.all(np.abs(rot[0, ok] + 0.03) < 1e-6)
    assert solve(robot, target, loose, seeds=seeds)
    strict = IKSettings(orientation_tolerance=(0.01, EPS, EPS))
    assert not solve_batch_pose(batch, target, seeds.T, strict)[3].any()
    assert not solve(robot, target, strict, seeds=seeds)


# ------------------------------------------------------------------ the two implementations


def test_the_6d_screen_and_pinocchio_agree(library):
    """On FK targets of random compositions the 6-D screen converges where Pinocchio's solver
    does, and every screened solution passes Pinocchio's check (both forms)."""
    rng = np.random.default_rng(8)
    agree = solved = 0
    for composition in random_compositions(library, 16, seed=9, min_dof=5):
        spec = ChainSpec.from_composition(composition)
        robot = Robot.from_composition(composition)
        T = robot.tcp_pose(rng.uniform(robot.lower, robot.upper))
        target = Target(T[:3, 3], T[:3, :3] @ Rotation.from_euler("z", 1.0).as_matrix())
        settings = IKSettings(orientation_tolerance=FREE_YAW)
        seeds = draw_seeds(spec.lower, spec.upper, 16, np.random.default_rng(10))
        q, _, _, ok = solve_batch_pose(ChainBatch.stack([spec], 16), target, seeds.T, settings)
        for i in np.flatnonzero(ok):
            assert verify(robot, target, q[:, i], settings)[0]
        pinocchio = bool(solve(robot, target, settings, seeds=seeds))
        agree += ok.any() == pinocchio
        solved += pinocchio
    assert solved >= 8 and agree >= 14


# ------------------------------------------------------------------ the task file


def _task(tmp_path: Path, tolerance: str) -> Path:
    path = tmp_path / "task.toml"
    path.write_text(
        "[start]\nposition = [1.0, 0.0, 1.0]\n"
        "[goal]\nposition = [0.0, 1.0, 1.0]\nrpy = [3.14159, 0.0, 0.0]\n"
        f"orientation_tolerance = {tolerance}\n"
    )
    return path


def test_task_file_per_axis_tolerance(tmp_path):
    task = Task.load(_task(tmp_path, "[1e-3, 1e-3, 3.15]"))
    assert task.goal.orientation_tolerance == (1e-3, 1e-3, 3.15)
    assert task.ik_settings(task.goal).orientation_tolerance == (1e-3, 1e-3, 3.15)
    assert Task.load(_task(tmp_path, "2e-3")).goal.orientation_tolerance == 2e-3


@pytest.mark.parametrize(
    ("value", "phrase"),
    [
        (
            "[1e-3, 1e-3]",
            "goal.orientation_tolerance: must be a number (the angle [rad]) or a list of 3",
        ),
        ('[1e-3, "x", 1]', "goal.orientation_tolerance[1]: must be a number"),
        (
            "[1e-3, 0.5, 3.15]",
            "goal.orientation_tolerance[1]: must be in [1e-09, 0.1] rad or >= pi",
        ),
        ("[1e-3, 0, 3.15]", "goal.orientation_tolerance[1]: must be > 0"),
        ("[1e-3, 1e-3, 7]", "goal.orientation_tolerance[2]: must be <= 6.28319"),
        ('"down"', "goal.orientation_tolerance: must be a number"),
    ],
)
def test_task_file_bad_orientation_tolerance(tmp_path, value, phrase):
    with pytest.raises(TaskError) as info:
        Task.load(_task(tmp_path, value))
    message = str(info.value)
    assert phrase in message and "\n" not in message


def test_a_free_yaw_goal_passes_kinematics_where_the_angle_fails(library):
    """A pick-place composition rejected on the goal's orientation (1 mrad, the angle) passes
    with the turn about the goal's z axis free; its kept solutions pass that test only."""
    from synth.funnel import Candidate, Context, KinematicsStage
    from synth.model.composition import parse_composition

    task = Task.built_in("pick-place")
    candidate = Candidate(parse_composition("B-J1-L1-J1-L1-J1-L1-J1-L1-J1-L1-EE2", library))
    (angle,) = KinematicsStage().evaluate([candidate], task, Context())
    assert not angle.passed and "meets its orientation" in angle.reason
    assert "tolerance 0.001 rad)" in angle.reason
    (place,) = task.via  # goal 2 of pick, place, return: the oriented one
    free = replace(task, via=(replace(place, orientation_tolerance=FREE_YAW),))
    (axes,) = KinematicsStage().evaluate([candidate], free, Context())
    assert axes.passed and axes.candidate.q_via
    robot = Robot.from_composition(candidate.composition)
    target = task.target(place)
    for q in axes.candidate.q_via[0]:
        assert verify(robot, target, q, free.ik_settings(free.via[0]))[0]
        assert not verify(robot, target, q, task.ik_settings(place))[0]


def test_the_recheck_applies_the_same_test(library):
    """``synth check``'s re-check of a path ending at a free-yaw solution: no orientation problem
    under the per-axis tolerance, the turn named under the angle."""
    from synth.funnel import Candidate, Context, KinematicsStage
    from synth.funnel.synthesis import task_dict
    from synth.io.recheck import recheck_path
    from synth.model.assembly import assemble_urdf
    from synth.model.composition import parse_composition

    composition = parse_composition("B-J1-L1-J1-L1-J1-L1-J1-L1-J1-L1-EE2", library)
    pick_place = Task.built_in("pick-place")
    task = replace(pick_place, via=(), goal=pick_place.via[0])  # pick, then the oriented place
    free = replace(task, goal=replace(task.goal, orientation_tolerance=FREE_YAW))
    (verdict,) = KinematicsStage().evaluate([Candidate(composition)], free, Context())
    path = np.array([verdict.candidate.q_start[0], verdict.candidate.q_goal[0]])
    urdf, kinds = assemble_urdf(composition), [m.kind for m in composition.modules]

    def turned(t: Task) -> list[str]:
        report = recheck_path(urdf, kinds, path, task_dict(t), t.dt, composition.name, "path")
        return [p for p in report.problems if "orientation" in p]

    assert turned(free) == []
    (problem,) = turned(task)
    assert "from the goal's orientation (tolerance 0.001 rad)" in problem
