"""Lower bounds on the payload torques of a chain's first two joints over a target's whole
solution set: a necessary condition checked before the load-aware search.

With the TCP at a target p and a wrench ``F = (f, n)`` on it (base axes), joint i's torque is
``tau_i = -(z_i . ((p - o_i) x f) + z_i . n)`` for a revolute joint and ``-z_i . f`` for a
prismatic one (:meth:`~synth.physics.chain.ChainBatch.payload_torques`; ``z_i``, ``o_i`` its
axis and origin). Only the joints before joint i move its frame, so:

* **Joint 1.** Its frame is fixed in the base: ``tau_1`` is the same in every configuration
  whose TCP is at p.
* **Joint 2.** Its frame moves with ``q_1`` alone. Joint 1's range is cut into
  :data:`CELLS` cells of half-width ``delta``. At a cell's centre ``q_c`` the torque
  ``tau_2(q_c)`` is exact; within the cell it changes by at most ``L delta``: for a revolute
  joint 1, turning by ``dq`` about its axis moves p (in the turning frame) by at most
  ``rho dq`` (``rho`` its distance from the axis) and turns f and n by ``dq`` (their parts
  across the axis, ``f_xy``, ``n_xy``, change by at most ``|f_xy| dq``, ``|n_xy| dq``), so
  ``L = rho |f| + (|p - o_1| + |o_2 - o_1|) |f_xy| + |n_xy|``; for a prismatic joint 1, p
  moves by ``dq`` along the axis and ``L = |f|``. A cell can hold a solution only if p lies
  within the tolerance (plus how far p moves within the cell) of the workspace bounds of the
  chain from joint 2 on (:class:`~synth.physics.workspace.WorkspaceBounds`, in joint 2's
  frame at ``q_c``). The bound is the least ``|tau_2(q_c)| - L delta`` over those cells.

The TCP need only be within the IK tolerance ``e`` of p: every bound is lowered by
``|f| e`` (moving the point by ``e`` changes ``(p - o) x f`` by at most ``|f| e``). Where
no cell can hold a solution the bound claims nothing (0). Frames: as in
:class:`~synth.physics.chain.ChainBatch`, every joint about (or along) its local z.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.torques import LIMIT_RTOL
from synth.physics.workspace import WorkspaceBounds

CELLS = 256
"""Cells of joint 1's range for joint 2's bound (at 3 m and 50 N, ``L delta`` is about
2 N m for a full turn; 1024 cells catch 3 % more of the paper's static rejections at four
times the cost)."""


def _rotate_z(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``Rz(angle)^T v``: v (3, M) seen from a frame turned by angle (K, M); (3, K, M)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = v[0][None], v[1][None], v[2][None]
    return np.stack([c * x + s * y, c * y - s * x, np.broadcast_to(z, angle.shape)])


def _torque(y: np.ndarray, g: np.ndarray, m: np.ndarray, prismatic: np.ndarray) -> np.ndarray:
    """``|z . (y x g) + z . m|`` (revolute) or ``|z . g|`` (prismatic) in a joint's frame."""
    revolute = y[0] * g[1] - y[1] * g[0] + m[2]
    return np.abs(np.where(prismatic, g[2], revolute))


def torque_floors(
    batch: ChainBatch,
    point: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    tolerance: float,
) -> np.ndarray:
    """Lower bounds [N m | N] on ``|tau_1|`` and ``|tau_2|`` over every configuration within
    the limits whose TCP is within ``tolerance`` [m] of ``point`` (base frame), shape (2, M)
    (joint 2's row 0 for chains of one joint)."""
    f_abs = float(np.linalg.norm(force))
    R0, p0 = batch.R[0], batch.p[0]
    x = np.einsum("jim,j->im", R0, point) - np.einsum("jim,jm->im", R0, p0)  # joint 1 frame
    f1 = np.einsum("jim,j->im", R0, force)
    n1 = np.einsum("jim,j->im", R0, moment)
    floors = np.zeros((2, batch.size))
    floors[0] = _torque(x, f1, n1, batch.prismatic[0])
    floors[0] -= np.where(batch.prismatic[0], 0.0, f_abs * tolerance)
    if batch.n >= 2:
        floors[1] = _joint_2(batch, x, f1, n1, f_abs, tolerance)
    return np.maximum(floors, 0.0)


def _joint_2(
    batch: ChainBatch,
    x: np.ndarray,
    f1: np.ndarray,
    n1: np.ndarray,
    f_abs: float,
    tolerance: float,
) -> np.ndarray:
    """Joint 2's bound (module docstring) from the target x, force f1 and moment n1 in joint
    1's frame, (3, M) each."""
    lower, upper, sliding = batch.lower[0], batch.upper[0], batch.prismatic[0]
    delta = (upper - lower) / (2.0 * CELLS)  # (M,)
    q = lower[None] + (2.0 * np.arange(CELLS)[:, None] + 1.0) * delta[None]  # (K, M)
    turn = np.where(sliding[None], 0.0, q)
    x_c = _rotate_z(x, turn)
    x_c[2] -= np.where(sliding[None], q, 0.0)
    f_c, n_c = _rotate_z(f1, turn), _rotate_z(n1, turn)
    R1, p1 = batch.R[1], batch.p[1]
    d = x_c - p1[:, None]
    y = np.einsum("jim,jkm->ikm", R1, d)
    g = np.einsum("jim,jkm->ikm", R1, f_c)
    m = np.einsum("jim,jkm->ikm", R1, n_c)
    tau = _torque(y, g, m, batch.prismatic[1][None])
    rho = np.hypot(x[0], x[1])
    across_f, across_n = np.hypot(f1[0], f1[1]), np.hypot(n1[0], n1[1])
    reach = np.sqrt((x * x).sum(axis=0)) + np.sqrt((p1 * p1).sum(axis=0))
    L = np.where(sliding, f_abs, rho * f_abs + reach * across_f + across_n)
    move = np.where(sliding, delta, rho * delta)
    rest = ChainBatch(
        batch.R[1:], batch.p[1:], batch.prismatic[1:], batch.lower[1:], batch.upper[1:]
    )
    gap = WorkspaceBounds.of(rest).gaps(x_c)
    possible = gap <= tolerance + move[None]
    least = np.where(possible, tau - (L * delta)[None], np.inf).min(axis=0)
    return np.where(np.isfinite(least), least - f_abs * tolerance, 0.0)


def beyond_floors(
    chains: Sequence[ChainSpec],
    effort: Sequence[np.ndarray],
    point: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    tolerance: float,
) -> list[tuple[int, float] | None]:
    """For each chain, (joint, its floor) when a floor of :func:`torque_floors` exceeds the
    joint's limit ``effort`` (relative tolerance ``LIMIT_RTOL``): then no configuration at
    ``point`` holds the wrench; None where the floors allow it (one batch per DOF)."""
    out: list[tuple[int, float] | None] = [None] * len(chains)
    by_dof: dict[int, list[int]] = {}
    for k, chain in enumerate(chains):
        by_dof.setdefault(chain.n, []).append(k)
    for members in by_dof.values():
        batch = ChainBatch.stack([chains[k] for k in members])
        floors = torque_floors(batch, point, force, moment, tolerance)
        for column, k in enumerate(members):
            for j in range(min(2, chains[k].n)):
                if floors[j, column] > effort[k][j] * (1.0 + LIMIT_RTOL):
                    out[k] = (j, float(floors[j, column]))
                    break
    return out
