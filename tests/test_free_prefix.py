"""The collision model's closed-form "free" (``CollisionModel.free_prefix``) and "in contact"
(``CollisionModel.sure_contact``) are decisions Coal agrees with, and the sampling planners'
edge checker decides and counts as it did with Coal alone."""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from synth.model.shapes import Box, Sphere
from synth.model.task import Task
from synth.physics.collision import SURE, CollisionModel, base_obstacles
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import SLACK, TorqueCertifier, check_path, holding_torques, holds_payload
from synth.planning.edges import EdgeChecker
from tests.utils import random_compositions


def _models(library, count: int, seed: int) -> list[CollisionModel]:
    """Collision models of random compositions with the task's obstacles and with spheres
    moved near the bodies (contacts, centres inside cylinders, near misses)."""
    task = Task.default()
    rng = np.random.default_rng(seed)
    models = []
    for composition in random_compositions(library, count, seed=seed, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        problem = Problem.of(robot, task)
        models.append(problem.collisions)
        spheres = [
            Sphere(
                tuple(rng.uniform(-0.5, 0.5, 3) + np.array([0.0, 0.0, 0.5])),
                rng.uniform(0.02, 0.15),
            )
            for _ in range(4)
        ]
        models.append(CollisionModel(robot, base_obstacles(spheres, None, problem.T_world_base)))
    return models


@pytest.fixture(scope="module")
def models(library):
    return _models(library, 10, seed=41)


def test_free_means_coal_finds_both_values_above_zero(models):
    rng = np.random.default_rng(42)
    free = busy = 0
    for model in models:
        robot = model.robot
        Q = rng.uniform(robot.lower, robot.upper, size=(150, robot.nq))
        chain, shapes = model._batched
        w_value, _, s_value, _, _ = shapes.closest(*chain.frames(Q.T), overall=True)
        expected = np.minimum(w_value, s_value) > SURE  # the closed forms, independently
        for q, sure in zip(Q, expected, strict=True):
            ours = model.free_prefix(q[None])
            assert ours == int(sure)
            d_world, _, d_own, _ = model.clearances(q)
            if ours:
                assert d_world > 0.0 and d_own > 0.0
                free += 1
            else:
                busy += 1
        first = int(np.argmin(expected)) if not expected.all() else len(Q)
        assert model.free_prefix(Q) == first
        assert model.free_prefix(Q[:0]) == 0
    assert free > 100 and busy > 100  # both answers were tried


def test_no_free_prefix_without_closed_forms(library):
    task = Task.default()
    (composition,) = random_compositions(library, 1, seed=3, min_dof=4, max_dof=6)
    robot = Robot.from_composition(composition)
    T = Problem.of(robot, task).T_world_base
    model = CollisionModel(robot, base_obstacles([Box((2.0, 2.0, 2.0), (0.1, 0.1, 0.1))], None, T))
    assert not model.closed_form
    assert model.free_prefix(np.zeros((5, robot.nq))) == 0


def test_sure_contact_is_coal_closest_pair_in_contact(models):
    rng = np.random.default_rng(45)
    settled = unsettled = 0
    for model in models:
        robot = model.robot
        for q in rng.uniform(robot.lower, robot.upper, size=(150, robot.nq)):
            sure = model.sure_contact(q)
            d_world, i_world, d_own, _ = model.clearances(q)
            if sure is None:
                unsettled += 1
                continue
            pair, value = sure
            assert pair == i_world and d_world <= 0.0 and d_world <= d_own
            assert abs(value - d_world) <= 1e-12
            assert model.first_contact(q) == model.contact(pair, d_world)
            settled += 1
    assert settled > 100 and unsettled > 100  # both answers were tried


class _CoalOnly(CollisionModel):
    """The same model, every configuration decided by Coal."""

    def free_prefix(self, Q: np.ndarray) -> int:
        return 0

    def sure_contact(self, q: np.ndarray) -> tuple[int, float] | None:
        return None

    def blend_free(self, a, b, rest, s, start, Q):
        Q[start] = a * rest[start] + b * s[start]
        return start, None

    @property
    def closed_forms(self):
        return None


def _states(library, task: Task, rng, count: int, seed: int):
    """(robot, problem, random configurations (count, nq), the median over them of the
    largest torque ratio under the task's load) of 8 random compositions of 3 to 7 joints."""
    for composition in random_compositions(library, 8, seed=seed, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        problem = Problem.of(robot, task)
        Q = rng.uniform(robot.lower, robot.upper, size=(count, robot.nq))
        tau = np.array([np.abs(holding_torques(robot, problem.loads[0], q)) for q in Q])
        yield robot, problem, Q, float(np.median((tau / robot.effort).max(axis=1)))


def test_the_compiled_state_and_load_tests_are_pinocchio_s(library):
    """kernels.state's codes and force_holds_rows' answers against the collision model,
    Coal and Pinocchio's torques (holds_payload), on states over the joint ranges and near
    the torque limits (loads scaled so that many torques are within 1 % of a limit)."""
    task = Task.default()
    rng = np.random.default_rng(47)
    codes: Counter[int] = Counter()
    for robot, problem, Q, scale in _states(library, task, rng, 200, seed=48):
        load = problem.loads[0]
        for factor in (1.0, 1.0 / scale):
            scaled = replace(load, force=load.force * factor)
            phases = (problem.phases[0], scaled, *problem.phases[2:])
            scaled_problem = replace(problem, phases=phases).with_collisions(problem.collisions)
            checker = EdgeChecker(scaled_problem)
            assert checker._state is not None and checker._rows is not None
            for q in Q:
                code, pair, value = checker._state(q)
                codes[code] += 1
                holds = holds_payload(robot, scaled, q)
                if code == 0:
                    assert model_free(problem, q) and holds
                elif code == 5:
                    assert model_free(problem, q) and not holds
                elif code == 2:
                    assert (pair, value) == problem.collisions.sure_contact(q)
                elif code == 4:
                    assert model_free(problem, q)
            for rows in np.array_split(Q, 20):
                settled = checker._rows(rows)
                if settled >= 0:
                    assert bool(settled) == all(holds_payload(robot, scaled, q) for q in rows)
    assert codes[0] > 100 and codes[5] > 100 and codes[2] > 100, codes


def test_a_settled_torque_certificate_is_check_path_s(library):
    """Where the compiled torques settle an edge's certificate
    (``TorqueCertifier.passes_surely``, as the edge checker and the avoidance planner ask),
    check_path certifies the edge too; the magnitudes are Pinocchio's to far within the
    slack. On edges between random configurations under the task's load and under loads
    scaled so that the median state is at its limit, both outcomes occur."""
    task = Task.default()
    rng = np.random.default_rng(53)
    outcomes: Counter[tuple[bool, bool]] = Counter()
    for robot, problem, Q, scale in _states(library, task, rng, 60, seed=54):
        load = problem.loads[0]
        if scale < 1e-6:  # every joint's axis along the force: no torque to scale
            continue
        for factor in (1.0, 1.0 / scale):
            scaled = replace(load, force=load.force * factor)
            for a, b in zip(Q[::2], Q[1::2], strict=True):
                b = a + (b - a) * rng.uniform(0.02, 1.0)  # short and long edges
                segment = JointPath.cubic(a, b)
                dt = 1.0 / max(2, int(np.ceil(np.max(np.abs(b - a)) / 0.05)))
                certifier = TorqueCertifier.of(robot, scaled)
                settled = certifier.passes_surely(segment, dt)
                ok = check_path(robot, scaled, segment, dt)[0]
                assert ok or not settled
                outcomes[settled, ok] += 1
                _, samples = segment.samples(dt)
                exact = np.abs(robot.static_torques_many(samples, scaled.force))
                assert (
                    np.abs(certifier._magnitudes(samples) - exact).max()
                    < 1e-3 * SLACK * (1.0 + certifier.limit).min()
                )
    assert outcomes[True, True] and outcomes[False, True] and outcomes[False, False], outcomes


def model_free(problem: Problem, q: np.ndarray) -> bool:
    d_world, _, d_own, _ = problem.collisions.clearances(q)
    return d_world > 0.0 and d_own > 0.0


def test_blend_free_rows_and_decisions(models):
    """The rows it writes are numpy's blends bit for bit; where it stops, free_prefix stops
    and sure_contact settles the same contact."""
    rng = np.random.default_rng(46)
    stops = 0
    for model in models:
        robot = model.robot
        for _ in range(20):
            a, b = rng.uniform(robot.lower, robot.upper, size=(2, robot.nq))
            s = rng.uniform(0.0, 1.0, size=(int(rng.integers(2, 40)), 1))
            rest = 1.0 - s
            expected = a * rest + b * s
            start = int(rng.integers(0, len(s)))
            Q = np.full_like(expected, np.nan)
            k, contact = model.blend_free(a, b, rest, s, start, Q)
            assert k == start + model.free_prefix(expected[start:])
            assert np.array_equal(Q[start : k + 1], expected[start : k + 1])
            if k < len(s):
                assert contact == model.sure_contact(expected[k])
                stops += 1
    assert stops > 50


def test_edge_checker_decides_and_counts_as_with_coal_alone(library):
    task = Task.default()
    rng = np.random.default_rng(43)
    decided = 0
    for composition in random_compositions(library, 6, seed=44, min_dof=4, max_dof=7):
        robot = Robot.from_composition(composition)
        problem = Problem.of(robot, task)
        coal_only = problem.with_collisions(_CoalOnly(robot, problem.obstacles))
        ours, theirs = EdgeChecker(problem), EdgeChecker(coal_only)
        Q = rng.uniform(robot.lower, robot.upper, size=(40, robot.nq))
        for a, b in itertools.pairwise(Q):
            near = a + (b - a) * rng.uniform(0.05, 0.3)
            for x, y in ((a, b), (a, near)):
                assert ours.state_ok(x) == theirs.state_ok(x)
                assert ours.screen_ok(x, y) == theirs.screen_ok(x, y)
                assert ours.evaluations == theirs.evaluations
                decided += 1
        assert ours.edge_failures == theirs.edge_failures
        assert [ours.failure(q) for q in Q if not ours.state_ok(q)] == [
            theirs.failure(q) for q in Q if not theirs.state_ok(q)
        ]
    assert decided > 200
