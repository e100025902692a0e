"""Goal sequences in task files: ``[[goals]]``, payload changes, the older two-goal form."""

from __future__ import annotations

import numpy as np
import pytest

from synth.exceptions import TaskError
from synth.model.task import Task, default_task_text

PAPER_GOALS = """
[[goals]]
position = [1.5, 1.5, 2.0]

[[goals]]
position = [-2.0, -1.2, 0.6]
"""


def _rewrite(text: str) -> str:
    """The paper's task file with its [start]/[goal] replaced by two [[goals]]."""
    lines, out, skip = text.splitlines(), [], False
    for line in lines:
        if line.startswith("[start]") or line.startswith("[goal]"):
            skip = True
            continue
        if skip and line.startswith("["):
            skip = False
        if not skip:
            out.append(line)
    return "\n".join(out) + PAPER_GOALS


def _sequence(goals: str, payload: str = "") -> Task:
    return Task.from_toml(f'name = "seq"\n{payload}\n{goals}')


THREE = """
[[goals]]
name = "pick"
position = [1.0, 0.5, 1.0]
pick = { force = [0.0, 0.0, -30.0] }

[[goals]]
name = "place"
position = [-1.0, 0.5, 1.0]
rpy = [3.141592653589793, 0.0, 0.0]
place = true

[[goals]]
name = "home"
position = [0.0, 1.0, 1.5]
"""


def test_old_form_equals_its_goals_rewrite():
    old = Task.default()
    new = Task.from_toml(_rewrite(default_task_text()))
    assert new.sequence and not old.sequence
    assert new == old  # the same task value: the same verdicts
    assert new.waypoints == old.waypoints and new.via == ()


def test_three_goals_with_a_pick_and_a_place():
    task = _sequence(THREE)
    assert [w.name for w in task.waypoints] == ["pick", "place", "home"]
    assert task.start.name == "pick" and task.goal.name == "home" and len(task.via) == 1
    assert task.via[0].rpy == (np.pi, 0.0, 0.0)
    wrenches = [tuple(f) for f, _ in task.phase_wrenches]
    # before the pick nothing, then 30 N down until the place, then nothing
    assert wrenches == [(0, 0, 0), (0, 0, -30), (0, 0, 0), (0, 0, 0)]
    segments = [f.tolist() for f, _, _ in task.segment_loads_base]
    assert segments == [[0, 0, -30], [0, 0, 0]]


def test_payload_is_carried_from_the_first_goal():
    task = _sequence(
        THREE.replace("pick = { force = [0.0, 0.0, -30.0] }", ""),
        "[payload]\nforce = [0.0, 0.0, -10.0]",
    )
    assert [f.tolist() for f, _, _ in task.segment_loads_base] == [[0, 0, -10], [0, 0, 0]]


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        (default_task_text() + PAPER_GOALS, "start", "not both"),
        ("[[goals]]\nposition = [1.0, 0.0, 1.0]\n", "goals", "2 to 64"),
        (THREE.replace("place = true", "place = false"), "goals[1].place", "must be true"),
        (
            THREE.replace("place = true", "place = true\npick = { force = [1.0, 0.0, 0.0] }"),
            "goals[1].place",
            "not both",
        ),
        (
            THREE.replace("place = true", "pick = { force = [1.0, 0.0, 0.0] }"),
            "goals[1].pick",
            "still held",
        ),
        (
            THREE.replace("pick = { force = [0.0, 0.0, -30.0] }", ""),
            "goals[1].place",
            "no payload is held",
        ),
        (
            THREE.replace("force = [0.0, 0.0, -30.0]", "force = [0.0, 0.0]"),
            "goals[0].pick.force",
            "list of 3",
        ),
        (THREE.replace("pick = {", "pick = { mass = 1.0,"), "goals[0].pick.mass", "unknown key"),
        (
            THREE.replace(
                'name = "home"\nposition = [0.0, 1.0, 1.5]',
                "position = [-1.0, 0.5, 1.0]\nrpy = [3.141592653589793, 0.0, 0.0]",
            ),
            "goals[2].position",
            "equals goals[1]",
        ),
        (THREE.replace("[0.0, 1.0, 1.5]", "[0.0, 1.0, 1e9]"), "goals[2].position[2]", ""),
        ("goals = [1, 2]\n", "goals", "array of tables"),
        ('name = "x"\n', "start", "is required"),
    ],
)
def test_sequence_errors_are_one_line_naming_the_field(text, field, words):
    with pytest.raises(TaskError) as e:
        Task.from_toml(text)
    message = str(e.value)
    assert "\n" not in message and f": {field}: " in message and words in message


def test_the_scene_shows_every_goal_in_order():
    from dataclasses import asdict

    from synth.io.results import to_json
    from synth.io.scene import World

    world = World.of({"task": to_json(asdict(Task.built_in("pick-place")))})
    assert [t.name for t in world.targets] == ["start (pick)", "goal 2 (place)", "goal (return)"]
    assert world.targets[1].rotation is not None and world.targets[0].rotation is None
