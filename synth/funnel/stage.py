"""The stage contract: each stage maps candidates to verdicts, cheapest stages first.

A stage is a pure, seeded function of (composition, task, what earlier stages found): the
same composition gives the same verdict on any worker, in any order. Stages work on a batch
of candidates at once (the kinematics stage vectorises over them); timing and counting are
done once, by the runner.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from synth.model.composition import Composition
from synth.model.task import Task
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot


@dataclass(frozen=True)
class Candidate:
    """A composition and what the stages it passed found.

    Attributes:
        composition: The composition.
        q_start: Verified IK solutions at the start (kinematics; static keeps those that hold
            the payload), each (nq,).
        q_goal: The same at the (last) goal.
        q_via: The same at each goal between the start and the last goal (goal sequences).
        path: The joint path found so far (path; obstacles may replace it).
        data: Further findings per stage, JSON-ready (e.g. the torque margins).
    """

    composition: Composition
    q_start: tuple[np.ndarray, ...] = ()
    q_goal: tuple[np.ndarray, ...] = ()
    path: JointPath | None = None
    data: dict[str, Any] = field(default_factory=dict)
    q_via: tuple[tuple[np.ndarray, ...], ...] = ()

    @property
    def name(self) -> str:
        return self.composition.name

    @property
    def solutions(self) -> tuple[tuple[np.ndarray, ...], ...]:
        """The kept solutions per goal, in the goals' order."""
        return (self.q_start, *self.q_via, self.q_goal)

    def with_solutions(
        self, solutions: Sequence[Sequence[np.ndarray]], **changes: Any
    ) -> Candidate:
        """A copy with the kept solutions per goal (and other fields) changed."""
        sets = [tuple(s) for s in solutions]
        return self.but(q_start=sets[0], q_via=tuple(sets[1:-1]), q_goal=sets[-1], **changes)

    def but(self, **changes: Any) -> Candidate:
        """A copy with some fields changed; ``data`` entries are merged."""
        if "data" in changes:
            changes["data"] = {**self.data, **changes["data"]}
        return replace(self, **changes)


@dataclass(frozen=True)
class Verdict:
    """The outcome of one stage for one candidate.

    Attributes:
        passed: Whether the candidate goes on to the next stage.
        reason: Why it was rejected, with numbers (empty when it passed).
        candidate: The candidate with this stage's findings added.
    """

    passed: bool
    reason: str
    candidate: Candidate


class Context:
    """Per-worker cache shared by the stages: one Pinocchio robot per composition and its
    :class:`~synth.physics.problem.Problem` (stages keep what they derive from a robot in its
    ``cache``)."""

    def __init__(self) -> None:
        self._robots: dict[str, Robot] = {}
        self._problems: dict[str, Problem] = {}
        self._parts: tuple[Task, tuple[Any, ...]] | None = None

    def problem(self, composition: Composition, task: Task, *, masses: bool = True) -> Problem:
        """The composition's problem for the task, built once (while its robot is cached);
        ``masses`` as in :meth:`robot`."""
        robot = self.robot(composition, masses=masses)
        problem = self._problems.get(composition.name)
        if problem is None or problem.robot is not robot or problem.task is not task:
            problem = self._problems[composition.name] = self._problem_of(robot, task)
        return problem

    def _problem_of(self, robot: Robot, task: Task) -> Problem:
        """``Problem.of(robot, task)``, with the parts that depend on the task alone (the
        goals, the loads, the obstacles in the base frame: frozen values) computed once per
        task and shared by the problems built for it."""
        if self._parts is None or self._parts[0] is not task:
            problem = Problem.of(robot, task)
            self._parts = (task, (problem.goals, problem.phases, problem.obstacles))
            return problem
        return Problem(robot, task, *self._parts[1])

    def robot(self, composition: Composition, *, masses: bool = True) -> Robot:
        """The composition's robot, built once (the most recently used are kept).
        ``masses=False``: one without inertial elements will do (``Robot.from_composition``;
        a cached one with masses serves too); otherwise one without them is rebuilt."""
        robot = self._robots.pop(composition.name, None)  # re-inserted: last used goes last
        if robot is not None and masses and not robot.masses:
            robot.cache.clear()
            robot = None
        if robot is None:
            robot = Robot.from_composition(composition, masses=masses)
        self._robots[composition.name] = robot
        return robot

    def forget(self, names: Sequence[str]) -> None:
        """Drop the robots of rejected compositions."""
        for name in names:
            self._drop(name)

    def keep(self, count: int) -> None:
        """Drop all but the ``count`` robots used last (a bounded cache)."""
        for name in list(self._robots)[: max(0, len(self._robots) - count)]:
            self._drop(name)

    def _drop(self, name: str) -> None:
        """Forget a robot and its problem and empty the robot's cache: what a stage keeps
        there (a collision model, a torque certifier) refers back to the robot, and the cycle
        would hold the Pinocchio models (some 3 MB at 7 DOF) until Python's cyclic collector
        happened to run."""
        self._problems.pop(name, None)
        robot = self._robots.pop(name, None)
        if robot is not None:
            robot.cache.clear()


class Stage(ABC):
    """One test of the funnel.

    Attributes:
        name: Stage name in records and summaries.
        title: Row label in the Table II analogue.
        baseline: A baseline stage evaluates the same candidates as the stage before it and
            removes none: its verdicts are reported beside the funnel (the TS-RRT).
        batched: The stage vectorises over a batch, which is then always a fixed block of
            the enumeration (results do not depend on the number of workers).
        chunk: Candidates per unit of work for a stage that is not batched.
        imports: Modules the stage imports when it first needs them (heavy ones); an
            executor that forks its workers imports them before, so the workers share them.
    """

    name: str
    title: str
    baseline: bool = False
    batched: bool = False
    chunk: int = 16
    imports: tuple[str, ...] = ()

    @abstractmethod
    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        """Verdicts for candidates, in the same order."""


class PerCandidateStage(Stage):
    """A stage that looks at one candidate at a time."""

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        return [self.evaluate_one(c, task, context) for c in candidates]

    @abstractmethod
    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        """The verdict for one candidate."""
