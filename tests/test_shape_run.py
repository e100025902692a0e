"""A run with a box, a cylinder, a capsule and a floor: survivors pass the independent
re-check, which fails them when an obstacle or the floor is moved onto their path."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from synth.funnel.synthesis import synthesize
from synth.io.recheck import recheck_path, recheck_results
from synth.io.report_html import report_html
from synth.io.results import read_summary
from synth.io.scene import RobotScene
from synth.model.library import load_library
from synth.model.task import Task
from tests.utils import SMALL_TASK

SHAPES = """
[[obstacles]]
name = "table"
shape = "box"
center = [-0.6, 1.0, 0.2]
size = [0.5, 0.5, 0.5]
[[obstacles]]
name = "post"
shape = "cylinder"
center = [0.9, -0.5, 0.6]
radius = 0.08
length = 1.2
[[obstacles]]
name = "bar"
shape = "capsule"
center = [0.6, 0.9, 1.6]
radius = 0.05
length = 0.8
rpy = [0.0, 1.5708, 0.3]
[floor]
height = 0.0
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    task = Task.from_toml(SMALL_TASK + SHAPES, source="<shapes>")
    out = tmp_path_factory.mktemp("shapes") / "results"
    result = synthesize(task, load_library(), workers=1, out=out, block_size=128)
    assert result.survivors
    return out


def test_survivors_pass_the_recheck_against_every_shape_and_the_floor(folder):
    reports = recheck_results(folder)
    assert reports and all(r.ok for r in reports), [r.describe() for r in reports if not r.ok]
    assert all(r.min_clearance > 0 for r in reports)
    task = read_summary(folder)["task"]
    assert [o["shape"] for o in task["obstacles"]] == ["sphere", "box", "cylinder", "capsule"]
    assert task["floor"] == {"height": 0.0}


def _survivor(folder):
    summary = read_summary(folder)
    name = summary["survivors"][0]
    document = json.loads((folder / "survivors" / f"{name}.json").read_text(encoding="utf-8"))
    urdf = (folder / "survivors" / f"{name}.urdf").read_text(encoding="utf-8")
    kinds = [load_library()[m].kind for m in name.split("-")]
    return summary["task"], name, urdf, kinds, np.array(document["path"]["waypoints"])


@pytest.mark.parametrize("moved", ["box", "cylinder", "capsule", "floor"])
def test_the_recheck_fails_a_path_through_a_moved_shape(folder, moved):
    task, name, urdf, kinds, waypoints = _survivor(folder)
    scene = RobotScene(folder, name)
    middle = scene.robot.tcp_position(waypoints[len(waypoints) // 2])  # base = world here
    changed = copy.deepcopy(task)
    if moved == "floor":
        changed["floor"] = {"height": float(middle[2])}
    else:
        entry = next(o for o in changed["obstacles"] if o["shape"] == moved)
        entry["center"] = [float(v) + (0.12 if moved == "box" else 0.0) for v in middle]
    dt = task["dt"] / task["planner"]["check_factor"]
    assert recheck_path(urdf, kinds, waypoints, task, dt, name, "path").ok
    report = recheck_path(urdf, kinds, waypoints, changed, dt, name, "path")
    assert not report.ok and "touches an obstacle" in " ".join(report.problems)


def test_scene_and_report_draw_the_shapes(folder):
    _, name, _, _, waypoints = _survivor(folder)
    scene = RobotScene(folder, name)
    assert [o.kind for o in scene.collisions.obstacles] == [
        "sphere",
        "box",
        "cylinder",
        "capsule",
        "floor",
    ]
    d, _, pair = scene.closest_pairs(waypoints)
    assert np.all(d > 0) and np.all(pair >= 0)
    text = report_html(folder)
    assert '"mesh": "box"' in text or '"mesh":"box"' in text
    assert "the floor at z = 0 m" in text


def test_survivors_pass_beside_the_table_that_its_enclosing_sphere_would_reject(folder):
    """The goal sits 0.2 m above the table's top, inside the sphere around the table (the
    obstacle boxes used to become): with that sphere, every survivor's last configuration
    collides; with the box, each is certified free."""
    from synth.model.shapes import Box, Sphere
    from synth.physics.collision import CollisionModel, base_obstacles

    summary = read_summary(folder)
    table = next(o for o in summary["task"]["obstacles"] if o["name"] == "table")
    box = Box(tuple(table["center"]), tuple(table["size"]), name="table")
    sphere = Sphere(box.center, box.bounding_radius, "table's sphere")
    goal = summary["task"]["goal"]["position"]
    assert box.distance(goal)[0] > 0 > sphere.distance(goal)[0]
    for name in summary["survivors"]:
        scene = RobotScene(folder, name)
        document = json.loads((folder / "survivors" / f"{name}.json").read_text("utf-8"))
        q_goal = np.array(document["q_goal"])
        exact = CollisionModel(scene.robot, base_obstacles([box], None, np.eye(4)))
        rough = CollisionModel(scene.robot, base_obstacles([sphere], None, np.eye(4)))
        assert exact.first_contact(q_goal) is None
        contact = rough.first_contact(q_goal)
        assert contact is not None and contact.other == "table's sphere"


def test_the_recheck_checks_an_oriented_goal(folder):
    """With the goal's rpy set to the survivor's own TCP orientation there (from yourdfpy),
    the re-check passes; turned by 0.01 rad about x, it fails on the orientation."""
    import io

    import yourdfpy

    task, name, urdf, kinds, waypoints = _survivor(folder)
    robot = yourdfpy.URDF.load(io.StringIO(urdf), load_meshes=False)
    joints = [j for j in robot.actuated_joint_names]
    robot.update_cfg(dict(zip(joints, waypoints[-1], strict=True)))
    R = robot.get_transform("tcp", robot.base_link)[:3, :3]  # base = world here
    dt = task["dt"] / task["planner"]["check_factor"]
    for changed, ok in _turned_goals(task, R):
        report = recheck_path(urdf, kinds, waypoints, changed, dt, name, "path")
        assert report.ok == ok, report.problems
        if not ok:
            assert "turned 0.01 rad from the goal's orientation" in " ".join(report.problems)


def test_the_integrity_check_tests_the_ik_solutions_orientation(folder):
    """The stored IK solutions at an oriented goal: within the angle when the goal is the TCP's
    own orientation, named when it is turned 0.01 rad about x, within a per-axis bound of 0.02
    about x (the same test as the IK's)."""
    import io

    import yourdfpy

    from synth.io.integrity import _ik_problems

    task, name, urdf, _, _ = _survivor(folder)
    document = json.loads((folder / "survivors" / f"{name}.json").read_text(encoding="utf-8"))
    q_goal = np.asarray(document["ik_solutions"]["goal"], dtype=float)[:1]
    document = {"ik_solutions": {"start": document["ik_solutions"]["start"][:1], "goal": q_goal}}
    record = {"q_start": document["ik_solutions"]["start"], "q_goal": q_goal}
    robot = yourdfpy.URDF.load(io.StringIO(urdf), load_meshes=False)
    robot.update_cfg(dict(zip(robot.actuated_joint_names, q_goal[0], strict=True)))
    R = robot.get_transform("tcp", robot.base_link)[:3, :3]  # base = world here
    for changed, ok in _turned_goals(task, R):
        problems = _ik_problems(folder, name, name, document, record, changed, None)
        assert (problems == []) == ok, problems
        if not ok:
            assert (
                "ik_solutions.goal[0]: turned 0.01 rad from the goal's orientation" in problems[0]
            )


def _turned_goals(task: dict, R: np.ndarray):
    """(task with its goal set to the TCP orientation R turned about x, whether it passes): the
    same orientation, turned 0.01 rad under an angle of 1e-3 rad, and turned 0.01 rad under a
    per-axis bound of 0.02 rad about x."""
    from scipy.spatial.transform import Rotation

    for turn, tolerance, ok in (
        (0.0, 1e-3, True),
        (0.01, 1e-3, False),
        (0.01, [0.02, 1e-3, 1e-3], True),
    ):
        changed = copy.deepcopy(task)
        rpy = Rotation.from_matrix(R @ Rotation.from_rotvec([turn, 0, 0]).as_matrix())
        changed["goal"]["rpy"] = [float(v) for v in rpy.as_euler("xyz")]  # URDF rpy
        changed["goal"]["orientation_tolerance"] = tolerance
        yield changed, ok
