"""Task files: the built-in task, frames, and one clear error per problem."""

from __future__ import annotations

import numpy as np
import pytest

from synth.exceptions import TaskError
from synth.model.shapes import Box, Capsule, Floor
from synth.model.task import Task, default_task_text


def test_default_task_is_the_papers():
    task = Task.default()
    assert task.start.position == (1.5, 1.5, 2.0) and task.goal.position == (-2.0, -1.2, 0.6)
    assert task.force == (0.0, 0.0, -50.0)
    assert [(o.center, o.radius) for o in task.obstacles] == [
        ((0.5, 0.2, 1.3), 0.3),
        ((-1.2, 2.1, 0.8), 0.35),
    ]
    assert task.dt == 0.004 and task.steps == 251
    assert (task.min_dof, task.max_dof) == (2, 6)
    assert task.is_default()


def test_written_task_round_trips(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text(default_task_text())
    assert Task.load(path) == Task.default()


def test_base_frame_conversion():
    text = (
        default_task_text()
        .replace(
            "rpy = [0.0, 0.0, 0.0]             # base orientation",
            "rpy = [0.0, 0.0, 1.5707963267948966]  #",
        )
        .replace("position = [0.0, 0.0, 0.0]        # P_b", "position = [1.0, 0.0, 0.5]  #")
    )
    task = Task.from_toml(text)
    start = task.target(task.start).position
    # world (1.5, 1.5, 2.0) minus (1, 0, 0.5) = (0.5, 1.5, 1.5), turned by -90 deg about z.
    assert np.allclose(start, [1.5, -0.5, 1.5])
    force, _, _ = task.load_base
    assert np.allclose(force, [0, 0, -50])
    assert not task.is_default()


def test_box_obstacle_is_a_box_and_the_older_type_key_still_reads():
    text = (
        default_task_text()
        + '\n[[obstacles]]\ntype = "box"\ncenter = [3, 3, 3]\nsize = [0.2, 0.4, 0.4]\n'
        + '\n[[obstacles]]\nshape = "capsule"\ncenter = [3, -3, 1]\nradius = 0.1\nlength = 0.5\n'
    )
    box, capsule = Task.from_toml(text).obstacles[-2:]
    assert isinstance(box, Box) and box.size == (0.2, 0.4, 0.4)
    # exact: a point 0.15 m from the centre along x is outside the box (half edge 0.1 m)
    # though inside the enclosing sphere (radius 0.3 m)
    assert box.distance([3.15, 3, 3])[0] == pytest.approx(0.05)
    assert isinstance(capsule, Capsule) and capsule.distance([3, -3, 1.5])[0] == pytest.approx(0.15)


@pytest.mark.parametrize(
    ("entry", "field", "problem"),
    [
        ('shape = "cone"\ncenter = [3, 3, 3]', "obstacles[2].shape", "valid: sphere, box"),
        ('shape = "box"\ncenter = [3, 3, 3]', "obstacles[2].size", "required for a box"),
        ('shape = "cylinder"\ncenter = [3, 3, 3]\nradius = 0.1', "obstacles[2].length", "required"),
        (
            'shape = "sphere"\ncenter = [3, 3, 3]\nradius = 0.1\nlength = 1',
            "obstacles[2].length",
            "not a field",
        ),
        (
            'type = "box"\nshape = "box"\ncenter = [3, 3, 3]\nsize = [1, 1, 1]',
            "obstacles[2].type",
            "only shape",
        ),
        (
            'shape = "box"\ncenter = [1.5, 1.5, 2.3]\nsize = [1, 1, 1]',
            "start.position",
            "inside obstacles[2]",
        ),
    ],
)
def test_obstacle_shape_errors_name_the_field(entry, field, problem):
    with pytest.raises(TaskError) as e:
        Task.from_toml(default_task_text() + f"\n[[obstacles]]\n{entry}\n")
    assert e.value.field == field and problem in str(e.value)


def test_floor_is_off_unless_the_task_has_one_and_targets_must_be_above_it():
    assert Task.default().floor is None
    task = Task.from_toml(default_task_text() + "\n[floor]\nheight = -0.25\n")
    assert task.floor == Floor(-0.25)
    with pytest.raises(TaskError) as e:
        Task.from_toml(default_task_text() + "\n[floor]\nheight = 0.7\n")  # goal z = 0.6
    assert e.value.field == "goal.position" and "below the floor" in str(e.value)


@pytest.mark.parametrize(
    ("change", "field", "phrase"),
    [
        (("[path]", "[path]\nspeed = 2"), "path.speed", "unknown key; valid keys: dt"),
        (("dt = 0.004", 'dt = "fast"'), "path.dt", "must be a number"),
        (("dt = 0.004", "dt = nan"), "path.dt", "must be a finite number"),
        (("dt = 0.004", "dt = -0.1"), "path.dt", "must be in [0.0001, 0.1], got -0.1"),
        (("dt = 0.004", "dt = 1e-9"), "path.dt", "must be in [0.0001, 0.1], got 1e-09"),
        (("radius = 0.3", "radius = -0.3"), "obstacles[0].radius", "must be in [0, 100] m"),
        (("center = [0.5, 0.2, 1.3]", "center = [0.5, 0.2]"), "obstacles[0].center", "list of 3"),
        (
            ("center = [0.5, 0.2, 1.3]", "center = [1.5, 1.5, 2.0]"),
            "start.position",
            "lies inside obstacles[0]",
        ),
        (("min = 2", "min = 7"), "dof.max", "must be >= dof.min"),
        (
            ('method = "both"', 'method = "astar"'),
            "planner.method",
            "valid: proposed, rrt, cascade, both",
        ),
        (
            ('cascade = ["proposed", "rrtconnect"]', 'cascade = ["proposed", "prm"]'),
            "planner.cascade",
            "distinct planners from proposed, rrtconnect, bitstar",
        ),
        (('cascade = ["proposed", "rrtconnect"]', "cascade = []"), "planner.cascade", "a list"),
        (("budget = 10000", "budget = 0"), "planner.budget", "must be in [1, 1e+06], got 0"),
        (("rounds = 8 ", "rounds = 0 "), "planner.rounds", "must be in [1, 1024], got 0"),
        (
            ("goal_samples = 32", "goal_samples = -1"),
            "planner.goal_samples",
            "must be in [0, 1024], got -1",
        ),
        (("seeds = 8 ", "seeds = 0 "), "ik.seeds", "must be in [1, 256], got 0"),
        (("seed = 0 ", "seed = 1.5 "), "seed", "must be an integer"),
        (("[goal]", "[goal]\nheading = 1"), "goal.heading", "unknown key"),
        (("[start]", "[begin]"), "begin", "unknown key"),
        (("force = [0.0, 0.0, -50.0]", "force = [0.0, 0.0, inf]"), "payload.force[2]", "finite"),
        (
            ("module_gravity = false", "module_gravity = 1"),
            "payload.module_gravity",
            "true or false",
        ),
        (("cut = true", 'cut = "yes"'), "planner.cut", "must be true or false"),
    ],
)
def test_task_errors_name_the_field(change, field, phrase):
    old, new = change
    text = default_task_text()
    assert old in text
    with pytest.raises(TaskError) as info:
        Task.from_toml(text.replace(old, new, 1), source="task.toml")
    message = str(info.value)
    assert message.startswith(f"task.toml: {field}:"), message
    assert phrase in message, message
    assert info.value.field == field


def test_malformed_toml_and_missing_file(tmp_path):
    with pytest.raises(TaskError, match="malformed TOML"):
        Task.from_toml("[start\nposition = 1")
    with pytest.raises(TaskError, match="the task file cannot be read"):
        Task.load(tmp_path / "missing.toml")
    with pytest.raises(TaskError, match="start: is required"):
        Task.from_toml("[goal]\nposition = [1, 0, 0]")
