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
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import holding_torques, holds_payload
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


def test_the_compiled_state_and_load_tests_are_pinocchio_s(library):
    """kernels.state's codes and force_holds_rows' answers against the collision model,
    Coal and Pinocchio's torques (holds_payload), on states over the joint ranges and near
    the torque limits (loads scaled so that many torques are within 1 % of a limit)."""
    task = Task.default()
    rng = np.random.default_rng(47)
    codes: Counter[int] = Counter()
    for composition in random_compositions(library, 8, seed=48, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        problem = Problem.of(robot, task)
        load = problem.loads[0]
        Q = rng.uniform(robot.lower, robot.upper, size=(200, robot.nq))
        tau = np.array([np.abs(holding_torques(robot, load, q)) for q in Q])
        scale = float(np.median((tau / robot.effort).max(axis=1)))  # about half overloaded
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
