"""Solution sets: every solution verified (Pinocchio and yourdfpy), distinct, seeded; walks
along the self-motion manifold find more than the kinematics stage keeps."""

from __future__ import annotations

import numpy as np

from synth.model.composition import parse_composition
from synth.model.targets import IKSettings, Target
from synth.model.task import Task
from synth.physics.ik import seed_rng
from synth.physics.robot import Robot
from synth.physics.solutions import (
    Distinct,
    SearchItem,
    sample_solutions,
    search_solutions,
    search_solutions_many,
)
from synth.physics.torques import Load, holds_payload
from tests.utils import random_compositions, yourdfpy_tcp

REDUNDANT = "B-J1-L1-J1-L1-J1-L3-J1-L1-J1-L3-EE1"  # 6 joints, position targets: 3 redundant


def _paper_goal(library):
    task = Task.default()
    robot = Robot.from_composition(parse_composition(REDUNDANT, library))
    return task, robot, task.target(task.goal), task.ik_settings(task.goal)


def test_every_solution_reaches_the_target_within_limits_and_is_distinct(library):
    task, robot, target, settings = _paper_goal(library)
    solutions = sample_solutions(robot, target, settings, seed_rng(task.seed, REDUNDANT), 40)
    assert len(solutions) == 40
    names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
    for i, q in enumerate(solutions):
        assert robot.within_limits(q)
        assert np.linalg.norm(robot.tcp_position(q) - target.position) <= settings.tolerance
        for other in solutions[:i]:
            assert np.max(np.abs(q - other)) > 1e-3
    for q in solutions[::8]:  # a second URDF consumer on a sample
        T = yourdfpy_tcp(robot.urdf, names, q)
        assert np.linalg.norm(T[:3, 3] - target.position) <= settings.tolerance


def test_walks_find_more_than_the_seeds_and_the_kinematics_stage(library):
    task, robot, target, settings = _paper_goal(library)
    rng = seed_rng(task.seed, REDUNDANT)
    seeds_only = search_solutions(robot, target, settings, rng, 1000, seeds=6, rounds=0)
    rng = seed_rng(task.seed, REDUNDANT)
    walked = search_solutions(robot, target, settings, rng, 1000, seeds=6, rounds=3)
    assert len(seeds_only.accepted) <= 6
    assert len(walked.accepted) > max(task.ik.max_solutions, 3 * len(seeds_only.accepted))
    # the walks spread: solutions far apart in joint space, not a cluster around the seeds
    Q = np.array(walked.accepted)
    assert np.ptp(Q, axis=0).max() > 1.0


def test_the_predicate_filters_and_the_search_is_deterministic(library):
    task, robot, target, settings = _paper_goal(library)

    def accept(q: np.ndarray) -> bool:
        return holds_payload(robot, Load.of(task), q)

    first = search_solutions(
        robot, target, settings, seed_rng(task.seed, REDUNDANT), 5, accept=accept
    )
    again = search_solutions(
        robot, target, settings, seed_rng(task.seed, REDUNDANT), 5, accept=accept
    )
    assert len(first.accepted) == 5 and first.rejected  # the kept 8 are all overloaded here
    assert all(holds_payload(robot, Load.of(task), q) for q in first.accepted)
    assert not any(holds_payload(robot, Load.of(task), q) for q in first.rejected)
    assert first.tried == again.tried
    assert all(np.array_equal(a, b) for a, b in zip(first.verified, again.verified, strict=True))


def test_orientation_targets_are_polished_to_both_tolerances(library):
    robot = Robot.from_composition(
        parse_composition("B-J1-L1-J1-L1-J1-L3-J1-L1-J1-L3-EE1", library)
    )
    rng = np.random.default_rng(4)
    pose = robot.tcp_pose(rng.uniform(robot.lower, robot.upper))
    target = Target(pose[:3, 3], pose[:3, :3])
    settings = IKSettings()
    solutions = sample_solutions(robot, target, settings, rng, 4, seeds=16, rounds=1)
    assert solutions
    for q in solutions:
        T = robot.tcp_pose(q)
        assert np.linalg.norm(T[:3, 3] - target.position) <= settings.tolerance
        angle = np.arccos(np.clip((np.trace(T[:3, :3].T @ target.rotation) - 1) / 2, -1, 1))
        assert angle <= settings.orientation_tolerance


def test_an_unreachable_target_gives_none_and_the_best_error(library):
    robot = Robot.from_composition(parse_composition("B-J2-L2-EE2", library))
    top = robot.tcp_position(robot.upper)
    found = search_solutions(
        robot, Target(top + np.array([0.0, 0.0, 0.05])), IKSettings(), np.random.default_rng(0), 3
    )
    assert not found.verified
    assert abs(found.best_error - 0.05) < 1e-3


def test_solution_pairs_are_sorted_as_by_their_inf_norm_distance():
    """The vectorised order equals Python's stable sort of the product by the inf-norm (ties,
    from rounded configurations, keep the product's order)."""
    import itertools

    from synth.physics.solutions import solution_pairs

    rng = np.random.default_rng(41)
    for _ in range(100):
        n = int(rng.integers(2, 8))
        a = tuple(rng.uniform(-1, 1, (int(rng.integers(1, 9)), n)).round(int(rng.integers(0, 2))))
        b = tuple(rng.uniform(-1, 1, (int(rng.integers(1, 9)), n)).round(1))
        expected = sorted(itertools.product(a, b), key=lambda p: float(np.max(np.abs(p[1] - p[0]))))
        got = solution_pairs(a, b)
        assert len(got) == len(expected)
        assert all(x[0] is y[0] and x[1] is y[1] for x, y in zip(got, expected, strict=True))
    assert solution_pairs((), (np.zeros(3),)) == []


def _distinct_by_rows(seen: list[np.ndarray], q: np.ndarray, separation: float) -> bool:
    """Whether q differs from every row seen by more than ``separation`` in some joint."""
    return not seen or bool(np.abs(np.array(seen) - q).max(axis=1).min() > separation)


def test_distinct_rows_are_those_added_one_by_one_and_the_test_records_nothing():
    rng = np.random.default_rng(5)
    separation = 1e-3
    for trial in range(40):
        # clusters (the many near each other take numpy's branch) and lone points
        centres = rng.uniform(-3.0, 3.0, size=(3, 6))
        near = centres[rng.integers(0, 3, 60)] + rng.uniform(-2e-3, 2e-3, size=(60, 6))
        Q = np.concatenate([near, rng.uniform(-3.0, 3.0, size=(20, 6))])[rng.permutation(80)]
        known, rows = Q[: trial % 5 * 4], Q[trial % 5 * 4 :]
        one, batch = Distinct(6, separation), Distinct(6, separation)
        seen = list(known)
        for q in known:
            one.put(q)
            batch.put(q)
        expected = []
        for k, q in enumerate(rows):
            assert one.seen(q) == (not _distinct_by_rows(seen, q, separation))
            if one.add(q):
                expected.append(k)
                seen.append(q)
        assert batch.add_rows(rows) == expected
        assert not one.add_rows(rows)  # all of them are seen now


def test_searches_in_lockstep_find_what_each_finds_alone(library):
    """Several compositions' searches batched round by round (different chains and joint
    counts, starts, predicates, a target some cannot reach) give each search's own result,
    bit for bit."""
    task = Task.default()
    target, settings = task.target(task.goal), task.ik_settings(task.goal)
    compositions = [parse_composition(REDUNDANT, library)]
    compositions += random_compositions(library, 7, seed=3, min_dof=4, max_dof=7)
    robots = [Robot.from_composition(c) for c in compositions]
    assert len({r.nq for r in robots}) > 1

    def item(k: int, robot: Robot) -> SearchItem:
        starts = tuple(
            np.random.default_rng(k).uniform(robot.lower, robot.upper, (k % 3, robot.nq))
        )
        accept = (lambda q: holds_payload(robot, Load.of(task), q)) if k % 2 else None
        return SearchItem(robot, seed_rng(task.seed, f"{k}"), 3 + k, starts, accept)

    together = search_solutions_many(
        [item(k, r) for k, r in enumerate(robots)], target, settings, seeds=8, rounds=2
    )
    for k, (robot, found) in enumerate(zip(robots, together, strict=True)):
        it = item(k, robot)
        alone = search_solutions(
            robot,
            target,
            settings,
            it.rng,
            it.count,
            starts=it.starts,
            accept=it.accept,
            seeds=8,
            rounds=2,
        )
        assert (found.tried, found.best_error) == (alone.tried, alone.best_error)
        for a, b in ((found.accepted, alone.accepted), (found.rejected, alone.rejected)):
            assert len(a) == len(b)
            assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert any(f.accepted for f in together) and any(not f.verified for f in together)
