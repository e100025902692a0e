"""The obstacles stage's planner cascade: OMPL after the paper's planner, start and goal sets."""

from __future__ import annotations

import itertools
import re
import sys
from dataclasses import replace

import numpy as np
import pytest

from synth.exceptions import MissingDependencyError
from synth.funnel.obstacles import ObstaclesStage, verify_path
from synth.funnel.path import PathStage
from synth.funnel.stage import Candidate, Context
from synth.model.composition import parse_composition
from synth.model.task import Sphere, Task, Waypoint
from synth.physics.ik import verify
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import Load, check_path, holds_payload
from synth.planning.edges import EdgeChecker
from synth.planning.goals import WalkBudget, configuration_set, spread
from synth.planning.ompl import plan_between
from tests.utils import small_task, without_seconds

NAME = "B-J1-L3-J1-L3-J1-L1-EE1"
Q_START = np.array([-2.731, 2.105, -0.743, -1.096])
Q_GOAL = np.array([3.104, 1.767, -0.091, -0.486])


def _scene(library, obstacles, **planner) -> tuple[Robot, Task, Candidate]:
    """The composition between two of its IK solutions (base frame = world frame)."""
    composition = parse_composition(NAME, library)
    robot = Robot.from_composition(composition)
    task = small_task()
    task = replace(
        task,
        start=Waypoint(tuple(robot.tcp_position(Q_START))),
        goal=Waypoint(tuple(robot.tcp_position(Q_GOAL))),
        obstacles=tuple(obstacles),
        planner=replace(task.planner, **planner),
    )
    candidate = Candidate(composition, (Q_START,), (Q_GOAL,), JointPath.cubic(Q_START, Q_GOAL))
    return robot, task, candidate


def _post(robot: Robot) -> Sphere:
    """A post on the second link's middle halfway along the cubic path."""
    mid = JointPath.cubic(Q_START, Q_GOAL).at([0.5])[0]
    return Sphere(tuple(robot.link_segments(mid)[1].mean(axis=0)), 0.05, "post")


def _plan_from_sets(checker: EdgeChecker, rounds: int = 8):
    """RRTConnect (seeded, 20000 evaluations, ``rounds`` lazy rounds) between the scene's
    start and goal sets."""
    rng = np.random.default_rng(5)
    starts = configuration_set(checker, checker.problem.start, (Q_START,), rng).valid
    goals = configuration_set(checker, checker.problem.goal, (Q_GOAL,), rng).valid
    return plan_between(
        checker,
        list(starts),
        list(goals),
        planner="rrtconnect",
        budget=20000,
        seed=7,
        rounds=rounds,
    )


def _evaluate(task: Task, candidate: Candidate, planner: str = "cascade"):
    return ObstaclesStage(planner).evaluate([candidate], task, Context())[0]  # type: ignore[arg-type]


def test_cascade_solves_a_link_collision_the_proposed_planner_rejects(library):
    robot, _, _ = _scene(library, [])
    robot, task, candidate = _scene(library, [_post(robot)])
    proposed = _evaluate(task, candidate, "proposed")
    assert not proposed.passed and "only end-effector collisions" in proposed.reason
    assert "link 2" in proposed.reason
    verdict = _evaluate(task, candidate)
    assert verdict.passed, verdict.reason
    found = verdict.candidate.data["obstacles"]
    assert found["solved_by"] == "rrtconnect"
    assert [s["planner"] for s in found["steps"]] == ["proposed", "rrtconnect"]
    assert not found["steps"][0]["ok"] and found["steps"][1]["ok"]
    path = verdict.candidate.path
    assert not np.array_equal(path.waypoints, [Q_START, Q_GOAL])  # not the blocked cubic
    for q, p in ((path.waypoints[0], task.start), (path.waypoints[-1], task.goal)):
        assert np.linalg.norm(robot.tcp_position(q) - np.array(p.position)) <= 1e-4
    collisions = Problem.of(robot, task).collisions
    assert not collisions.check_path(JointPath.cubic(Q_START, Q_GOAL), task.dt).free
    # certified: the fine re-check (raises on a violation) and the model at 50x the samples
    assert (
        verify_path(Problem.of(robot, task).with_collisions(collisions), path)["min_clearance"] > 0
    )
    _, Q = path.sample(task.dt / 50)
    assert collisions.closest_along(Q).min() > 0


def test_goal_set_replaces_kept_solutions_that_all_collide(library):
    robot, _, _ = _scene(library, [])
    link = robot.link_segments(Q_GOAL)[2].mean(axis=0)  # the kept goal solution's last link
    robot, task, candidate = _scene(library, [Sphere(tuple(link), 0.05, "block")])
    collisions = Problem.of(robot, task).collisions
    assert collisions.first_contact(Q_GOAL) is not None  # the only kept goal solution collides
    verdict = _evaluate(task, candidate)
    assert verdict.passed, verdict.reason
    found = verdict.candidate.data["obstacles"]
    assert "every goal configuration collides" in found["steps"][0]["reason"]
    tried, valid = found["goals"]
    assert 0 < valid < tried
    end = verdict.candidate.path.waypoints[-1]
    assert np.max(np.abs(end - Q_GOAL)) > 1e-3 and collisions.first_contact(end) is None
    goal = np.array(task.goal.position)
    assert np.linalg.norm(robot.tcp_position(end) - goal) <= 1e-4


def test_a_walled_in_goal_is_rejected_with_the_tried_sets(library):
    robot, _, _ = _scene(library, [])
    goal = robot.tcp_position(Q_GOAL)
    gap = 0.12  # the end effector fits between the walls, its link does not pass them
    walls = [
        Sphere(tuple(goal + (0.2 + gap) * d), 0.2, f"wall{i}")
        for i, d in enumerate(np.vstack([np.eye(3), -np.eye(3)]))
    ]
    robot, task, candidate = _scene(library, walls)
    verdict = _evaluate(task, candidate)
    assert not verdict.passed
    assert verdict.reason.startswith("obstacles: proposed: ")
    assert "every goal configuration fails: 0 of " in verdict.reason
    assert "goal configurations valid (from 1 kept solutions" in verdict.reason
    assert "hits wall" in verdict.reason


def test_a_spent_budget_names_the_sets(library):
    robot, _, _ = _scene(library, [])
    robot, task, candidate = _scene(library, [_post(robot)], budget=5, cascade=("rrtconnect",))
    verdict = _evaluate(task, candidate)
    assert not verdict.passed
    assert "OMPL RRTConnect found no path within 5 evaluations" in verdict.reason
    for label in ("start", "goal"):
        assert re.search(
            rf"\d+ of \d+ {label} configurations valid(, 32 of them spread for the planner)? "
            r"\(from 1 kept solutions",
            verdict.reason,
        ), verdict.reason


def test_cascade_is_deterministic(library):
    robot, _, _ = _scene(library, [])
    robot, task, candidate = _scene(library, [_post(robot)], cascade=("rrtconnect",))
    a, b = _evaluate(task, candidate), _evaluate(task, candidate)
    assert a.passed and b.passed
    assert without_seconds(a.candidate.data) == without_seconds(b.candidate.data)
    other = replace(task, seed=task.seed + 1)
    c = _evaluate(other, candidate)
    assert c.candidate.path.waypoints.tolist() != a.candidate.path.waypoints.tolist()


def test_missing_ompl_is_one_line_naming_what_to_install(library, monkeypatch):
    robot, _, _ = _scene(library, [])
    _, task, candidate = _scene(library, [_post(robot)])
    for name in ("ompl", "ompl.base", "ompl.geometric", "ompl.util"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingDependencyError) as error:
        _evaluate(task, candidate)
    message = str(error.value)
    assert "\n" not in message and "pip install 'ompl>=2.0'" in message
    assert _evaluate(task, candidate, "proposed").passed is False  # no OMPL needed


def test_path_stage_searches_more_solutions_when_every_kept_pair_fails(library):
    """A force along y that both kept solutions hold but the cubic between them does not (its
    peak load is 3.3 times its ends'): the stage finds other start and goal solutions."""
    robot, task, candidate = _scene(library, [])
    task = replace(task, force=(0.0, 64.0, 0.0))
    kept = check_path(robot, Load.of(task), JointPath.cubic(Q_START, Q_GOAL), task.dt)
    assert not kept[0] and "needs" in kept[1]
    assert holds_payload(robot, Load.of(task), Q_START) and holds_payload(
        robot, Load.of(task), Q_GOAL
    )
    verdict = PathStage().evaluate([candidate], task, Context())[0]
    assert verdict.passed, verdict.reason
    found = verdict.candidate
    assert len(found.q_start) > 1 and len(found.q_goal) > 1
    assert found.data["path_searched"] == [len(found.q_start) - 1, len(found.q_goal) - 1]
    for q, p in ((found.path.waypoints[0], task.start), (found.path.waypoints[-1], task.goal)):
        assert np.linalg.norm(robot.tcp_position(q) - np.array(p.position)) <= 1e-4
        assert holds_payload(robot, Load.of(task), q)
    assert check_path(robot, Load.of(task), found.path, task.dt / 10)[0]


def test_bitstar_can_follow_in_the_cascade(library):
    robot, _, _ = _scene(library, [])
    robot, task, candidate = _scene(library, [_post(robot)], cascade=("proposed", "bitstar"))
    verdict = _evaluate(task, candidate)
    assert verdict.passed, verdict.reason
    found = verdict.candidate.data["obstacles"]
    assert found["solved_by"] == "bitstar" and found["order"] == ["proposed", "bitstar"]
    collisions = Problem.of(robot, task).collisions
    assert (
        verify_path(Problem.of(robot, task).with_collisions(collisions), verdict.candidate.path)[
            "min_clearance"
        ]
        > 0
    )


def test_spread_covers_every_cluster():
    """Farthest-point selection: two far clusters both get picks, the closest first-found
    configurations do not crowd them out, and the order is kept."""
    rng = np.random.default_rng(3)
    near = [np.array([0.0, 0.0]) + 0.01 * rng.standard_normal(2) for _ in range(20)]
    far = [np.array([3.0, 0.0]) + 0.01 * rng.standard_normal(2) for _ in range(5)]
    chosen = spread(near + far, 4)
    assert len(chosen) == 4
    assert sum(q[0] > 1.5 for q in chosen) >= 1 and sum(q[0] < 1.5 for q in chosen) >= 1
    index = [
        next(i for i, q in enumerate(near + far) if q is c or np.array_equal(q, c)) for c in chosen
    ]
    assert index == sorted(index) and index[0] == 0
    assert len(spread(near[:3], 4)) == 3


def test_lazy_planning_replans_around_an_edge_the_certificate_rejects(library):
    """The planner plans on screened edges; an edge of its path that fails certification is
    marked invalid and the next round goes around it; every edge of the result is certified."""
    robot, _, _ = _scene(library, [])
    robot, task, _ = _scene(library, [_post(robot)])
    collisions = Problem.of(robot, task).collisions

    class Refusing(EdgeChecker):
        """Refuses (as if uncertified) the first edge ever certified."""

        refused: tuple[bytes, bytes] | None = None

        def _check(self, segment: JointPath) -> bool:
            a, b = segment.waypoints
            if self.refused is None:
                self.refused = (a.tobytes(), b.tobytes())
                return False
            return super()._check(segment)

    checker = Refusing(Problem.of(robot, task).with_collisions(collisions))
    plan = _plan_from_sets(checker)
    assert plan.result.ok and plan.rounds >= 2
    capped = _plan_from_sets(Refusing(Problem.of(robot, task).with_collisions(collisions)), 1)
    assert not capped.result.ok and capped.rounds == 1  # planner.rounds = 1: no second round
    assert capped.result.reason.startswith("no path in 1 lazy rounds (")
    waypoints = plan.result.path.waypoints
    fresh = EdgeChecker(Problem.of(robot, task).with_collisions(collisions))
    assert all(fresh.edge_ok(a, b) for a, b in itertools.pairwise(waypoints))
    assert checker.refused is not None
    edges = {(a.tobytes(), b.tobytes()) for a, b in itertools.pairwise(waypoints)}
    assert checker.refused not in edges


def test_goal_distances_kept_between_rounds_change_no_plan(library, monkeypatch):
    """The goal set's distances kept from one lazy round to the next: the same plan as
    with the distances computed afresh in each round."""
    from synth.planning import ompl

    robot, _, _ = _scene(library, [])
    robot, task, _ = _scene(library, [_post(robot)])
    collisions = Problem.of(robot, task).collisions

    class Refusing(EdgeChecker):
        """Refuses (as if uncertified) the first two edges ever certified."""

        refused = 0

        def _check(self, segment: JointPath) -> bool:
            self.refused += 1
            return self.refused > 2 and super()._check(segment)

    def plan() -> tuple[bytes, int, int]:
        out = _plan_from_sets(Refusing(Problem.of(robot, task).with_collisions(collisions)))
        assert out.result.ok and out.result.path is not None
        return out.result.path.waypoints.tobytes(), out.planning, out.rounds

    kept = plan()
    solve = ompl._solve
    monkeypatch.setattr(ompl, "_solve", lambda *a: solve(*a[:6]))  # distances afresh
    assert plan() == kept and kept[2] >= 2


def test_screen_checks_the_end_states(library):
    """RRTConnect's start tree leaves the validity of its new state to the motion check: an
    edge to a colliding state fails the screen on that state, before its samples."""
    robot, task, _ = _scene(library, [])
    link = robot.link_segments(Q_GOAL)[2].mean(axis=0)
    assert EdgeChecker(Problem.of(robot, task)).screen_ok(Q_START, Q_GOAL)
    robot, task, _ = _scene(library, [Sphere(tuple(link), 0.05, "block")])
    checker = EdgeChecker(Problem.of(robot, task))
    assert checker.state_ok(Q_START) and checker.evaluations == 1
    assert not checker.screen_ok(Q_START, Q_GOAL)
    assert checker.evaluations == 2  # the end state, no sample of the edge
    assert checker.edge_failures == {"link hits block": 1}
    assert not checker.edge_ok(Q_GOAL, Q_START)  # the cache, either direction


def test_walks_from_the_least_violating_find_rare_valid_starts(library, monkeypatch):
    """The paper's task, a composition whose start configurations are rare (the previous
    version's one miss: most of its start solutions hit O1 or are overloaded): the searches of
    the solution set from random seeds find none here, the walks from the least violating
    solutions find several, each valid and on the target."""
    name = "B-J1-L3-J1-L1-J1-L3-J1-L1-J1-L1-EE2"
    task = Task.default()
    problem = Problem.of(Robot.from_composition(parse_composition(name, library)), task)

    def start_set(budget: WalkBudget):
        monkeypatch.setattr("synth.planning.goals.WALKS", budget)
        checker = EdgeChecker(problem)
        rng = np.random.default_rng(0)
        return checker, configuration_set(checker, problem.start, (), rng)

    _, plain = start_set(WalkBudget(rounds=0))
    assert plain.pool == 0 and plain.walks == 0
    checker, walked = start_set(WalkBudget())
    assert walked.walks > 0 and walked.pool >= 8
    for q in walked.valid:
        assert checker.state_ok(q) and checker.violation(q) == 0.0
        assert verify(problem.robot, problem.start.target, q, problem.start.settings)[0]
    assert f"{walked.walks} walks from the least violating" in walked.describe()
