"""The independent re-check: passes real survivors, catches tampered ones, sound geometry."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from synth.funnel.synthesis import synthesize
from synth.io.recheck import UrdfKinematics, _point_segment, _segment_segment, recheck_results
from synth.model.library import load_library
from tests.utils import small_task


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    result = synthesize(small_task(), load_library(), workers=1, out=out, block_size=128)
    assert result.survivors
    return out


def test_survivors_pass(folder):
    reports = recheck_results(folder)
    assert reports and all(r.ok for r in reports), [r.describe() for r in reports if not r.ok]
    for r in reports:
        assert r.fk_error <= 1e-4 and r.peak_torque_ratio <= 1 + 1e-9 and r.min_clearance > 0


@pytest.mark.parametrize(
    ("tamper", "phrase"),
    [
        ("limits", "leaves its URDF limits"),
        ("goal", "misses the goal"),
        ("torque", "times its effort limit"),
        ("obstacle", "URDF collision shape touches"),
    ],
)
def test_tampered_survivor_fails(folder, tmp_path, tamper, phrase):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    summary = json.loads((copy / "summary.json").read_text())
    name = summary["survivors"][0]
    path = copy / "survivors" / f"{name}.json"
    document = json.loads(path.read_text())
    waypoints = np.array(document["path"]["waypoints"])
    if tamper == "limits":  # a via point 10 rad or m beyond every joint's range
        waypoints = np.vstack([waypoints[:1], waypoints[:1] + 10.0, waypoints[1:]])
    elif tamper == "goal":
        waypoints[-1] = waypoints[-1] + 0.05
    elif tamper == "torque":
        summary["task"]["force"] = [0.0, 0.0, -5000.0]
        (copy / "summary.json").write_text(json.dumps(summary))
    else:  # a small ball just inside the rim of the first joint's cylinder at the start,
        # 6 cm outside the sphere the paper's model puts at the cylinder's centre
        summary["task"]["obstacles"] = [_ball_at_rim(copy, name, waypoints[0], summary["task"])]
        (copy / "summary.json").write_text(json.dumps(summary))
    document["path"]["waypoints"] = waypoints.tolist()
    path.write_text(json.dumps(document))
    reports = [r for r in recheck_results(copy) if r.name == name and r.path == "path"]
    assert not reports[0].ok and any(phrase in p for p in reports[0].problems), reports[
        0
    ].describe()


def _ball_at_rim(folder, name, q, task):
    kin = UrdfKinematics((folder / "survivors" / f"{name}.urdf").read_text())
    link = next(n for n, link in kin.links.items() if n.startswith("m1_") and link.collisions)
    collision = kin.links[link].collisions[0]
    T = kin.frames(q[None])[link][0] @ collision.origin
    cylinder = collision.geometry.cylinder
    rim = T @ np.array([cylinder.radius + 0.01, 0.0, cylinder.length / 2, 1.0])
    assert task["base_position"] == [0.0, 0.0, 0.0] and task["base_rpy"] == [0.0, 0.0, 0.0]
    centre = np.linalg.norm(rim[:3] - T[:3, 3])
    assert centre - 0.02 - cylinder.radius > 0.04  # clear of a sphere at the centre
    return {"name": "rim", "center": rim[:3].tolist(), "radius": 0.02}


def test_closed_form_distances_against_brute_force():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 1, 801)
    for i in range(300):
        p1, q1, p2, q2 = rng.normal(size=(4, 3))
        if i % 4 == 1:
            q2 = p2.copy()  # a point
        elif i % 4 == 2:
            q2 = p2 + (q1 - p1) * rng.uniform(-2, 2)  # parallel
        a, b = p1 + s[:, None] * (q1 - p1), p2 + s[:, None] * (q2 - p2)
        brute = np.min(np.linalg.norm(a[:, None] - b[None], axis=2))
        exact = _segment_segment(p1[None], q1[None], p2[None], q2[None])[0]
        assert brute - 5e-3 <= exact <= brute + 1e-12
        point = rng.normal(size=3)
        brute_point = np.min(np.linalg.norm(a - point, axis=1))
        assert (
            brute_point - 5e-3
            <= _point_segment(point[None], p1[None], q1[None])[0]
            <= brute_point + 1e-12
        )
