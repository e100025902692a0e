"""Bounds on every task number, degenerate tasks, and the resource estimate before a run."""

from __future__ import annotations

import tomllib

import pytest

from synth.exceptions import TaskError
from synth.funnel.synthesis import synthesize
from synth.model import limits
from synth.model.composition import Enumeration
from synth.model.limits import TASK_BOUNDS, check_resources, task_bound
from synth.model.task import Task, default_task_text
from tests.fuzz.corpus import _leaves


def test_every_number_of_the_task_file_has_a_bound():
    data = tomllib.loads(default_task_text())
    fields = [name for name, _ in _leaves(data)]
    assert len(fields) > 40
    missing = [f for f in fields if task_bound(f) is None]
    assert not missing, missing
    for name, bound in TASK_BOUNDS.items():
        assert bound.low < bound.high, name


def test_the_default_task_is_within_its_bounds():
    assert Task.default().dt == 0.004


def _task(old: str, new: str) -> Task:
    text = default_task_text()
    assert old in text
    return Task.from_toml(text.replace(old, new, 1), source="t.toml")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("dt = 0.004", "dt = 1e-9", "t.toml: path.dt: must be in [0.0001, 0.1], got 1e-09"),
        ("seeds = 8 ", "seeds = 1000000000 ", "ik.seeds: must be in [1, 256]"),
        ("max_iterations = 100", "max_iterations = 1180591620717411303424", "ik.max_iterations"),
        ("check_factor = 10", "check_factor = 0", "planner.check_factor: must be in [1, 100]"),
        ("check_factor = 10", "check_factor = 1000000000", "planner.check_factor"),
        ("tolerance = 1e-4  ", "tolerance = 0.05  ", "set ik.large_tolerance = true"),
        ("tolerance = 1e-4  ", "tolerance = 1e308  ", "start.tolerance: must be in"),
        ("max = 6", "max = 1" + "0" * 40, "an integer of 41 digits"),
        ("position = [-2.0, -1.2, 0.6]", "position = [1.5, 1.5, 2.0]", "goal.position: equals"),
        ("position = [-2.0, -1.2, 0.6]", "position = [0.0, 0.0, 0.0]", "is at the base"),
        ("center = [0.5, 0.2, 1.3]", "center = [0.1, 0.0, 0.1]", "obstacles[0]: contains"),
        ("[path]\ndt = 0.004", "[path]\ndt = 0.0001", "samples per path"),
    ],
)
def test_out_of_bound_and_degenerate_tasks_are_refused(old, new, message):
    with pytest.raises(TaskError) as info:
        _task(old, new)
    assert message in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_a_large_tolerance_when_intended():
    text = default_task_text().replace("[ik]\n", "[ik]\nlarge_tolerance = true\n")
    task = Task.from_toml(text.replace("tolerance = 1e-4  ", "tolerance = 0.05  ", 1))
    assert task.start.tolerance == 0.05


def test_too_many_compositions_are_refused_before_the_run(library):
    text = default_task_text().replace("max = 6", "max = 12")
    task = Task.from_toml(text, source="t.toml")
    with pytest.raises(
        TaskError,
        match=r"dof.max: gives 870712932 compositions with library 'paper'; synth runs at most",
    ):
        synthesize(task, library, workers=1)
    assert Enumeration(library, 2, 12).size > limits.MAX_COMPOSITIONS


def test_a_run_beyond_the_memory_is_refused_with_the_estimate(library, monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 10 * 2**20)
    task = Task.default()
    with pytest.raises(TaskError, match=r"needs about 0\.\d GiB .* 0\.0 GiB are available"):
        check_resources(task, library, Enumeration(library, 2, 6).size)
