"""Timor/CoBRA import: the assembly convention against Timor's by hand, and one line per fact
that synth cannot represent."""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.exceptions import KitImportError
from synth.model.composition import Enumeration
from synth.model.library import load_library, shipped_libraries_root
from synth.model.meshes import enclosing_cylinder
from synth.model.timor import import_modules, write_kit
from synth.physics.robot import Robot

RX = np.diag([1.0, -1.0, -1.0, 1.0])  # Timor's rotation between two mated connectors


def _pose(xyz=(0.0, 0.0, 0.0), axis="z", angle=0.0) -> list[list[float]]:
    c, s = math.cos(angle), math.sin(angle)
    R = {
        "x": [[1, 0, 0], [0, c, -s], [0, s, c]],
        "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]],
    }[axis]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, xyz
    return T.tolist()


def _connector(cid, pose, gender, ctype="flange"):
    return {"ID": cid, "pose": pose, "gender": gender, "type": ctype, "size": [0.08]}


def _body(bid, connectors, mass=1.0, collision=None):
    return {
        "ID": bid,
        "mass": mass,
        "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.005]],
        "r_com": [0.01, 0.0, 0.02],
        "connectors": connectors,
        "collision": collision
        or [{"type": "cylinder", "parameters": {"r": 0.04, "z": 0.1}, "pose": _pose()}],
    }


BASE = {
    "header": {"ID": "B", "name": "base"},
    "bodies": [
        _body(
            "b0",
            [
                _connector("world", _pose(axis="x", angle=math.pi), "f", "base"),
                _connector("top", _pose((0.0, 0.05, 0.1), "x", 0.3), "m"),
            ],
        )
    ],
    "joints": [],
}
JOINT = {
    "header": {"ID": "21", "name": "J", "cost": 900.0},
    "bodies": [
        _body("j0", [_connector("prox", _pose((0, 0, -0.02), "x", math.pi), "f")]),
        _body("j1", [], collision=[{"type": "sphere", "parameters": {"r": 0.05}, "pose": _pose()}]),
        _body("j2", [_connector("dist", _pose((0.0, 0.0, 0.07), "y", 0.2), "m")]),
    ],
    "joints": [
        {
            "ID": "q1",
            "parent": "j0",
            "child": "j1",
            "type": "revolute",
            "poseParent": _pose((0, 0, 0.05), "x", 0.5),
            "poseChild": _pose((0.01, 0, 0.03), "z", 0.4),
            "limits": {"positionLower": -2, "positionUpper": 2, "peakTorque": 50, "velocity": 1},
        },
        {
            "ID": "q2",
            "parent": "j1",
            "child": "j2",
            "type": "prismatic",
            "poseParent": _pose((0, 0.02, 0.04), "y", -0.7),
            "poseChild": _pose((0, 0, 0.01)),
            "limits": {"positionLower": 0, "positionUpper": 0.1, "peakTorque": 80, "velocity": 1},
        },
    ],
}
EEF = {
    "header": {"ID": "E", "name": "tool"},
    "bodies": [
        _body(
            "e0",
            [
                _connector("flange", _pose((0, 0, 0.0), "x", math.pi), "f"),
                _connector("tcp", _pose((0.0, 0.01, 0.09)), "m", "eef"),
            ],
            collision=[
                {"type": "box", "parameters": {"x": 0.02, "y": 0.03, "z": 0.1}, "pose": _pose()}
            ],
        )
    ],
    "joints": [],
}


def _write(tmp_path: Path, modules, **top) -> Path:
    path = tmp_path / "modules.json"
    path.write_text(json.dumps({"modules": modules, **top}))
    return path


def _timor_tcp(q: np.ndarray) -> np.ndarray:
    """T_world_tcp by Timor's rule: world -> base connector is RX, connector -> body is the
    inverse of its pose, two mated connectors differ by RX; a joint is poseParent Rz/Tz
    poseChild."""
    inv = np.linalg.inv
    P = {k: np.array(v) for k, v in _poses().items()}
    motion1, motion2 = np.eye(4), np.eye(4)
    motion1[:3, :3] = np.array(_pose(axis="z", angle=q[0]))[:3, :3]
    motion2[2, 3] = q[1]
    T = RX @ inv(P["world"]) @ P["top"] @ RX @ inv(P["prox"])
    T = T @ P["q1p"] @ motion1 @ P["q1c"] @ P["q2p"] @ motion2 @ P["q2c"] @ P["dist"]
    return T @ RX @ inv(P["flange"]) @ P["tcp"]


def _poses():
    b, j, e = BASE["bodies"][0]["connectors"], JOINT, EEF["bodies"][0]["connectors"]
    return {
        "world": b[0]["pose"],
        "top": b[1]["pose"],
        "prox": j["bodies"][0]["connectors"][0]["pose"],
        "dist": j["bodies"][2]["connectors"][0]["pose"],
        "q1p": j["joints"][0]["poseParent"],
        "q1c": j["joints"][0]["poseChild"],
        "q2p": j["joints"][1]["poseParent"],
        "q2c": j["joints"][1]["poseChild"],
        "flange": e[0]["pose"],
        "tcp": e[1]["pose"],
    }


def test_imported_chain_has_timors_kinematics(tmp_path):
    result = import_modules(_write(tmp_path, [BASE, JOINT, EEF]))
    write_kit(result, tmp_path / "kit")
    library = load_library(tmp_path / "kit")
    assert [m.kind for m in library] == ["base", "joint", "end_effector"]
    assert library["J"].dof == 2 and library["J"].price == 900.0
    composition = Enumeration(library, 1, 2).parse("base-J-tool")
    robot = Robot.from_composition(composition)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(robot.lower, robot.upper)
        assert np.allclose(robot.tcp_pose(q), _timor_tcp(q), atol=1e-12)
    # masses and the collision shapes: a cylinder as it is, a sphere and a box enclosed
    assert sum(i.mass for i in robot.model.inertias) == pytest.approx(5.0)  # 5 bodies of 1 kg
    assert robot.model.inertias[1].mass == pytest.approx(1.0)  # the body between the joints
    radii = sorted(round(c.radius, 6) for m in library for c in m.collisions)
    assert radii == sorted([0.04, 0.04, 0.05, 0.04, round(math.hypot(0.02, 0.03) / 2, 6)])


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda s: s[1]["joints"][0].update(gearRatio=100.0), "gearRatio"),
        (lambda s: s[1]["joints"][0].update(motorInertia=1e-4), "motorInertia"),
        (lambda s: s[1]["joints"][0]["limits"].update(acceleration=3.0), "limits.acceleration"),
    ],
)
def test_unrepresentable_facts_are_errors_unless_dropped(tmp_path, change, field):
    modules = copy.deepcopy([BASE, JOINT, EEF])
    change(modules)
    path = _write(tmp_path, modules)
    with pytest.raises(KitImportError) as info:
        import_modules(path)
    (line,) = info.value.problems
    assert "module J (ID 21)" in line and f": {field}: " in line and f"--drop {field}" in line
    result = import_modules(path, drop=[field])
    assert len(result.dropped) == 1 and field in result.dropped[0]
    write_kit(result, tmp_path / "kit")
    assert field in (tmp_path / "kit" / "IMPORT.md").read_text()


@pytest.mark.parametrize(
    ("change", "phrase"),
    [
        (lambda s: s[1]["joints"][1].update(passive=True), "joints.q2.passive: a passive joint"),
        (lambda s: s[1]["joints"][1].update(type="spherical"), "joints.q2.type: 'spherical'"),
        (lambda s: s[1]["joints"][0]["limits"].update(peakTorque=math.inf), "peakTorque: infinite"),
        (lambda s: s[1]["bodies"][0].update(colour="red"), "bodies[0].colour: unknown body field"),
        (
            lambda s: s[1]["bodies"][1]["connectors"].append(_connector("x", _pose(), "m")),
            "3 connectors",
        ),
        (lambda s: s[1]["joints"][1].update(parent="j2", child="j1"), "joints.q2: its parent body"),
        (lambda s: s[1]["header"].update(name="no name", ID="9"), "header.name: neither the name"),
        (
            lambda s: s[1]["bodies"][1]["collision"][0].update(
                type="mesh", parameters={"file": "../x.stl"}
            ),
            "mesh paths must be relative and inside",
        ),
        (
            lambda s: s[1]["bodies"][0]["inertia"].__setitem__(2, [0, 0, 0.05]),
            "triangle inequality",
        ),
    ],
)
def test_bad_facts_are_one_line_each(tmp_path, change, phrase):
    modules = copy.deepcopy([BASE, JOINT, EEF])
    change(modules)
    with pytest.raises(KitImportError) as info:
        import_modules(_write(tmp_path, modules))
    assert len(info.value.problems) >= 1
    assert all("\n" not in line and "module" in line for line in info.value.problems)
    assert any(phrase in line for line in info.value.problems), info.value.problems


def test_collision_rule_of_the_set_is_a_fact(tmp_path):
    path = _write(tmp_path, [BASE, JOINT, EEF], ignore_collisions="rigid_via_joint")
    with pytest.raises(KitImportError, match="ignore_collisions: 'rigid_via_joint'"):
        import_modules(path)
    assert len(import_modules(path, drop=["ignore_collisions"]).dropped) == 1


def test_cli_import_modules(tmp_path):
    runner = CliRunner()
    path = _write(tmp_path, [BASE, JOINT, EEF])
    out = tmp_path / "kit"
    result = runner.invoke(app, ["import-modules", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "wrote 3 modules" in result.output and (out / "IMPORT.md").exists()
    modules = copy.deepcopy([BASE, JOINT, EEF])
    modules[1]["joints"][0]["gearRatio"] = 10.0
    modules[1]["joints"][1]["gearRatio"] = 10.0
    bad = runner.invoke(app, ["import-modules", str(_write(tmp_path, modules)), "-o", str(out)])
    assert bad.exit_code == 1
    errors = [line for line in bad.output.splitlines() if line.startswith("error: ")]
    assert len(errors) == 2 and all("gearRatio" in line for line in errors)


def test_enclosing_cylinder_holds_every_point():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(400, 3)) * [0.1, 0.02, 0.03] + [0.3, -0.1, 0.2]
    c = enclosing_cylinder(points)
    local = (np.linalg.inv(c.T_frame_cylinder) @ np.c_[points, np.ones(len(points))].T)[:3].T
    assert np.all(np.hypot(local[:, 0], local[:, 1]) <= c.radius + 1e-12)
    assert np.all(np.abs(local[:, 2]) <= c.length / 2 + 1e-12)
    assert c.length > 0.3  # along the long axis (0.1 standard deviation)


SDIST = Path(os.environ.get("SYNTH_TIMOR_SDIST", "/tmp/kits/timor_python-1.1.1.tar.gz"))


@pytest.mark.skipif(not SDIST.exists(), reason=f"Timor's sdist not at {SDIST}")
def test_shipped_kits_regenerate_from_the_sdist(tmp_path):
    import subprocess
    import sys

    script = Path(__file__).parents[1] / "scripts" / "import_timor_kits.py"
    subprocess.run(
        [sys.executable, str(script), str(SDIST), "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    for kit in ("improv", "timor_primitives"):
        shipped = shipped_libraries_root() / kit
        for path in sorted((tmp_path / kit).rglob("*")):
            if path.is_file():
                assert (
                    path.read_bytes() == (shipped / path.relative_to(tmp_path / kit)).read_bytes()
                ), path
