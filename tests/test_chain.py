"""The batched chain kinematics equal Pinocchio's on the same compositions."""

from __future__ import annotations

import numpy as np
import pytest

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.robot import Robot
from tests.utils import LIBM_ONLY, numpy_trig_is_libm, random_compositions


def test_batched_fk_and_jacobian_equal_pinocchio(library):
    rng = np.random.default_rng(8)
    compositions = random_compositions(library, 8, seed=9, min_dof=6, max_dof=6)
    specs = [ChainSpec.from_composition(c) for c in compositions]
    batch = ChainBatch.stack(specs, repeat=3)
    q = np.concatenate([rng.uniform(s.lower, s.upper, size=(3, s.n)) for s in specs]).T
    p_tcp, origins, axes = batch.forward(q)
    J = batch.jacobian(p_tcp, origins, axes)
    for m in range(batch.size):
        robot = Robot.from_composition(compositions[m // 3])
        assert np.allclose(p_tcp[:, m], robot.tcp_position(q[:, m]), atol=1e-12)
        assert np.allclose(J[:, :, m].T, robot.jacobian(q[:, m])[:3], atol=1e-12)
        revolute = ~robot.prismatic  # a prismatic joint's origin slides with it in Pinocchio
        levers = batch.take(np.array([m])).levers(q[:, m : m + 1])[:, 0]
        assert np.allclose(levers[revolute], robot.levers(q[:, m])[revolute], atol=1e-12)


def _reference_walk(batch: ChainBatch, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """The joint frames as two separate products a joint (R pf summed over R's columns in
    order, then R Rf): (R_tcp, p_tcp, joint origins, joint axes, every joint's child frame)."""
    n = batch.n
    R = batch.R[0].copy()
    p = batch.p[0].copy()
    c, s = np.cos(q * ~batch.prismatic), np.sin(q * ~batch.prismatic)
    slide = q * batch.prismatic
    origins, axes, frames = [], [], []
    for i in range(n):
        origins.append(p.copy())
        axes.append(R[:, 2].copy())
        x, y = R[:, 0].copy(), R[:, 1].copy()
        R[:, 0], R[:, 1] = x * c[i] + y * s[i], y * c[i] - x * s[i]
        p = p + R[:, 2] * slide[i]
        frames.append((R.copy(), p.copy()))
        p = p + (R * batch.p[i + 1][None]).sum(axis=1)
        R = np.einsum("ijm,jkm->ikm", R, batch.R[i + 1])
    return R, p, np.array(origins), np.array(axes), frames


def test_the_compiled_walks_give_the_separate_products_bit_for_bit(library):
    if not numpy_trig_is_libm():
        pytest.skip(LIBM_ONLY)
    rng = np.random.default_rng(3)
    for dof in (3, 6, 7):
        compositions = random_compositions(library, 6, seed=dof, min_dof=dof, max_dof=dof)
        specs = [ChainSpec.from_composition(c) for c in compositions]
        batch = ChainBatch.stack(specs, repeat=5)
        q = np.concatenate([rng.uniform(s.lower, s.upper, size=(5, s.n)) for s in specs]).T
        q[rng.random(q.shape) < 0.2] = 0.0  # signed zeros through the turns and slides
        q[rng.random(q.shape) < 0.1] = -0.0
        keep = rng.random(batch.size) < 0.6
        for sub, Q in ((batch, q), (batch.take(keep), q[:, keep])):
            R_ref, p_ref, origins_ref, axes_ref, frames_ref = _reference_walk(sub, Q)
            R_tcp, p_tcp, origins, axes = sub.pose(Q)
            p_fwd, origins_fwd, axes_fwd = sub.forward(Q)
            rotations, frame_origins = sub.frames(Q)
            for a, b in (
                (R_tcp, R_ref),
                (p_tcp, p_ref),
                (p_fwd, p_ref),
                (origins, origins_ref),
                (origins_fwd, origins_ref),
                (axes, axes_ref),
                (axes_fwd, axes_ref),
                (rotations, np.array([f[0] for f in frames_ref])),
                (frame_origins, np.array([f[1] for f in frames_ref])),
            ):
                assert a.tobytes() == b.tobytes()
