"""Assembly: every composition's URDF loads in Pinocchio and yourdfpy, with the same FK."""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin
import yourdfpy
from lxml import etree

from synth.model.assembly import assemble_urdf
from synth.model.composition import parse_composition
from synth.physics.robot import Robot
from tests.utils import random_compositions, yourdfpy_tcp


def test_every_module_assembles(library):
    """Each module in a composition with the others: loads in Pinocchio and yourdfpy."""
    names = ["B-J1-L1-J2-L2-EE1", "B-J2-L3-J1-L1-EE2"]
    for name in names:
        urdf = assemble_urdf(parse_composition(name, library))
        model = pin.buildModelFromXML(urdf)
        robot = yourdfpy.URDF.load(io.StringIO(urdf), load_meshes=False)
        assert model.nq == 3 == len(robot.actuated_joint_names)
    used = {m for name in names for m in name.split("-")}
    assert used == set(library.modules)


def test_urdf_is_plain_urdf(library):
    urdf = assemble_urdf(parse_composition("B-J1-L1-J1-L3-EE2", library))
    root = etree.fromstring(urdf.encode())
    assert root.tag == "robot" and root.get("name") == "B-J1-L1-J1-L3-EE2"
    assert {child.tag for child in root} <= {"link", "joint"}
    assert "${" not in urdf and "capsule" not in urdf
    names = [e.get("name") for e in root if e.tag in ("link", "joint")]
    assert len(names) == len(set(names))
    assert root.find("link[@name='tcp']") is not None


def test_pinocchio_fk_equals_yourdfpy_fk(library):
    """On random compositions and joint values, two URDF consumers agree on T_base_tcp."""
    rng = np.random.default_rng(7)
    for composition in random_compositions(library, 25, seed=11):
        robot = Robot.from_composition(composition)
        names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
        for _ in range(3):
            q = rng.uniform(robot.lower, robot.upper)
            expected = yourdfpy_tcp(robot.urdf, names, q)
            assert np.allclose(robot.tcp_pose(q), expected, atol=1e-10), composition.name


def test_the_model_without_shapes_equals_the_whole_urdfs(library):
    """Robots are built from the URDF without visual and collision elements: Pinocchio's
    model (joints, limits, inertias, frames, names) equals the whole URDF's."""
    for composition in random_compositions(library, 25, seed=8, min_dof=1, max_dof=7):
        robot = Robot.from_composition(composition)
        whole = pin.buildModelFromXML(assemble_urdf(composition))
        assert robot.model == whole
        assert robot.urdf == assemble_urdf(composition)
        assert "<collision>" not in assemble_urdf(composition, shapes=False)
        assert "<visual>" not in assemble_urdf(composition, shapes=False)
