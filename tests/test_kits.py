"""The imported kits (IMPROV, Timor's geometric primitives): every module loads, every sampled
composition loads in Pinocchio and yourdfpy with equal FK, the batched chain kinematics agree,
and MuJoCo compiles the MJCF export of 100 random compositions with the same FK."""

from __future__ import annotations

import numpy as np
import pytest

from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.library import ModuleLibrary, load_library, shipped_libraries_root
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.robot import Robot
from tests.utils import yourdfpy_tcp

KITS = ("improv", "timor_primitives")


@pytest.fixture(scope="module", params=KITS)
def kit(request: pytest.FixtureRequest) -> ModuleLibrary:
    return load_library(shipped_libraries_root() / request.param)


def _sample(library: ModuleLibrary, count: int, seed: int):
    enumeration = Enumeration(library, 1, 6)
    rng = np.random.default_rng(seed)
    return [enumeration.at(int(k)) for k in rng.integers(1, len(enumeration) + 1, size=count)]


def test_every_module_is_used_and_the_names_parse_back(kit):
    enumeration = Enumeration(kit, 1, 6)
    compositions = _sample(kit, 200, seed=1)
    for c in compositions[:50]:
        assert enumeration.parse(c.name).index == c.index
    used = {m.name for c in compositions for m in c.modules}
    assert used == set(kit.modules)  # every module fits somewhere
    assert {m.dof for m in kit.joints} <= {1, 2}


def test_pinocchio_yourdfpy_and_the_batched_chain_agree(kit):
    rng = np.random.default_rng(4)
    for composition in _sample(kit, 20, seed=2):
        robot = Robot.from_composition(composition)
        assert robot.nq == composition.dof
        urdf = assemble_urdf(composition)
        names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
        spec = ChainSpec.from_composition(composition)
        q = rng.uniform(robot.lower, robot.upper, size=(4, robot.nq))
        p_batch, _, _ = ChainBatch.stack([spec], repeat=4).forward(q.T)
        for m in range(4):
            p = robot.tcp_position(q[m])
            assert np.allclose(yourdfpy_tcp(urdf, names, q[m])[:3, 3], p, atol=1e-12)
            assert np.allclose(p_batch[:, m], p, atol=1e-12)
        assert robot.bodies and len(robot.bodies) == sum(
            len(m.collisions) for m in composition.modules
        )


def test_mjcf_round_trip_on_100_compositions(kit):
    mujoco = pytest.importorskip("mujoco")
    from synth.io.mjcf import export_mjcf

    rng = np.random.default_rng(12)
    worst = 0.0
    for composition in _sample(kit, 100, seed=3):
        robot = Robot.from_composition(composition)
        model = mujoco.MjModel.from_xml_string(export_mjcf(composition))
        data = mujoco.MjData(model)
        assert model.nq == robot.nq
        for _ in range(2):
            q = rng.uniform(robot.lower, robot.upper)
            for j in range(1, robot.model.njoints):
                data.qpos[model.joint(robot.model.names[j]).qposadr[0]] = q[j - 1]
            mujoco.mj_kinematics(model, data)
            worst = max(worst, float(np.abs(data.body("tcp").xpos - robot.tcp_position(q)).max()))
        pin_mass = sum(inertia.mass for inertia in robot.model.inertias)
        # MuJoCo's writer prints 6 significant digits (the primitives' masses have 12): each
        # mass within 5e-6 relative, so their sum too
        assert model.body_mass.sum() == pytest.approx(pin_mass, rel=5e-6)
    assert worst <= 1e-9
