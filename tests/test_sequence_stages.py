"""Goal sequences through the stages: which goal fails, a payload placed on the way, the older
form's verdicts, per-segment reasons."""

from __future__ import annotations

import copy
from dataclasses import asdict, replace

import numpy as np

from synth.funnel import Candidate, Context, KinematicsStage, PathStage, StaticStage
from synth.funnel.obstacles import ObstaclesStage
from synth.io.recheck import recheck_path
from synth.io.results import to_json
from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.shapes import Sphere
from synth.model.task import Task, Waypoint
from synth.physics.collision import CollisionModel, Obstacle
from synth.physics.path import JointPath
from synth.physics.problem import Problem

ARM = "B-J1-L2-J2-L1-J1-L3-J1-L1-EE2"  # a paper-task survivor
STRONG = "B-J1-L3-J1-L1-J1-L1-J2-L2-EE2"
FAR = (2.2447183746888264, -0.19977430345451985, 1.2886442265414573)
UNREACHED = (0.5769255574062693, -0.5816122286905827, 2.4860496789460553)


def _three(third: tuple[float, float, float], **changes) -> Task:
    """The paper's start and goal, then a third goal."""
    paper = Task.default()
    return replace(paper, via=(paper.goal,), goal=Waypoint(third), sequence=True, **changes)


def _through(stages, candidate, task):
    context = Context()
    verdict = None
    for stage in stages:
        (verdict,) = stage.evaluate([candidate], task, context)
        if not verdict.passed:
            return verdict
        candidate = verdict.candidate
    return verdict


def test_kinematics_fails_only_the_third_goal_and_names_it(library):
    arm = Candidate(Enumeration(library).parse(ARM))
    assert KinematicsStage().evaluate([arm], Task.default(), Context())[0].passed
    verdict = KinematicsStage().evaluate([arm], _three(UNREACHED), Context())[0]
    assert not verdict.passed
    assert verdict.reason.startswith("kinematics: no IK solution at goal 3 within the joint limits")
    best = float(verdict.reason.split("seeds ends ")[1].split(" m")[0])
    assert best > 0.01  # the best seed's error, far above the tolerance
    assert "goal 2 is reached by" in verdict.reason


def test_a_load_placed_at_goal_two_is_not_held_at_goal_three(library):
    """59.5 N picked at goal 1: the arm holds it at goals 1 and 2 but not at the far goal 3; it
    passes only when the payload is placed at goal 2."""
    strong = Candidate(Enumeration(library).parse(STRONG))
    paper = Task.default()
    pick = ((0.0, 0.0, -59.5), (0.0, 0.0, 0.0))
    carried = _three(FAR, force=(0.0, 0.0, 0.0), start=replace(paper.start, pick=pick))
    placed = replace(carried, via=(replace(paper.goal, place=True),))
    stages = [KinematicsStage(), StaticStage()]
    assert _through(stages, strong, placed).passed
    rejected = _through(stages, strong, carried)
    assert not rejected.passed and rejected.reason.startswith("static: ")
    # the search or, before it, the joint-pair floor names goal 3
    assert "at goal 3 that holds the payload" in rejected.reason or (
        "at goal 3 can hold the payload" in rejected.reason
    )
    problem = Problem.of(Context().robot(strong.composition), placed)
    # goal 2 holds the load before the place (55 N) and after it (none)
    assert [load.force[2] for load in problem.goal_loads(1)] == [-59.5, 0.0]
    assert [load.force[2] for load in problem.loads] == [-59.5, 0.0]


def test_the_path_runs_through_every_goal_with_a_break_at_each(library):
    arm = Candidate(Enumeration(library).parse(ARM))
    task = _three(FAR)
    verdict = _through([KinematicsStage(), StaticStage(), PathStage()], arm, task)
    assert verdict.passed, verdict.reason
    path = verdict.candidate.path
    assert len(path.waypoints) == 3
    context = Context()
    robot = context.robot(arm.composition)
    for q, w in zip(path.waypoints, task.waypoints, strict=True):
        assert np.linalg.norm(robot.tcp_position(q) - np.array(w.position)) <= 1e-4


def test_obstacles_reason_names_the_segment_and_another_end_gets_past(library):
    """A ball on the second segment's way: without re-plans (``backtrack = 0``) the first
    segment is planned, the second fails, and the reason says which segment; with them the
    first segment is planned again to another end, from which the second gets past the ball."""
    arm = Candidate(Enumeration(library).parse(ARM))
    task = _three(FAR)
    first = _through([KinematicsStage(), StaticStage(), PathStage()], arm, task)
    assert first.passed
    q = first.candidate.path.waypoints
    robot = Context().robot(arm.composition)
    segment1 = JointPath.cubic(q[0], q[1])

    def clear_of_segment_1(point) -> bool:
        ball = CollisionModel(robot, [Obstacle(np.asarray(point), 0.08, "post")])
        return ball.check_path(segment1, task.dt).free

    middle = next(  # a link's middle on segment 2 that segment 1 passes clear of
        p
        for t in (0.5, 0.4, 0.6, 0.3, 0.7)
        for p in (seg.mean(axis=0) for seg in robot.link_segments(q[1] + t * (q[2] - q[1])))
        if clear_of_segment_1(p)
    )
    blocked = replace(
        task,
        obstacles=(Sphere(tuple(middle), 0.08, "post"),),
        planner=replace(task.planner, method="proposed", backtrack=0),
    )
    stages = [KinematicsStage(), StaticStage(), PathStage(), ObstaclesStage("proposed")]
    verdict = _through(stages, arm, blocked)
    assert not verdict.passed
    assert verdict.reason.startswith("obstacles: segment 2 (goal 2 -> goal 3): "), verdict.reason
    retried = replace(blocked, planner=replace(blocked.planner, backtrack=2))
    passed = _through(stages, arm, retried)
    assert passed.passed, passed.reason
    entry = passed.candidate.data["obstacles"]
    segments = [s["segment"] for s in entry["steps"]]
    assert len(segments) in (4, 6) and segments == [1, 2] * (len(segments) // 2)
    middle_q = passed.candidate.path.waypoints[entry["goal_waypoints"][1]]
    assert not np.allclose(middle_q, q[1])  # segment 2 starts from another end
    assert np.linalg.norm(robot.tcp_position(middle_q) - np.array(task.via[0].position)) <= 1e-4


def test_a_pick_place_survivor_passes_the_recheck_at_every_goal_and_segment(library):
    """The pick-place task's first-ranked survivor through every stage; the independent
    re-check verifies each goal (the oriented place too) and each segment's load, and fails
    a moved goal or a heavier pick."""
    task = Task.built_in("pick-place")
    composition = Enumeration(library).parse("B-J2-L1-J1-L1-J1-L1-J1-L1-J1-L1-EE1")
    stages = [KinematicsStage(), StaticStage(), PathStage(), ObstaclesStage("cascade")]
    verdict = _through(stages, Candidate(composition), task)
    assert verdict.passed, verdict.reason
    stops = verdict.candidate.data["obstacles"]["goal_waypoints"]
    waypoints = verdict.candidate.path.waypoints
    assert len(stops) == 3 and stops[0] == 0 and stops[-1] == len(waypoints) - 1
    written = to_json(asdict(task))
    urdf, kinds = assemble_urdf(composition), [m.kind for m in composition.modules]
    dt = task.dt / task.planner.check_factor

    def recheck(task_json):
        return recheck_path(urdf, kinds, waypoints, task_json, dt, composition.name, "path", stops)

    report = recheck(written)
    assert report.ok, report.problems
    assert report.peak_torque_ratio > 0.1  # the picked payload is carried on segment 1
    moved = copy.deepcopy(written)
    moved["via"][0]["position"][2] += 0.005
    assert any("misses goal 2" in p for p in recheck(moved).problems)
    heavy = copy.deepcopy(written)
    heavy["start"]["pick"][0][2] *= 20
    assert any("times its effort limit" in p for p in recheck(heavy).problems)
    second = copy.deepcopy(written)  # segment 1 as it was, segment 2 carrying 600 N
    second["via"][0].update(place=False, pick=[[0.0, 0.0, -600.0], [0.0, 0.0, 0.0]])
    assert any("times its effort limit" in p for p in recheck(second).problems)


def test_the_older_form_and_its_goals_rewrite_give_the_same_verdicts(library):
    """The paper's task as [start]/[goal] and as two [[goals]]: the same verdict and reason at
    every stage, for a survivor and for compositions rejected at each stage."""
    from synth.model.task import default_task_text
    from tests.test_sequence_task import _rewrite

    old, new = Task.default(), Task.from_toml(_rewrite(default_task_text()))
    assert new.sequence
    names = [ARM, "B-J1-L1-EE1", "B-J1-L2-J1-L2-EE1", "B-J1-L1-J1-L1-J1-L1-EE2"]
    stages = [KinematicsStage(), StaticStage(), PathStage()]
    for name in names:
        candidate = Candidate(Enumeration(library).parse(name))
        a, b = _through(stages, candidate, old), _through(stages, candidate, new)
        assert (a.passed, a.reason) == (b.passed, b.reason)
        if a.passed:
            assert np.array_equal(a.candidate.path.waypoints, b.candidate.path.waypoints)


class _BlockedFrom(ObstaclesStage):
    """The stage with segment 2 refused from the first end that segment 1 reached (as if an
    obstacle closed every way on from there), to exercise the re-plan of segment 1."""

    def __init__(self) -> None:
        super().__init__("proposed")
        self.first_end: np.ndarray | None = None
        self.starts: list[np.ndarray] = []

    def _plan(self, candidate, problem, leg, sets=None):
        if leg.segment == 1:
            start = candidate.q_start[0]
            self.starts.append(start)
            if self.first_end is None:
                self.first_end = start
            if np.array_equal(start, self.first_end):
                return None, [
                    {"planner": "proposed", "ok": False, "reason": "blocked", "segment": 2}
                ]
        return super()._plan(candidate, problem, leg, sets)


def test_a_segment_that_fails_from_one_end_is_planned_from_another(library):
    arm = Candidate(Enumeration(library).parse(ARM))
    free = replace(Task.default().planner, method="proposed")
    task = _three(FAR, planner=free, obstacles=())
    before = _through([KinematicsStage(), StaticStage(), PathStage()], arm, task)
    assert before.passed and len(before.candidate.solutions[1]) >= 2
    stage = _BlockedFrom()
    (verdict,) = stage.evaluate([before.candidate], task, Context())
    assert verdict.passed, verdict.reason
    assert len(stage.starts) == 2 and not np.array_equal(stage.starts[0], stage.starts[1])
    stops = verdict.candidate.data["obstacles"]["goal_waypoints"]
    middle = verdict.candidate.path.waypoints[stops[1]]
    assert np.array_equal(middle, stage.starts[1])  # the path goes on from the second end
    segments = [s.get("segment") for s in verdict.candidate.data["obstacles"]["steps"]]
    assert segments == [1, 2, 1, 2]

    no_retry = replace(task, planner=replace(task.planner, backtrack=0))
    stage = _BlockedFrom()
    (rejected,) = stage.evaluate([before.candidate], no_retry, Context())
    assert not rejected.passed and len(stage.starts) == 1
    assert rejected.reason.startswith("obstacles: segment 2 (goal 2 -> goal 3): blocked")


def test_a_sequence_blocked_from_every_end_says_how_many_were_tried(library):
    arm = Candidate(Enumeration(library).parse(ARM))
    free = replace(Task.default().planner, method="proposed")
    task = _three(FAR, planner=free, obstacles=())
    before = _through([KinematicsStage(), StaticStage(), PathStage()], arm, task)

    class Everywhere(_BlockedFrom):
        def _plan(self, candidate, problem, leg, sets=None):
            if leg.segment == 1:
                self.starts.append(candidate.q_start[0])
                return None, [
                    {"planner": "proposed", "ok": False, "reason": "blocked", "segment": 2}
                ]
            return ObstaclesStage._plan(self, candidate, problem, leg, sets)

    stage = Everywhere()
    (rejected,) = stage.evaluate([before.candidate], task, Context())
    assert not rejected.passed
    tried = len(stage.starts)
    assert tried == 1 + task.planner.backtrack  # distinct ends, one plan of segment 2 each
    assert len({s.tobytes() for s in stage.starts}) == tried
    assert f"(from {tried} ends of segment 1)" in rejected.reason, rejected.reason
