"""The kinematics stage's faster paths give what the slower ones gave, bit for bit.

Each fast path is compared with a second implementation: the batched FK with the joint step
it replaced (one numpy call per product), the batched check of IK solutions with
:func:`synth.physics.ik.verify` one solution at a time and the greedy ``distinct`` loop, the
model without masses with :class:`~synth.physics.robot.Robot`'s model.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.library import load_library, shipped_libraries_root
from synth.model.module import _zeros
from synth.model.targets import IKSettings, Target
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.ik import distinct, first_distinct, verify, verify_many
from synth.physics.robot import KinematicModel, Robot
from tests.utils import LIBM_ONLY, numpy_trig_is_libm, random_compositions


def _reference_walk(batch: ChainBatch, q: np.ndarray):
    """The batched FK as it was computed before (joint origins, axes, R_tcp, p_tcp)."""
    n, M = batch.n, q.shape[1]
    revolute, sliding = (~batch.prismatic).astype(float), batch.prismatic.astype(float)
    R = np.broadcast_to(batch.R[0], (3, 3, M)).copy()
    p = np.broadcast_to(batch.p[0], (3, M)).copy()
    origins, axes, child_R, child_p = [], [], [], []
    for i in range(n):
        origins.append(p.copy())
        axes.append(R[:, 2].copy())
        angle = q[i] * revolute[i]
        c, s = np.cos(angle), np.sin(angle)
        x = R[:, 0] * c
        x += R[:, 1] * s
        y = R[:, 1] * c
        y -= R[:, 0] * s
        R[:, 0], R[:, 1] = x, y
        p += R[:, 2] * (q[i] * sliding[i])
        child_R.append(R.copy())
        child_p.append(p.copy())
        Rf, pf = batch.R[i + 1], batch.p[i + 1]
        t = R[:, 0] * pf[0]
        t += R[:, 1] * pf[1]
        t += R[:, 2] * pf[2]
        turned = R[:, 0:1] * Rf[0][None]
        turned += R[:, 1:2] * Rf[1][None]
        turned += R[:, 2:3] * Rf[2][None]
        R, p = turned, p + t
    return np.array(origins), np.array(axes), R, p, np.array(child_R), np.array(child_p)


def _batch(library, count: int, dof: int, repeat: int, seed: int):
    specs = [
        ChainSpec.from_composition(c)
        for c in random_compositions(library, count, seed=seed, min_dof=dof, max_dof=dof)
    ]
    batch = ChainBatch.stack(specs, repeat=repeat)
    rng = np.random.default_rng(seed)
    q = rng.uniform(batch.lower, batch.upper)
    q[:, ::7] = batch.lower[:, ::7]  # some joints at their limits, some at zero
    q[:, 3::11] = 0.0
    return batch, q


def test_batched_fk_equals_the_step_it_replaced_bit_for_bit(library):
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    for dof, seed in ((2, 1), (5, 2), (6, 3), (7, 4)):
        batch, q = _batch(library, 12, dof, 5, seed)
        origins, axes, R_tcp, p_tcp, child_R, child_p = _reference_walk(batch, q)
        p, o, a = batch.forward(q)
        R2, p2, o2, a2 = batch.pose(q)
        for ours, theirs in ((p, p_tcp), (o, origins), (a, axes), (R2, R_tcp), (p2, p_tcp)):
            assert ours.tobytes() == np.ascontiguousarray(theirs).tobytes()
        assert o2.tobytes() == origins.tobytes() and a2.tobytes() == axes.tobytes()
        rotations, frame_origins = batch.frames(q)
        assert rotations.tobytes() == child_R.tobytes()
        assert frame_origins.tobytes() == child_p.tobytes()


def test_one_chain_batch_takes_any_number_of_configurations(library):
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    batch, _ = _batch(library, 1, 6, 1, 5)
    Q = np.random.default_rng(5).uniform(batch.lower[:, 0], batch.upper[:, 0], size=(9, 6)).T
    _, _, R_tcp, p_tcp, child_R, _ = _reference_walk(batch, Q)
    assert batch.forward(Q)[0].tobytes() == p_tcp.tobytes()
    assert batch.pose(Q)[0].tobytes() == R_tcp.tobytes()
    assert batch.frames(Q)[0].tobytes() == child_R.tobytes()


def test_verify_many_equals_verify_one_at_a_time(library):
    rng = np.random.default_rng(11)
    settings = IKSettings(tolerance=1e-2, orientation_tolerance=0.3)
    for composition in random_compositions(library, 6, seed=12, min_dof=3, max_dof=7):
        robot = Robot.from_composition(composition)
        skeleton = KinematicModel(composition)
        for oriented in (False, True):
            q0 = rng.uniform(robot.lower, robot.upper)
            T = robot.tcp_pose(q0)
            target = Target(T[:3, 3], T[:3, :3] if oriented else None)
            far = rng.uniform(robot.lower - 0.05, robot.upper + 0.05, size=(30, robot.nq))
            near = q0 + rng.uniform(-0.01, 0.01, size=(30, robot.nq))  # both outcomes
            Q = np.vstack([far, near, q0])
            expected = [verify(robot, target, q, settings)[0] for q in Q]
            assert True in expected and False in expected
            assert verify_many(robot, target, Q, settings).tolist() == expected
            assert verify_many(skeleton, target, Q, settings).tolist() == expected


def test_verify_many_sees_both_outcomes(library):
    composition = random_compositions(library, 1, seed=4, min_dof=6, max_dof=6)[0]
    robot = Robot.from_composition(composition)
    q = (robot.lower + robot.upper) / 2
    target = Target(robot.tcp_position(q), None)
    settings = IKSettings(tolerance=1e-9)
    outside = q.copy()
    outside[0] = robot.upper[0] + 1.0
    moved = q + 0.1 * (robot.upper - robot.lower)
    assert verify_many(robot, target, np.array([q, moved, outside]), settings).tolist() == [
        True,
        False,
        False,
    ]


def test_first_distinct_equals_the_greedy_loop():
    rng = np.random.default_rng(3)
    for _ in range(200):
        k, n = int(rng.integers(1, 12)), int(rng.integers(1, 8))
        Q = rng.uniform(-1, 1, size=(k, n))
        Q[rng.integers(0, k, size=k // 2)] = Q[0] + rng.uniform(-2e-3, 2e-3, size=n)
        ok = rng.random(k) < 0.7
        limit = int(rng.integers(1, 6))
        kept: list[np.ndarray] = []
        rows = []
        for i, q in enumerate(Q):
            if ok[i] and distinct(kept, q):
                kept.append(q)
                rows.append(i)
            if len(kept) >= limit:
                break
        assert first_distinct(Q, ok, limit) == rows


def test_kinematic_model_is_the_robots_without_masses(library):
    rng = np.random.default_rng(6)
    for composition in random_compositions(library, 10, seed=7, min_dof=1, max_dof=7):
        robot, skeleton = Robot.from_composition(composition), KinematicModel(composition)
        full, bare = robot.model, skeleton.model
        assert [f.name for f in bare.frames] == [f.name for f in full.frames]
        pairs = zip(full.frames, bare.frames, strict=True)
        assert all(a.placement == b.placement for a, b in pairs)
        assert list(bare.jointPlacements) == list(full.jointPlacements)
        assert np.array_equal(skeleton.lower, robot.lower)
        assert np.array_equal(skeleton.upper, robot.upper)
        assert skeleton.tcp_frame == robot.tcp_frame
        assert all(i.mass == 0.0 for i in bare.inertias) and robot.model.inertias[1].mass > 0
        for q in rng.uniform(robot.lower, robot.upper, size=(5, robot.nq)):
            pin.forwardKinematics(bare, skeleton.data, q)
            ours = pin.updateFramePlacement(bare, skeleton.data, skeleton.tcp_frame)
            assert ours.homogeneous.tobytes() == robot.tcp_pose(q).tobytes()


def test_models_without_zero_origins_equal_the_whole_urdfs_of_every_kit():
    """The model's URDF drops ``rpy="0 0 0"`` and origins of ``xyz="0 0 0"`` alone (urdfdom's
    defaults): Pinocchio's model still equals the whole URDF's, for each shipped kit."""
    for kit in ("paper", "improv", "timor_primitives"):
        library = load_library(shipped_libraries_root() / kit)
        enumeration = Enumeration(library, 1, 7)
        rng = np.random.default_rng(4)
        for k in rng.integers(1, len(enumeration) + 1, 15):
            composition = enumeration.at(int(k))
            text = assemble_urdf(composition, shapes=False)
            assert 'rpy="0 0 0"' not in text
            whole = pin.buildModelFromXML(assemble_urdf(composition))
            assert Robot.from_composition(composition).model == whole


def test_only_positive_zero_origins_are_dropped():
    assert _zeros("0 0 0") and _zeros("0.0 0e0 +0")
    assert (
        not _zeros("-0 0 0") and not _zeros("0 0 1e-300") and not _zeros("0 0") and not _zeros(None)
    )
