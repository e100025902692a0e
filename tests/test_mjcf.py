"""MJCF export: MuJoCo's FK of the exported MJCF against Pinocchio's FK of the URDF."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.exceptions import MissingExtraError
from synth.physics.robot import Robot
from tests.utils import random_compositions

mujoco = pytest.importorskip("mujoco")

from synth.io.mjcf import export_mjcf  # noqa: E402


def _mujoco_tcp(model, data, robot: Robot, q: np.ndarray) -> np.ndarray:
    """The tcp body's position by MuJoCo's FK, joints set by name."""
    for j in range(1, robot.model.njoints):
        data.qpos[model.joint(robot.model.names[j]).qposadr[0]] = q[j - 1]
    mujoco.mj_kinematics(model, data)
    return data.body("tcp").xpos.copy()


def test_round_trip_fk_and_masses_on_100_compositions(library):
    rng = np.random.default_rng(11)
    worst = 0.0
    for composition in random_compositions(library, 100, seed=5):
        robot = Robot.from_composition(composition)
        model = mujoco.MjModel.from_xml_string(export_mjcf(composition))
        data = mujoco.MjData(model)
        assert model.nq == robot.nq
        for _ in range(3):
            q = rng.uniform(robot.lower, robot.upper)
            worst = max(
                worst,
                float(np.abs(_mujoco_tcp(model, data, robot, q) - robot.tcp_position(q)).max()),
            )
        pin_mass = sum(inertia.mass for inertia in robot.model.inertias)
        assert model.body_mass.sum() == pytest.approx(pin_mass, rel=1e-9)
        for j in range(1, robot.model.njoints):
            low, high = model.joint(robot.model.names[j]).range
            assert low == pytest.approx(robot.lower[j - 1], abs=1e-5)
            assert high == pytest.approx(robot.upper[j - 1], abs=1e-5)
    assert worst <= 1e-9


def test_visuals_are_kept_and_do_not_collide(library):
    composition = random_compositions(library, 1, seed=2)[0]
    model = mujoco.MjModel.from_xml_string(export_mjcf(composition))
    visual = [g for g in range(model.ngeom) if model.geom_group[g] == 1]
    colliding = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    # Each paper module has one collision cylinder and at least one visual.
    assert len(colliding) == len(composition.modules)
    assert len(visual) >= len(composition.modules)
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in visual)


def test_missing_mujoco_names_the_extra(library, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    composition = random_compositions(library, 1, seed=3)[0]
    with pytest.raises(MissingExtraError, match=r"pip install 'synth\[mjcf\]'"):
        export_mjcf(composition)


def test_cli_export_mjcf(tmp_path):
    runner = CliRunner()
    target = tmp_path / "r.xml"
    result = runner.invoke(
        app, ["export", "B-J1-L1-J1-L3-EE2", "--format", "mjcf", "-o", str(target)]
    )
    assert result.exit_code == 0, result.output
    model = mujoco.MjModel.from_xml_path(str(target))
    assert model.nq == 3 and model.body("tcp") is not None
    bad = runner.invoke(app, ["export", "B-J1-L1-J1-L3-EE2", "--format", "sdf", "-o", str(target)])
    assert bad.exit_code == 1
    assert bad.output.strip().splitlines() == [
        "error: --format 'sdf': valid formats are urdf and mjcf"
    ]
