"""Stage 5, obstacles: a collision-free path from a cascade of planners, or with TS-RRT.

The cascade (``planner.cascade``) runs the paper's avoidance planner first (fast, smooth
paths); the compositions it cannot solve go to OMPL's sampling planners in joint space
(:mod:`synth.planning.ompl`), which connect any valid start configuration to any valid goal
configuration of sets that hold the kept IK solutions and ``goal_samples`` more per target
(:mod:`synth.planning.goals`). A composition passes when one planner solves it; its record
lists every planner's step (success, reason, evaluations, time), and its reason, when none
does, names each planner's failure and how many start and goal configurations were tried.

Every path a planner returns is re-checked independently of the planner: sampled at
``dt / check_factor`` (and at its via points), with the collision model's distances (the
URDF's own cylinders and the TCP sphere), the joint limits and the static torques (from the
batched chain kinematics, not the planner's Pinocchio ones).
The planners certify their paths between samples, so a violation here is a bug and raises
:class:`~synth.exceptions.VerificationError`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from synth.exceptions import VerificationError
from synth.funnel.stage import Candidate, Context, PerCandidateStage, Verdict
from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import seed_rng
from synth.physics.path import JointPath, sample_times
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.solutions import solution_pairs
from synth.physics.torques import LIMIT_RTOL, Load, holding_torques, torque_ratio
from synth.planning.avoidance import PlanResult, plan_avoiding
from synth.planning.edges import EdgeChecker
from synth.planning.goals import ConfigurationSet, configuration_set, fixed_set
from synth.planning.ompl import LABELS, load_ompl, plan_between
from synth.planning.rrt import ts_rrt
from synth.planning.separation import separation

PlannerName = Literal["proposed", "rrt", "cascade"]


def path_metrics(trace: np.ndarray) -> dict[str, float]:
    """Length [m] of a TCP trace and its total turning angle [rad] (smaller is smoother)."""
    steps = np.diff(trace, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    moving = steps[lengths > 1e-9] / lengths[lengths > 1e-9, None]
    cosines = np.clip(np.sum(moving[1:] * moving[:-1], axis=1), -1.0, 1.0)
    return {"path_length": float(lengths.sum()), "turning": float(np.arccos(cosines).sum())}


def fine_torques(robot: Robot, load: Load, Q: np.ndarray) -> np.ndarray:
    """Holding torques at configurations Q (m, nq) [N m | N]. The payload's come from the
    batched chain kinematics (a second implementation beside the Pinocchio one the stages
    use); the modules' weight, when asked for, from Pinocchio."""
    force, moment, gravity = load.force, load.moment, load.gravity
    if gravity is not None or robot.composition is None:
        return np.array([holding_torques(robot, load, q) for q in Q]).reshape(Q.shape)
    batch = ChainBatch.stack([ChainSpec.from_composition(robot.composition)])
    p_tcp, origins, axes = batch.forward(Q.T)
    J = batch.jacobian(p_tcp, origins, axes)  # (nq, 3, m)
    angular = np.where(robot.prismatic[:, None, None], 0.0, axes)
    return -(np.einsum("jim,i->mj", J, force) + np.einsum("jim,i->mj", angular, moment))


def verify_path(problem: Problem, path: JointPath, segment: int = 0) -> dict[str, Any]:
    """The fine re-check of a path under a segment's load; raises VerificationError on any
    violation."""
    robot, collisions = problem.robot, problem.collisions
    dt = problem.dt / problem.planner.check_factor
    times = np.union1d(sample_times(dt), path.breaks)
    Q = path.at(times)
    failure = ""
    if np.any(robot.lower - 1e-9 > Q) or np.any(robot.upper + 1e-9 < Q):
        failure = "a joint leaves its limits"
    tau = fine_torques(robot, problem.loads[segment], Q)
    peak_torque = float(np.max(torque_ratio(tau, robot.effort)))
    if peak_torque > 1.0 + LIMIT_RTOL:
        failure = failure or f"a joint needs {peak_torque:.6f} times its torque limit"
    clearance = collisions.closest_along(Q)
    lowest = float(clearance.min())
    if lowest <= 0.0:
        k = int(np.argmin(clearance))
        contact = collisions.first_contact(Q[k])
        assert contact is not None
        failure = failure or f"{contact.describe()} at t = {times[k]:.5f}"
    if failure:
        raise VerificationError(
            f"{problem.name}: the fine re-check of a planned path failed ({failure}); "
            "the planner certified this path, so this is a bug in synth"
        )
    return {
        "samples": len(times),
        "dt": dt,
        "min_clearance": lowest,
        "peak_torque_ratio": peak_torque,
    }


@dataclass(frozen=True)
class Leg:
    """Which segment of the task a plan is for.

    Attributes:
        segment: Its index (0 for a two-goal task).
        sequence: The task has more than one segment (its planners' seeds and sets differ).
        own_holds: The cubic path of the candidate's own pair (``candidate.path``'s ends) is
            known to hold the torques (the path stage checked it).
        avoid: End configurations the plan must not finish at (ends of earlier plans of this
            segment from which the next segment failed).
    """

    segment: int = 0
    sequence: bool = False
    own_holds: bool = True
    avoid: tuple[np.ndarray, ...] = ()

    def allowed(self, ends: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
        """The configurations of ``ends`` not among :attr:`avoid`."""
        return tuple(q for q in ends if not any(np.array_equal(q, a) for a in self.avoid))

    def tag(self, name: str) -> str:
        """A generator's name: the composition's for the first segment, with the segment's
        number for the later ones (a two-goal task's seeds are unchanged)."""
        return name if self.segment == 0 else f"{name}:segment {self.segment + 1}"


def start_pair(
    candidate: Candidate, problem: Problem, leg: Leg = Leg()
) -> tuple[np.ndarray, np.ndarray, bool] | str:
    """(q_start, q_goal, whether their cubic path holds the torques) for both planners, or
    why there is no such pair.

    The pairs go closest first (as in the path stage); the first whose two configurations
    are collision-free and whose cubic path holds the torques is taken, else the first
    collision-free one (the planner's via points may still hold them). The path stage tried
    the pairs in the same order and stopped at the first that holds, so the pairs before its
    choice are known not to hold and are not checked again (for a two-goal task; a goal
    sequence's search tries pairs in another order, so every pair but its own is checked).
    """
    contacts: dict[int, Any] = {}

    def contact(q: np.ndarray) -> Any:
        if id(q) not in contacts:
            contacts[id(q)] = problem.collisions.first_contact(q)
        return contacts[id(q)]

    assert candidate.path is not None
    chosen = candidate.path.waypoints[0], candidate.path.waypoints[-1]
    fallback = None
    before_choice = not leg.sequence
    for q_s, q_g in solution_pairs(candidate.q_start, candidate.q_goal):
        own = np.array_equal(q_s, chosen[0]) and np.array_equal(q_g, chosen[1])
        before_choice = before_choice and not own
        if contact(q_s) is not None or contact(q_g) is not None:
            continue
        if own and leg.own_holds:
            return q_s, q_g, True  # the path stage's own pair: its cubic path holds
        cubic = JointPath.cubic(q_s, q_g)
        if not before_choice and problem.check_path(cubic, segment=leg.segment)[0]:
            return q_s, q_g, True
        fallback = fallback or (q_s, q_g, False)
    if fallback is not None:
        return fallback
    for label, solutions in (("start", candidate.q_start), ("goal", candidate.q_goal)):
        hits = [contact(q) for q in solutions]
        if all(h is not None for h in hits):
            worst = min(hits, key=lambda h: h.clearance)
            return (
                f"every {label} configuration collides ({len(solutions)} IK solutions; "
                f"e.g. {worst.describe()})"
            )
    raise AssertionError("unreachable: some start and some goal solution are free")


def _seed(problem: Problem, name: str, planner: str) -> int:
    """A seed for OMPL's generators (1 .. 2**31 - 1) from the composition's own generator."""
    return int(seed_rng(problem.seed, f"{name}:{planner}:ompl").integers(1, 2**31 - 1))


class ObstaclesStage(PerCandidateStage):
    """Plans with the cascade (``cascade``: ``planner.cascade`` in turn), the avoidance planner
    alone (``proposed``) or TS-RRT (``rrt``), then re-checks the path finely."""

    title = "with obstacles"
    chunk = 2

    def __init__(self, planner: PlannerName = "proposed", *, baseline: bool = False):
        self.planner = planner
        self.baseline = baseline
        # The compiled collision kernels, and for the cascade the cut's labels.
        kernels = ("synth.physics.kernels",)
        self.imports = (*kernels, "scipy.ndimage") if planner == "cascade" else kernels
        self.name = "obstacles:rrt" if baseline else "obstacles"
        titles = {"rrt": "TS-RRT", "proposed": "proposed planner", "cascade": "cascade"}
        self.title = f"with obstacles: {titles[planner]}"

    def order(self, task: Task) -> tuple[str, ...]:
        """The planners this stage runs, in order."""
        if self.planner == "cascade":
            return task.planner.cascade
        return (self.planner,)

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        if any(p in LABELS for p in self.order(task)):
            load_ompl()  # one clear line when OMPL is missing, before any work
        return super().evaluate(candidates, task, context)

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        problem = context.problem(candidate.composition, task)
        assert candidate.path is not None, "the path stage passes only candidates with a path"
        if problem.segments > 1:
            return self._sequence(candidate, problem)
        result, steps = self._plan(candidate, problem, Leg())
        if result is not None:
            return self._passed(candidate, problem, result, steps)
        return self._failed(candidate, problem, self._reason(steps), steps)

    def _plan(
        self,
        candidate: Candidate,
        problem: Problem,
        leg: Leg,
        sets: list[ConfigurationSet] | None = None,
    ) -> tuple[PlanResult | None, list[dict[str, Any]]]:
        """The stage's planners in turn on one segment: the first solution (re-checked
        finely under the segment's load) and every planner's step. ``sets`` keeps the
        sampling planners' start and goal sets between plans of the same segment and start."""
        steps: list[dict[str, Any]] = []
        sets = [] if sets is None else sets
        for planner in self.order(problem.task):
            started = time.perf_counter()
            if planner in LABELS:
                result, found = self._sampling(planner, candidate, problem, sets, leg)
            else:
                result, found = self._paper(planner, candidate, problem, leg)
            found["seconds"] = round(time.perf_counter() - started, 6)
            step = {"planner": planner, "ok": result.ok, "reason": result.reason, **found}
            if leg.sequence:
                step["segment"] = leg.segment + 1
            if result.ok:
                assert result.path is not None
                step["fine_check"] = verify_path(problem, result.path, leg.segment)
                step["seconds"] = round(time.perf_counter() - started, 6)
                steps.append(step)
                return result, steps
            steps.append(step)
        return None, steps

    def _reason(self, steps: list[dict[str, Any]], where: str = "") -> str:
        label = "obstacles (TS-RRT)" if self.planner == "rrt" else "obstacles"
        label += f": {where}" if where else ""
        if len(steps) == 1:
            return f"{label}: {steps[0]['reason']}"
        return f"{label}: " + "; ".join(f"{s['planner']}: {s['reason']}" for s in steps)

    def _failed(
        self, candidate: Candidate, problem: Problem, reason: str, steps: list[dict[str, Any]]
    ) -> Verdict:
        data = {**steps[-1], "planner": self.planner, "solved_by": None, "steps": steps}
        data["order"] = list(self.order(problem.task))
        return Verdict(False, reason, candidate.but(data={self.name: data}))

    def _sequence(self, candidate: Candidate, problem: Problem) -> Verdict:
        """Segment by segment through the goals: each from where the last one ended (the path
        stage's solution at the first goal, or any kept one), to a kept or searched solution of
        its goal, under its load; one path with a break at every goal. Where a segment fails
        from where the one before ended, that one is planned again to another end
        (``planner.backtrack``)."""
        steps: list[dict[str, Any]] = []
        retries = [problem.planner.backtrack * (problem.segments - 1)]
        plans = self._segments(candidate, problem, 0, None, steps, retries)
        if isinstance(plans, str):
            return self._failed(candidate, problem, plans, steps)
        paths = [result.path.waypoints for result, _ in plans if result.path is not None]
        pieces = [paths[0], *(waypoints[1:] for waypoints in paths[1:])]
        stops = np.cumsum([0] + [len(p) for p in pieces]) - np.array([0] + [1] * len(pieces))
        summary = PlanResult(True, "", JointPath(np.vstack(pieces)))
        passed = self._passed(candidate, problem, summary, steps)
        entry = passed.candidate.data[self.name]
        entry["solved_by"] = "+".join(dict.fromkeys(solver for _, solver in plans))
        entry["goal_waypoints"] = [int(i) for i in stops]
        return passed

    def _segments(
        self,
        candidate: Candidate,
        problem: Problem,
        k: int,
        current: np.ndarray | None,
        steps: list[dict[str, Any]],
        retries: list[int],
    ) -> list[tuple[PlanResult, str]] | str:
        """Segments k, k + 1, ... from ``current`` (None: from the path stage's choice at the
        first goal): each segment's result and planner, or why they fail. Every step is
        appended to ``steps``; ``retries`` holds the re-plans left for the whole sequence."""
        assert candidate.path is not None
        chosen = candidate.path.waypoints  # the path stage's solution per goal
        sub = Candidate(
            candidate.composition,
            q_start=candidate.solutions[0] if current is None else (current,),
            q_goal=candidate.solutions[k + 1],
            path=JointPath.cubic(chosen[k] if current is None else current, chosen[k + 1]),
        )
        own = current is None or bool(np.array_equal(current, chosen[k]))
        sets: list[ConfigurationSet] = []
        avoid: list[np.ndarray] = []
        later = ""  # why the next segments failed from this one's last end
        while True:
            result, found = self._plan(sub, problem, Leg(k, True, own, tuple(avoid)), sets)
            steps.extend(found)
            if result is None:
                reason = self._reason(found, problem.segment_label(k))
                if not avoid:
                    return reason
                return f"{later} (and from {len(avoid)} end(s) of segment {k + 1}; {reason})"
            assert result.path is not None
            plan = (result, found[-1]["planner"])
            if k == problem.segments - 1:
                return [plan]
            end = result.path.waypoints[-1]
            rest = self._segments(candidate, problem, k + 1, end, steps, retries)
            if not isinstance(rest, str):
                return [plan, *rest]
            later = rest
            if retries[0] <= 0 or len(avoid) >= problem.planner.backtrack:
                ends = len(avoid) + 1
                return later if ends == 1 else f"{later} (from {ends} ends of segment {k + 1})"
            retries[0] -= 1
            avoid.append(end)

    def _passed(
        self,
        candidate: Candidate,
        problem: Problem,
        result: PlanResult,
        steps: list[dict[str, Any]],
    ) -> Verdict:
        assert result.path is not None
        found = {**steps[-1], "planner": self.planner, "solved_by": steps[-1]["planner"]}
        found["steps"] = [{k: v for k, v in s.items() if k != "tree"} for s in steps]
        found["order"] = list(self.order(problem.task))
        _, Q = result.path.sample(problem.dt)
        found.update(path_metrics(problem.tcp_world(Q)))
        found["waypoints"] = result.path.waypoints.tolist()
        changes: dict[str, Any] = {"data": {self.name: found}}
        if not self.baseline:
            changes["path"] = result.path
        return Verdict(True, "", candidate.but(**changes))

    def _paper(
        self, planner: str, candidate: Candidate, problem: Problem, leg: Leg
    ) -> tuple[PlanResult, dict[str, Any]]:
        """The avoidance planner or TS-RRT from the pair of kept solutions (as the paper)."""
        if leg.avoid:
            candidate = candidate.but(q_goal=leg.allowed(candidate.q_goal))
            if not candidate.q_goal:
                return PlanResult(False, "no kept goal configuration left to end at", None), {}
        ends = start_pair(candidate, problem, leg)
        if isinstance(ends, str):
            return PlanResult(False, ends, None), {}
        q_start, q_goal, holds = ends
        rng = seed_rng(problem.seed, f"{leg.tag(candidate.name)}:{planner}")
        k = leg.segment
        if planner == "rrt":
            result = ts_rrt(problem, q_start, rng, segment=k)
        else:
            result = plan_avoiding(problem, q_start, q_goal, rng, direct_holds=holds, segment=k)
        world = problem.to_world(result.points)
        found: dict[str, Any] = {"evaluations": result.evaluations}
        if planner == "rrt":
            found["nodes"] = len(result.edges) + 1  # the tree (pruned branches left it)
            if result.ok:
                found["tree"] = {
                    "points": world.tolist(),
                    "edges": [list(e) for e in result.edges],
                }
        else:
            found["intermediate_points"] = world.tolist()
        return result, found

    def _sampling(
        self,
        planner: str,
        candidate: Candidate,
        problem: Problem,
        sets: list[ConfigurationSet],
        leg: Leg,
    ) -> tuple[PlanResult, dict[str, Any]]:
        """An OMPL planner from the start set to the goal set (built once per segment), unless
        a cut in joints 1 and 2 shows that no path joins the segment's targets
        (:mod:`synth.planning.separation`). A later segment of a sequence starts where the
        one before ended; its goal set holds the loads of its goal before and after the
        goal's change."""
        k = leg.segment
        cut = separation(problem, k) if problem.planner.cut else None
        if cut is not None:  # no planner can join them: the sets are not searched
            return PlanResult(False, cut.describe(), None), {"separation": cut.to_json()}
        checker = EdgeChecker(problem, k)
        rng = seed_rng(problem.seed, f"{leg.tag(candidate.name)}:goal sets")
        if not sets:
            if k == 0:
                sets.append(configuration_set(checker, problem.goals[0], candidate.q_start, rng))
            else:
                sets.append(fixed_set(checker, problem.goals[k].label, candidate.q_start[0]))
        found: dict[str, Any] = {"starts": [sets[0].tried, sets[0].pool]}
        if sets[0].valid and len(sets) == 1:  # the goal set only where a start is valid
            sets.append(
                configuration_set(
                    checker,
                    problem.goals[k + 1],
                    candidate.q_goal,
                    rng,
                    also=None if not leg.sequence else functools.partial(problem.holds_at, k + 1),
                )
            )
        if len(sets) > 1:
            found["goals"] = [sets[1].tried, sets[1].pool]
        for s in sets:
            if not s.valid:
                found["evaluations"] = checker.evaluations
                return PlanResult(
                    False, f"every {s.label} configuration fails: {s.describe()}", None
                ), found
        starts, goals = sets
        ends = leg.allowed(goals.valid)
        if not ends:
            found["evaluations"] = checker.evaluations
            reason = f"every valid {goals.label} configuration is an end tried already"
            return PlanResult(False, reason, None), found
        plan = plan_between(
            checker,
            list(starts.valid),
            list(ends),
            planner=planner,  # type: ignore[arg-type]
            budget=problem.planner.budget,
            seed=_seed(problem, leg.tag(candidate.name), planner),
            rounds=problem.planner.rounds,
        )
        found["evaluations"] = checker.evaluations
        found["planner_states"] = plan.raw_states
        found["planning_evaluations"] = plan.planning
        found["rounds"] = plan.rounds
        result = plan.result
        if not result.ok:
            edges = ", ".join(f"{k} {n}" for k, n in checker.edge_failures.most_common(3))
            reason = (
                f"{LABELS[planner]} found {result.reason} "
                f"from {len(starts.valid)} start to {len(ends)} goal configurations "
                f"({starts.describe()}; {goals.describe()}"
                + (f"; rejected edges: {edges}" if edges else "")
                + ")"
            )
            result = PlanResult(False, reason, None, evaluations=result.evaluations)
        return result, found
