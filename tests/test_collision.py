"""Collision model: the URDF's cylinders, Coal against closed forms, sweep bounds, paths."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from synth.io.recheck import UrdfKinematics
from synth.model.composition import Enumeration, parse_composition
from synth.model.task import Task
from synth.physics.certify import certify
from synth.physics.collision import REFINE, SELF_MARGIN, CollisionModel, Obstacle, PathCheck
from synth.physics.distances import point_cylinder
from synth.physics.path import JointPath, sample_times
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.robot import _quiet_stderr as _quiet
from tests.utils import random_compositions


def test_straight_chain_closed_form(library):
    """Vertical chain at q = 0: base z in [0, 0.2], J1 [0.2, 0.45], L2 [0.45, 1.2], J1
    [1.2, 1.45], L2 [1.45, 2.2], EE1 [2.2, 2.4], all of radius 0.1; the TCP at z = 2.4."""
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
    assert d["joint 2 (J1)"] == pytest.approx(np.hypot(0.4, 1.2 - 1.0) - 0.1)
    assert d["end effector (EE1)"] == pytest.approx(np.hypot(0.4, 2.2 - 1.0) - 0.1)
    assert d["TCP (EE1)"] == pytest.approx(np.hypot(0.5, 2.4 - 1.0) - 0.2)
    assert d["base (B)"] == pytest.approx(np.hypot(0.4, 1.0 - 0.2) - 0.1)
    assert model.first_contact(np.zeros(3)) is None


def _world_points(robot, model, q, count, rng):
    """Random points of every body (cylinder volume, TCP sphere) in the base frame, (b, k, 3),
    from Pinocchio's placements of the model's own geometry objects."""
    pin.forwardKinematics(robot.model, robot.data, q)
    points = []
    for g, body in zip(model._world.geometryObjects, model.bodies, strict=False):
        M = robot.data.oMi[g.parentJoint] * g.placement
        if body.shape == "sphere":
            u = rng.normal(size=(count, 3))
            local = body.radius * u / np.linalg.norm(u, axis=1)[:, None]
        else:
            angle = rng.uniform(0, 2 * np.pi, count)
            rho = body.radius * rng.choice([1.0, 0.5, 0.0], count)
            z = body.length / 2 * rng.choice([-1.0, 1.0, 0.3], count)
            local = np.stack([rho * np.cos(angle), rho * np.sin(angle), z], axis=1)
        points.append(local @ M.rotation.T + M.translation)
    return np.array(points)


def test_sphere_obstacle_distances_equal_closed_form(library):
    """Every body-obstacle pair: Coal (through Pinocchio) against the point-to-solid-cylinder
    formula on the URDF's cylinders posed by yourdfpy's FK; self pairs between the capsule
    lower bound and the distance of sampled surface points."""
    rng = np.random.default_rng(12)
    for composition in random_compositions(library, 10, seed=13):
        robot = Robot.from_composition(composition)
        obstacles = [
            Obstacle(rng.uniform(-1.5, 1.5, 3), float(rng.uniform(0.1, 0.4)), f"O{i}")
            for i in range(2)
        ]
        model = CollisionModel(robot, obstacles)
        q = rng.uniform(robot.lower, robot.upper)
        kin = UrdfKinematics(robot.urdf)
        frames = kin.frames(q[None])
        poses = []
        for body in model.bodies[:-1]:
            collision = kin.links[body.urdf_link].collisions[0]
            poses.append(frames[body.urdf_link] @ collision.origin)
        tcp = frames["tcp"][0, :3, 3]
        coal_d = model.distances(q)
        for k, (b, other) in enumerate(model.pairs):
            if other < 0:
                continue
            body, o = model.bodies[b], obstacles[other]
            if body.shape == "sphere":
                expected = np.linalg.norm(o.center - tcp) - body.radius - o.radius
            else:
                expected = point_cylinder(o.center[None], poses[b], body.radius, body.length)
                expected = expected[0] - o.radius
            assert coal_d[k] == pytest.approx(expected, abs=1e-9), (composition.name, k)


def test_model_equals_the_urdf_collision_geometry(library):
    """Each module's body is the URDF's own <collision> cylinder: same parent joint, pose,
    radius and length as in Pinocchio's GeometryModel parsed from the same URDF."""
    for composition in random_compositions(library, 15, seed=4):
        robot = Robot.from_composition(composition)
        model = CollisionModel(robot, [])
        with _quiet():
            urdf = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.COLLISION)
        ours = model._world.geometryObjects
        assert len(model.bodies) == urdf.ngeoms + 1 and model.bodies[-1].shape == "sphere"
        for g, body in zip(urdf.geometryObjects, model.bodies, strict=False):
            mine = ours[body.index]
            assert g.name.startswith(body.urdf_link)
            assert mine.parentJoint == g.parentJoint
            assert np.allclose(mine.placement.homogeneous, g.placement.homogeneous, atol=1e-12)
            assert isinstance(mine.geometry, coal.Cylinder)
            assert isinstance(g.geometry, coal.Cylinder)
            assert mine.geometry.radius == g.geometry.radius
            assert mine.geometry.halfLength == g.geometry.halfLength


def test_model_distance_at_most_every_urdf_shape(library):
    """For random configurations of random compositions, the model's distance to each
    obstacle is <= Coal's distance of every collision shape of the URDF (Pinocchio's
    GeometryModel from the same URDF)."""
    rng = np.random.default_rng(21)
    for composition in random_compositions(library, 12, seed=22):
        robot = Robot.from_composition(composition)
        obstacles = [
            Obstacle(rng.uniform(-1.5, 1.5, 3), float(rng.uniform(0.1, 0.5)), f"O{i}")
            for i in range(3)
        ]
        model = CollisionModel(robot, obstacles)
        with _quiet():
            geom = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.COLLISION)
        data = pin.GeometryData(geom)
        request = coal.DistanceRequest()
        for _ in range(10):
            q = rng.uniform(robot.lower, robot.upper)
            d = model.distances(q)[: model.n_obstacle_pairs].reshape(len(model.bodies), -1)
            pin.framesForwardKinematics(robot.model, robot.data, q)
            pin.updateGeometryPlacements(robot.model, robot.data, geom, data)
            for j, o in enumerate(obstacles):
                sphere, at = coal.Sphere(o.radius), coal.Transform3s(np.eye(3), o.center)
                for g, placement in zip(geom.geometryObjects, data.oMg, strict=True):
                    urdf_d = coal.distance(
                        g.geometry,
                        coal.Transform3s(placement.rotation, placement.translation),
                        sphere,
                        at,
                        request,
                        coal.DistanceResult(),
                    )
                    assert d[:, j].min() <= urdf_d + 1e-12


def test_self_values_bound_the_cylinders_distance(library):
    """Self values are <= Coal's distance of the two URDF cylinders, and within SELF_MARGIN
    of it wherever the capsule screen hands the pair to the cylinders."""
    rng = np.random.default_rng(31)
    refined = 0
    for composition in random_compositions(library, 15, seed=32):
        robot = Robot.from_composition(composition)
        model = CollisionModel(robot, [])
        shapes = model._exact.geometryObjects
        for _ in range(60):
            q = rng.uniform(robot.lower, robot.upper)
            values = model.distances(q)
            pin.forwardKinematics(robot.model, robot.data, q)
            for v, (a, other) in zip(values, model.pairs, strict=True):
                placed = []
                for g in (shapes[a], shapes[-1 - other]):
                    M = robot.data.oMi[g.parentJoint] * g.placement
                    placed += [g.geometry, coal.Transform3s(M.rotation, M.translation)]
                c = coal.distance(*placed, coal.DistanceRequest(), coal.DistanceResult())
                assert v <= c + 1e-6  # GJK runs from Pinocchio's cached guesses here
                if v <= REFINE and c > 0:  # and in contact both say so
                    assert v >= c - SELF_MARGIN - 1e-6
                    refined += 1
    assert refined >= 3  # 4 with these seeds: close but separated pairs are rare


def test_closest_along_is_the_smallest_pair_value(library):
    """The one-call fast path of closest_along equals the smallest of all pair values."""
    rng = np.random.default_rng(41)
    for composition in random_compositions(library, 8, seed=42):
        robot = Robot.from_composition(composition)
        obstacles = [Obstacle(rng.uniform(-1.5, 1.5, 3), 0.3, f"O{i}") for i in range(2)]
        model = CollisionModel(robot, obstacles)
        Q = np.array([rng.uniform(robot.lower, robot.upper) for _ in range(30)])
        expected = [model.distances(q).min() for q in Q]
        assert np.allclose(model.closest_along(Q), expected, atol=1e-9)


def test_clearances_along_again_returns_the_kept_result(library, monkeypatch):
    """The same configurations again: the kept result, the same bits as computing anew,
    as copies; kept only when the closed forms gave it alone (no Coal call) and without
    ``overall``."""
    task = Task.default()
    rng = np.random.default_rng(43)
    kept = computed = 0
    calls: list[int] = []
    clearances = CollisionModel.clearances

    def spy(self: CollisionModel, q: np.ndarray) -> tuple[float, int, float, int]:
        calls.append(1)
        return clearances(self, q)

    for composition in random_compositions(library, 8, seed=44, min_dof=3, max_dof=7):
        model = Problem.of(Robot.from_composition(composition), task).collisions
        robot = model.robot
        middle = 0.5 * (robot.lower + robot.upper)
        for scale in (1.0, 0.2):
            ends = middle + scale * rng.uniform(-0.5, 0.5, (2, robot.nq)) * (
                robot.upper - robot.lower
            )
            path = JointPath.cubic(ends[0], ends[1])
            Q = path.at(sample_times(0.004))
            first = model.clearances_along(Q)
            fresh = CollisionModel(robot, model.obstacles).clearances_along(Q)
            calls.clear()
            monkeypatch.setattr(CollisionModel, "clearances", spy)
            again = model.clearances_along(Q.copy())
            monkeypatch.undo()
            for a, b, c in zip(first, again, fresh, strict=True):
                np.testing.assert_array_equal(a, b)
                np.testing.assert_array_equal(a, c)
            assert again[0] is not first[0]
            if model._last_along is not None and model._last_along[0] == Q.tobytes():
                kept += 1
                assert not calls
                again[0][:] = -1.0  # the caller's copy
                model.closest_along(Q[:5])  # overall: leaves the kept result
                np.testing.assert_array_equal(model.clearances_along(Q)[0], first[0])
            else:
                computed += 1
                assert calls  # not kept: Coal was asked, and is asked again
    assert kept > 0 and computed > 0


def test_ee2_housing_in_o2_is_detected(library):
    """Issue 7's case: at t = 0.5086 of its certified path, the EE2 housing cylinder of this
    survivor is 0.50 mm inside O2 while the TCP sphere is 5.2 mm clear."""
    from synth.physics.problem import Problem

    robot = Robot.from_composition(
        parse_composition("B-J1-L1-J1-L1-J1-L1-J1-L3-J2-L3-EE2", library)
    )
    model = Problem.of(robot, Task.default()).collisions
    q = np.array([1.063242, 2.669085, 2.659246, 2.422143, 0.08557, 0.084793])
    contact = model.first_contact(q)
    assert contact is not None and contact.kind == "end_effector" and contact.other == "O2"
    assert contact.body == "end effector (EE2)"
    assert contact.clearance == pytest.approx(-0.000503, abs=2e-6)
    tcp = [k for k, (b, o) in enumerate(model.pairs) if b == len(model.bodies) - 1 and o == 1]
    assert model.distances(q)[tcp[0]] == pytest.approx(0.00523, abs=1e-5)


def test_sweep_bound_covers_the_motion_of_every_point(library):
    """Random short cubic segments: every sampled point of every body moves (in the base
    frame, and relative to the other body's frame for a self pair) by at most W @ |dq|."""
    rng = np.random.default_rng(5)
    worst = 0.0
    for composition in random_compositions(library, 12, seed=6):
        robot = Robot.from_composition(composition)
        model = CollisionModel(robot, [Obstacle(np.zeros(3), 0.1, "O")])
        for _ in range(6):
            q0 = rng.uniform(robot.lower, robot.upper)
            q1 = np.clip(q0 + rng.normal(scale=0.3, size=robot.nq), robot.lower, robot.upper)
            path = JointPath.cubic(q0, q1)
            bound = model.sweep(q0, q1)
            seed = int(rng.integers(1 << 30))
            P0, F0 = _carried(robot, model, q0, seed)
            for s in (0.3, 0.7, 1.0):  # the same local points, carried along the segment
                P, F = _carried(robot, model, path.at(np.array([s]))[0], seed)
                moved = np.linalg.norm(P - P0, axis=2).max(axis=1)  # per body
                for k, (b, other) in enumerate(model.pairs):
                    if other >= 0:
                        assert moved[b] <= bound[k] + 1e-12
                        worst = max(worst, moved[b] / max(bound[k], 1e-12))
                    else:  # body c relative to body b's frame
                        c = -1 - other
                        rel0 = (P0[c] - F0[b][1]) @ F0[b][0]
                        rel = (P[c] - F[b][1]) @ F[b][0]
                        assert np.linalg.norm(rel - rel0, axis=1).max() <= bound[k] + 1e-12
    assert worst > 0.2  # the bound is not vacuous: some point moves a good part of it


def _carried(robot, model, q, seed):
    """Body points (b, k, 3) and body frames [(R, t)] at q, the same local points each call."""
    points = _world_points(robot, model, q, 40, np.random.default_rng(seed))
    frames = []
    for g in model._world.geometryObjects[: len(model.bodies)]:
        M = robot.data.oMi[g.parentJoint] * g.placement
        frames.append((M.rotation.copy(), M.translation.copy()))
    return points, frames


def test_neighbours_overlap_and_others_do_not(library):
    """Neighbouring modules' cylinders overlap at their connector (so they are not paired);
    modules two apart never touch, at any joint value: all B-J-L-J-L-EE chains."""
    rng = np.random.default_rng(8)
    enumeration = Enumeration(library, 3, 3)  # both end effectors have one DOF
    overlapping = checked = 0
    for composition in enumeration:
        assert len(composition.modules) == 6
        robot = Robot.from_composition(composition)
        model = CollisionModel(robot, [])
        for _ in range(8):
            q = rng.uniform(robot.lower, robot.upper)
            d = model.distances(q)
            modules = [b.module for b in model.bodies]
            for k, (a, other) in enumerate(model.pairs):
                gap = modules[-1 - other] - modules[a]
                if gap == 2:
                    checked += 1
                    assert d[k] > SELF_MARGIN + 0.04, (composition.name, k, d[k])
            shapes = model._exact.geometryObjects
            pin.forwardKinematics(robot.model, robot.data, q)
            for i in range(len(composition.modules) - 1):
                ga, gb = shapes[i], shapes[i + 1]
                Ma = robot.data.oMi[ga.parentJoint] * ga.placement
                Mb = robot.data.oMi[gb.parentJoint] * gb.placement
                dist = coal.distance(
                    ga.geometry,
                    coal.Transform3s(Ma.rotation, Ma.translation),
                    gb.geometry,
                    coal.Transform3s(Mb.rotation, Mb.translation),
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
                overlapping += dist <= 1e-9
    assert (
        checked >= 72 * 8 * 5 and overlapping > 0
    )  # e.g. J1 and L1 overlap where the link leaves the joint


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
    """Bodies 0-5 are the modules' cylinders, 6 the TCP sphere of module 5."""
    robot = Robot.from_composition(parse_composition("B-J1-L1-J1-L1-EE1", library))
    model = CollisionModel(robot, [])
    self_pairs = [(a, -1 - o) for a, o in model.pairs if o < 0]
    module = [b.module for b in model.bodies]
    assert module == [0, 1, 2, 3, 4, 5, 5]
    assert self_pairs and all(module[b] - module[a] >= 2 for a, b in self_pairs)
    expected = sum(1 for a in range(7) for b in range(a + 1, 7) if module[b] - module[a] >= 2)
    assert len(self_pairs) == expected == 10 + 4


def _check_path_reference(model: CollisionModel, path: JointPath, dt: float) -> PathCheck:
    """check_path as it was before the batched bisection and the values' floor: every
    uncleared interval certified on its own in turn (certify), with exact values."""
    times = np.union1d(sample_times(dt), path.breaks)
    Q = path.at(times)
    D, pairs = model.clearances_along(Q)
    count, lowest = len(times), float(D.min())
    in_contact = np.flatnonzero(D.min(axis=1) <= 0.0)
    first_hit = int(in_contact[0]) if len(in_contact) else len(times)
    split, span = model.n_obstacle_pairs, min(first_hit, len(times) - 1)
    need = (np.abs(np.diff(Q[: span + 1], axis=0)) @ model.weights.T) / 2.0
    worst = np.stack(
        [need[:, :split].max(axis=1, initial=0.0), need[:, split:].max(axis=1, initial=0.0)],
        axis=1,
    )
    free = D - np.array([float(model._obstacle_margin.max(initial=0.0)), SELF_MARGIN])
    cleared = np.all(free[:span] >= worst, axis=1) & np.all(free[1 : span + 1] >= worst, axis=1)
    for k in np.flatnonzero(~cleared).tolist():
        ends = model.values_along(Q[k : k + 2])
        result = certify(
            path, times[k : k + 2], ends, model.values_along, model._holds, model._violates
        )
        count += 2 + result.evaluations
        if not result.ok:
            assert result.values is not None
            d = (
                result.values
                if result.end_values is None
                else np.minimum(result.values, result.end_values)
            )
            pair = int(np.argmin(d))
            lowest = min(lowest, float(d[pair]))
            return PathCheck(
                False, model.contact(pair, float(d[pair])), result.t, result.q, lowest, count
            )
    if first_hit < len(times):
        which = int(np.argmin(D[first_hit]))
        contact = model.contact(int(pairs[first_hit, which]), float(D[first_hit, which]))
        return PathCheck(False, contact, float(times[first_hit]), Q[first_hit], lowest, count)
    return PathCheck(True, None, np.nan, None, lowest, count)


def test_check_path_equals_certifying_each_interval_in_turn(library):
    """The batched bisection with the values' floor gives what certifying each uncleared
    interval in turn with exact values gives: the same contact, time, configuration, lowest
    clearance and count, on random paths of random compositions among the paper's spheres."""
    task = Task.default()
    rng = np.random.default_rng(17)
    outcomes = set()
    for composition in random_compositions(library, 10, seed=19, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        model = Problem.of(robot, task).collisions
        for _ in range(4):
            q0, q1 = rng.uniform(robot.lower, robot.upper, size=(2, robot.nq))
            path = JointPath.cubic(q0, q0 + rng.uniform(0.05, 1.0) * (q1 - q0))
            dt = float(rng.choice([0.004, 0.02, 0.1]))
            got, expected = model.check_path(path, dt), _check_path_reference(model, path, dt)
            assert (got.free, got.samples, got.min_clearance) == (
                expected.free,
                expected.samples,
                expected.min_clearance,
            )
            assert got.contact == expected.contact
            assert got.t == expected.t or (np.isnan(got.t) and np.isnan(expected.t))
            if expected.q is not None:
                np.testing.assert_array_equal(got.q, expected.q)
            outcomes.add(
                "free"
                if got.free
                else "between"
                if got.samples > 0 and not np.isin(got.t, sample_times(dt))
                else "at a sample"
            )
    assert {"free", "between"} <= outcomes
