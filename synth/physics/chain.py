"""Batched serial-chain kinematics: forward kinematics and TCP Jacobians of many chains at once.

A :class:`ChainBatch` holds M chains with the same number n of joints, built from module specs
(no URDF, no Pinocchio), in a structure-of-arrays layout with the batch on the last axis. Each
joint is brought to turn about (or slide along) its local z axis by folding a constant rotation
into the neighbouring fixed transforms, so one joint step costs a few vector operations.
This is the kinematics of the IK screen (:func:`synth.physics.ik.solve_batch`); every solution it
finds is verified on the composition's URDF with Pinocchio, and tests compare the two.

Frames: positions are in the base frame [m]; ``q`` in [rad] (revolute) or [m] (prismatic).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.composition import Composition
from synth.model.module import JointSpec, ModuleSpec


def _z_to_axis(axis: Sequence[float]) -> np.ndarray:
    """A rotation Q (3x3) with Q @ e_z = axis (unit)."""
    a = np.asarray(axis, dtype=float)
    v = np.array([-a[1], a[0], 0.0])  # e_z x a
    s, c = float(np.linalg.norm(v)), float(a[2])
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + K + (K @ K) * ((1.0 - c) / (s * s))


@functools.lru_cache(maxsize=1024)
def _pieces(spec: ModuleSpec) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """The fixed transforms before each joint, each joint frame z-aligned (in -> joint 1,
    joint 1 child -> joint 2, ...), and the last joint's child -> out (in -> out without
    a joint)."""
    heads = []
    before = np.eye(4)  # the previous joint's z-alignment, undone on its child side
    for joint, segment in zip(spec.joints, spec.segments, strict=False):
        Q = np.eye(4)
        Q[:3, :3] = _z_to_axis(joint.axis)
        heads.append(before.T @ segment @ Q)
        before = Q
    return tuple(heads), before.T @ spec.segments[-1]


_Partial = tuple[tuple[np.ndarray, ...], np.ndarray, tuple[JointSpec, ...]]
"""A chain built up to some module: (fixed transforms so far, the transform from the last
joint's child frame (or the base) to the module's out frame, the joints so far)."""


def _extend(partial: _Partial, spec: ModuleSpec) -> _Partial:
    """The partial chain with one more module."""
    fixed, T, joints = partial
    heads, tail = _pieces(spec)
    for head, joint in zip(heads, spec.joints, strict=True):
        fixed, T, joints = (*fixed, T @ head), np.eye(4), (*joints, joint)
    return fixed, T @ tail, joints


@functools.lru_cache(maxsize=4096)
def _prefix(modules: tuple[ModuleSpec, ...]) -> _Partial:
    """The partial chain of a sequence of modules (cached, so prefixes are built once)."""
    if not modules:
        return (), np.eye(4), ()
    return _extend(_prefix(modules[:-1]), modules[-1])


@dataclass(frozen=True)
class ChainSpec:
    """One composition as a chain of z-axis joints between fixed transforms.

    Attributes:
        fixed: (n+1, 4, 4): base -> joint 1 frame, joint i child -> joint i+1 frame, ...,
            joint n child -> TCP.
        prismatic: (n,) True for prismatic joints.
        lower: (n,) lower limits [rad | m].
        upper: (n,) upper limits [rad | m].
    """

    fixed: np.ndarray
    prismatic: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_composition(cls, composition: Composition) -> ChainSpec:
        """The chain of a composition (its prefix without the last module is cached: the
        enumeration's neighbours share it)."""
        *modules, last = composition.modules
        fixed, T, joints = _extend(_prefix(tuple(modules)), last)
        return cls(
            np.array((*fixed, T)),
            np.array([j.type == "prismatic" for j in joints], dtype=bool),
            np.array([j.lower for j in joints], dtype=float),
            np.array([j.upper for j in joints], dtype=float),
        )

    @property
    def n(self) -> int:
        return len(self.prismatic)


class ChainBatch:
    """M chains of n joints in structure-of-arrays layout (batch on the last axis).

    Attributes:
        n: Joints per chain.
        size: M.
        R: (n+1, 3, 3, M) rotations of the fixed transforms.
        p: (n+1, 3, M) translations of the fixed transforms [m].
        prismatic: (n, M) bool.
        lower: (n, M), upper: (n, M) joint limits.
    """

    def __init__(
        self,
        R: np.ndarray,
        p: np.ndarray,
        prismatic: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ):
        self.R, self.p = R, p
        self.prismatic, self.lower, self.upper = prismatic, lower, upper
        self.n = prismatic.shape[0]
        self.size = prismatic.shape[1]

    @classmethod
    def stack(cls, chains: Sequence[ChainSpec], repeat: int | Sequence[int] = 1) -> ChainBatch:
        """A batch of the given chains (same n), each repeated ``repeat`` times in a row (or
        chain k ``repeat[k]`` times)."""
        fixed = np.repeat(np.stack([c.fixed for c in chains]), repeat, axis=0)  # (M, n+1, 4, 4)
        R = np.ascontiguousarray(fixed[:, :, :3, :3].transpose(1, 2, 3, 0))
        p = np.ascontiguousarray(fixed[:, :, :3, 3].transpose(1, 2, 0))
        pris = np.repeat(np.stack([c.prismatic for c in chains]), repeat, axis=0).T.copy()
        lower = np.repeat(np.stack([c.lower for c in chains]), repeat, axis=0).T.copy()
        upper = np.repeat(np.stack([c.upper for c in chains]), repeat, axis=0).T.copy()
        return cls(R, p, pris, lower, upper)

    def take(self, index: np.ndarray) -> ChainBatch:
        """The sub-batch of the chains at ``index``."""
        return ChainBatch(
            self.R[..., index],
            self.p[..., index],
            self.prismatic[:, index],
            self.lower[:, index],
            self.upper[:, index],
        )

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """FK of every chain with the TCP's rotation (as :meth:`forward`).

        Returns:
            R_tcp (3, 3, M), p_tcp (3, M), joint origins (n, 3, M), joint axes (n, 3, M), all in
            the base frame.
        """
        return self._walk(q, tcp_rotation=True)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """FK of every chain.

        Args:
            q: (n, M) joint positions (a batch of one chain takes any M).

        Returns:
            p_tcp (3, M), joint origins (n, 3, M), joint axes (n, 3, M), all in the base frame.
        """
        _, p, origins, axes = self._walk(q, tcp_rotation=False)
        return p, origins, axes

    def _walk(
        self, q: np.ndarray, *, tcp_rotation: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The joint frames from the base to the TCP: (R_tcp or the last joint's child
        rotation when not ``tcp_rotation``, p_tcp, joint origins, joint axes), walked in a
        compiled loop (:func:`synth.physics.kernels.walk`: each joint turned about, or slid
        along, its z axis, then the fixed transform after it; ``math``'s cosines and sines)."""
        from synth.physics import kernels

        n, M = self.n, q.shape[1]
        R = np.empty((3, 3, M))
        origins = np.empty((n + 1, 3, M))  # the last one is the TCP's position
        axes = np.empty((n, 3, M))
        q = np.asarray(q, dtype=float)
        kernels.walk(q, *self._kinds, self.R, self.p, tcp_rotation, R, origins, axes)
        return R, origins[n], origins[:n], axes

    def angular_jacobian(self, axes: np.ndarray) -> np.ndarray:
        """Angular velocity columns d omega / d q_i (base frame), shape (n, 3, M): a revolute
        joint's axis, zero for a prismatic one (``axes`` from :meth:`forward` or :meth:`pose`)."""
        return np.where(self.prismatic[:, None, :], 0.0, axes)

    @functools.cached_property
    def first(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The first chain as the single-chain kernels take it (``kernels._chain_at``): 1.0
        for its revolute joints (n,), 1.0 for its prismatic ones (n,), R (n+1, 3, 3) and
        p (n+1, 3), contiguous."""
        revolute, sliding = (np.ascontiguousarray(k[:, 0]) for k in self._kinds)
        return (
            revolute,
            sliding,
            np.ascontiguousarray(self.R[..., 0]),
            np.ascontiguousarray(self.p[..., 0]),
        )

    @functools.cached_property
    def _kinds(self) -> tuple[np.ndarray, np.ndarray]:
        """(1.0 for revolute joints, 1.0 for prismatic ones), (n, M) each."""
        return (~self.prismatic).astype(float), self.prismatic.astype(float)

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The child frame of every joint (the frame its next body moves with), batched.

        Args:
            q: (n, M) joint positions.

        Returns:
            R (n, 3, 3, M) rotations and p (n, 3, M) origins [m] in the base frame: joint i's
            frame turned by (or slid along z by) q_i. The walk is a compiled loop
            (:func:`synth.physics.kernels.frames`, the same operations as
            :func:`~synth.physics.kernels.walk`, ``math``'s cosines and sines).
        """
        from synth.physics import kernels

        n, M = self.n, q.shape[1]
        rotations = np.empty((n, 3, 3, M))
        origins = np.empty((n, 3, M))
        q = np.asarray(q, dtype=float)
        kernels.frames(q, *self._kinds, self.R, self.p, rotations, origins)
        return rotations, origins

    def jacobian(self, p_tcp: np.ndarray, origins: np.ndarray, axes: np.ndarray) -> np.ndarray:
        """Position Jacobian columns d p_tcp / d q_i, shape (n, 3, M), from :meth:`forward`."""
        r = p_tcp[None] - origins
        cross = np.stack(
            [
                axes[:, 1] * r[:, 2] - axes[:, 2] * r[:, 1],
                axes[:, 2] * r[:, 0] - axes[:, 0] * r[:, 2],
                axes[:, 0] * r[:, 1] - axes[:, 1] * r[:, 0],
            ],
            axis=1,
        )
        return np.where(self.prismatic[:, None, :], axes, cross)

    def levers(self, q: np.ndarray) -> np.ndarray:
        """|p_tcp - o_i| [m] for configurations q (n, M), shape (n, M)."""
        p_tcp, origins, _ = self.forward(q)
        return np.sqrt(((p_tcp[None] - origins) ** 2).sum(axis=1))
