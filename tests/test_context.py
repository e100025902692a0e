"""The worker's context shares a task's parts between the problems it builds, and they equal
what ``Problem.of`` computes for each."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from synth.funnel.stage import Context
from synth.model.task import Task
from synth.physics.problem import Problem
from tests.utils import random_compositions


def _same(a: Problem, b: Problem) -> None:
    assert [g.called for g in a.goals] == [g.called for g in b.goals]
    for x, y in zip(a.goals, b.goals, strict=True):
        assert np.array_equal(x.target.position, y.target.position) and x.settings == y.settings
    assert len(a.phases) == len(b.phases) and len(a.obstacles) == len(b.obstacles)
    for p, q in zip(a.phases, b.phases, strict=True):
        assert repr(p) == repr(q)
    assert [repr(o) for o in a.obstacles] == [repr(o) for o in b.obstacles]


def test_problems_share_the_tasks_parts_and_equal_problem_of(library):
    task = Task.default()
    other = replace(task, seed=task.seed + 1)
    context = Context()
    compositions = random_compositions(library, 4, seed=3, min_dof=3, max_dof=6)
    first, second = (context.problem(c, task) for c in compositions[:2])
    assert second.goals is first.goals and second.obstacles is first.obstacles
    for c in compositions[:2]:
        problem = context.problem(c, task)
        assert problem.robot is context.robot(c) and problem.task is task
        _same(problem, Problem.of(problem.robot, task))
    third = context.problem(compositions[2], other)  # another task: its own parts
    assert third.task is other and third.goals is not first.goals
    _same(third, Problem.of(third.robot, other))
