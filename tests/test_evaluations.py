"""The sampling planners' evaluations: the quick paths compute what the plain ones do."""

from __future__ import annotations

import numpy as np

from synth.model.task import Task
from synth.physics.collision import REFINE, CollisionModel
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import Load, holding_torques, holds_payload
from synth.planning.edges import EdgeChecker, PayloadTest
from tests.utils import random_compositions


def _problems(library, count: int, seed: int) -> list[Problem]:
    task = Task.default()
    return [
        Problem.of(Robot.from_composition(c), task)
        for c in random_compositions(library, count, seed, min_dof=4)
    ]


def test_payload_test_is_holds_payload(library):
    rng = np.random.default_rng(3)
    loads = [
        Load(np.array([0.0, 0.0, -50.0]), np.zeros(3)),
        Load(rng.normal(size=3) * 30, rng.normal(size=3) * 5),
        Load(np.array([0.0, 0.0, -20.0]), np.zeros(3), np.array([0.0, 0.0, -9.81])),
    ]
    checked = {True: 0, False: 0}
    for problem in _problems(library, 12, 5):
        composition = problem.robot.composition
        Q = rng.uniform(problem.robot.lower, problem.robot.upper, size=(40, problem.robot.nq))
        for load in loads:
            # limits at some configurations' own torques: the test's boundary is exercised
            tau = [np.abs(holding_torques(problem.robot, load, q)) for q in Q[:2]]
            for effort, at in ((tau[0] * (1.0 + 1e-9), None), (tau[1] / (1.0 + 3e-9), 1)):
                robot = Robot.from_composition(composition)  # a new robot: no cached limits
                robot.effort = effort
                test = PayloadTest(robot, load)
                for q in Q:
                    assert test(q) == holds_payload(robot, load, q)
                    checked[test(q)] += 1
                for k in range(0, 40, 5):
                    assert test.all(Q[k : k + 5]) == all(
                        holds_payload(robot, load, q) for q in Q[k : k + 5]
                    )
                if at is not None:
                    assert not test(Q[at]) and not holds_payload(robot, load, Q[at])
    assert checked[True] > 50 and checked[False] > 50


def test_force_torques_of_is_holding_torques_and_all_tests_every_row(library):
    rng = np.random.default_rng(8)
    load = Load(np.array([0.0, 0.0, -50.0]), np.zeros(3))
    for problem in _problems(library, 8, 9):
        robot = problem.robot
        Q = rng.uniform(robot.lower, robot.upper, size=(40, robot.nq))
        torques = robot.force_torques_of(load.force)
        for q in Q:
            assert torques(q).tobytes() == holding_torques(robot, load, q).tobytes()
        # limits between the rows' torques: some blocks hold, some do not, beyond 16 rows too
        robot.effort = np.median([np.abs(holding_torques(robot, load, q)) for q in Q], axis=0)
        test = PayloadTest(robot, load)
        for rows in (Q[:20], Q[20:], Q[:1], Q[:17]):
            assert test.all(rows) == all(holds_payload(robot, load, q) for q in rows)
        tau = robot.static_torques_many(Q[:20], load.force)
        assert tau.tobytes() == np.array([torques(q) for q in Q[:20]]).tobytes()


def _fresh_values(model: CollisionModel, q: np.ndarray) -> tuple[float, float]:
    """The closest obstacle and self values at q read through a new model's results."""
    other = CollisionModel(model.robot, model.obstacles)
    d_world, _, d_own, _ = other.clearances(q)
    return d_world, d_own


def test_clearances_read_the_results_of_the_last_call(library):
    """The model keeps its results' Python objects: each call's values are the current ones
    (equal to a new model's and to the data's results read anew), where no self pair is
    refined (the refinement's GJK warm-starts from its last call, so a repeat may differ in
    the last digits)."""
    rng = np.random.default_rng(11)
    refined = 0
    for problem in _problems(library, 6, 8):
        model, robot = problem.collisions, problem.robot
        for q in rng.uniform(robot.lower, robot.upper, size=(25, robot.nq)):
            d_world, i_world, d_own, i_own = model.clearances(q)
            if d_own <= REFINE:  # Coal's GJK on cylinders starts from its last guess
                refined += 1
                continue
            assert (d_world, d_own) == _fresh_values(model, q)
            values = model.distances(q)
            assert values[i_world] == d_world and values[i_own] == d_own
            assert values[: model.n_obstacle_pairs].min() == d_world
            assert values[model.n_obstacle_pairs :].min() == d_own
            results = model._world_data.distanceResults, model._own_data.distanceResults
            assert [r.min_distance for rs in results for r in rs] == list(values)
    assert refined < 100


def test_state_and_screen_count_as_before(library):
    """An edge's screen counts one evaluation per end state not seen and per sample up to
    the first contact, whatever computes them."""
    problem = _problems(library, 1, 21)[0]
    robot = problem.robot
    rng = np.random.default_rng(2)
    checker = EdgeChecker(problem)
    for _ in range(30):
        a, b = rng.uniform(robot.lower, robot.upper, size=(2, robot.nq))
        before = checker.evaluations
        ok = checker.screen_ok(a, b)
        spent = checker.evaluations - before
        plain = _plain_screen(problem, a, b)
        assert (ok, spent) == plain


def _plain_screen(problem: Problem, a: np.ndarray, b: np.ndarray) -> tuple[bool, int]:
    """The screen as first written: states, then every SCREEN-th sample one by one."""
    from synth.physics.path import cubic_blend
    from synth.planning.edges import EDGE_STEP, SCREEN

    robot, model, load = problem.robot, problem.collisions, problem.loads[0]
    spent = 0
    for q in (a, b):
        spent += 1
        if not robot.within_limits(q) or model.first_contact(q) is not None:
            return False, spent
        if not holds_payload(robot, load, q):
            return False, spent
    steps = max(2, int(np.ceil(float(np.abs(b - a).max()) / EDGE_STEP)))
    m = max(2, steps // SCREEN)
    s = cubic_blend(np.arange(1, m) / m)[:, None]
    for q in a * (1.0 - s) + b * s:
        spent += 1
        if model.first_contact(q) is not None:
            return False, spent
    return all(holds_payload(robot, load, q) for q in a * (1.0 - s) + b * s), spent


def test_a_planner_state_keys_as_its_configuration():
    from synth.planning.ompl import _key, _set, _values, load_ompl

    base, _, _ = load_ompl()
    rng = np.random.default_rng(4)
    for n in (1, 2, 5):
        state = base.RealVectorStateSpace(n).allocState()
        special = np.array([0.0, -0.0, 1e-300, -np.pi, 7.5])[:n]
        for q in [rng.normal(size=n), special]:
            for i, v in enumerate(q):
                state[i] = float(v)
            assert _key(n)(state) == _values(state, n).tobytes() == q.tobytes()
            assert np.array_equal(np.frombuffer(_key(n)(state)), q)
            other = _set(base.RealVectorStateSpace(n).allocState(), q)
            assert _key(n)(other) == q.tobytes()


def test_merge_keeps_what_the_pairwise_test_keeps():
    from synth.planning.goals import _merge

    rng = np.random.default_rng(9)
    for _ in range(20):
        first = list(rng.integers(0, 4, size=(int(rng.integers(0, 6)), 3)) * 1e-3)
        more = list(rng.integers(0, 4, size=(int(rng.integers(0, 30)), 3)) * 1e-3)
        plain = list(first)
        for q in more:  # as first written: each against every one kept so far
            if all(np.abs(k - q).max() > 1e-3 + 1e-12 for k in plain):
                plain.append(q)
        merged = _merge(first, more, 1e-3 + 1e-12)
        assert len(merged) == len(plain) and all(m is p for m, p in zip(merged, plain, strict=True))


def test_distinct_answers_as_the_test_on_every_row():
    from synth.physics.solutions import Distinct

    rng = np.random.default_rng(12)
    for nq in (1, 2, 3, 6):
        for separation in (1e-3, 0.25):
            # a coarse grid of steps of the separation, around 0 and far from it, and jitter
            # of a few ulps: many pairs at exactly the separation or just beyond it
            grid = rng.integers(-3, 4, size=(400, nq)) * separation + rng.choice([0.0, 5.0])
            jitter = rng.choice([0.0, 1e-15, -1e-15, 1e-9], size=grid.shape)
            # and sparse cells (a few rows compared), with neighbours one separation away
            base = rng.integers(-2, 3, size=(60, nq)) * 0.5
            base[:, 0] = np.arange(60) * 10 * separation
            step = rng.choice([-1.0, 0.0, 1.0], size=base.shape) * separation
            Q = np.vstack([grid, grid + jitter, rng.normal(size=(100, nq)), base, base + step])
            seen, rows = Distinct(nq, separation), []
            for q in Q:
                plain = not rows or np.min(np.max(np.abs(np.array(rows) - q), axis=1)) > separation
                assert seen.add(q) == plain
                if plain:
                    rows.append(q)
            assert 10 < len(rows) < len(Q)


def test_the_smallest_norm_is_the_root_of_the_smallest_sum_of_squares():
    rng = np.random.default_rng(6)
    for _ in range(200):
        C = rng.normal(size=(int(rng.integers(1, 40)), 6)) * rng.uniform(1e-3, 10)
        q = rng.normal(size=6)
        d = C - q
        assert float(np.min(np.linalg.norm(d, axis=1))) == float(
            np.sqrt(np.add.reduce(d * d, axis=1).min())
        )


def test_failure_kind_is_the_failure_s_kind(library):
    rng = np.random.default_rng(12)
    kinds = set()
    for problem in _problems(library, 8, 30):
        robot = problem.robot
        checker = EdgeChecker(problem)
        Q = rng.uniform(robot.lower, robot.upper, size=(120, robot.nq))
        Q[:5] += 0.1 + robot.upper - robot.lower  # outside the limits
        for q in Q:
            if not checker.state_ok(q):
                kind = checker.failure_kind(q)
                assert kind == checker.failure(q)[0] == checker.failure_kind(q)
                kinds.add(kind)
    assert {"overloaded", "outside the joint limits"} < kinds and any(" hits " in k for k in kinds)
