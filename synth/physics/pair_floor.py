"""A joint-pair floor: a lower bound on the larger load ratio of joints 2 and 3 over a
target's whole solution set, by cells of joints 1 and 2's ranges (an exact necessary
condition checked before the load-aware search, after :mod:`synth.physics.load_floor`).

With the TCP at a target p and a wrench ``F = (f, n)`` on it (base axes), joint 2's torque
depends on ``q_1`` alone and joint 3's on ``(q_1, q_2)`` alone (only the joints before a joint
move its frame; :mod:`synth.physics.load_floor`). The box of ``(q_1, q_2)`` is cut into cells
of half-widths ``d_1``, ``d_2`` around centres ``c``. A configuration in a cell holds the load
only if all three hold:

* **it reaches the target**: p, seen from joint 2's child frame at ``c``, lies within the
  tolerance ``e`` plus ``s_1 d_1 + s_2 d_2`` of the workspace bounds of the chain from joint 3
  on (:class:`~synth.physics.workspace.WorkspaceBounds`; each of its gaps is 1-Lipschitz in
  the point). Here ``s_j`` bounds how fast p moves in that frame as ``q_j`` moves: 1 for a
  prismatic joint; for a revolute one its distance from the joint's axis, at most
  ``rho_1 = dist(p, axis 1)`` and ``Y = |y(c_1)| + s_1 d_1`` (``y``: p from joint 2's origin);
* **joint 2 holds**: ``|tau_2(c_1)| - L_2 d_1 <= tau_max_2`` with joint 2's rate ``L_2`` of
  :mod:`synth.physics.load_floor`;
* **joint 3 holds**: ``|tau_3(c)| - r_1 d_1 - r_2 d_2 <= tau_max_3``. For a revolute joint 3,
  ``tau_3 = z . (w x g) + z . m`` in its frame (``w`` p from its origin, ``g``, ``m`` the
  wrench): moving ``q_j`` moves ``w`` at ``s_j`` and turns ``g``, ``m`` at most at ``|f|``,
  ``|n|`` (revolute ``j``; not at all for a prismatic one), so ``r_j = s_j |f| + W |f| + |n|``
  (``W = |w(c)| + s_1 d_1 + s_2 d_2`` bounds ``|w|`` over the cell; without the last two terms
  for a prismatic ``j``); for a prismatic joint 3, ``tau_3 = z . g`` and ``r_j = |f|``
  (revolute ``j``) or 0.

The TCP need only be within ``e`` of p: both torques are lowered by ``|f| e``. Cells where
all three hold are split in four, :data:`LEVELS` times; when none is left, no configuration
within the limits holds the load, and the least over the cells that reach the target of the
larger of the two lower-bounded ratios bounds ``max(|tau_2| / tau_max_2, |tau_3| /
tau_max_3)`` from below over every configuration at the target. A chain with more than
:data:`CAP` cells left at a level claims nothing (0). Frames: as in
:class:`~synth.physics.chain.ChainBatch`, every joint about (or along) its local z.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.torques import LIMIT_RTOL
from synth.physics.workspace import WorkspaceBounds

CELLS = 16
"""Cells per joint at the first level (CELLS x CELLS per target)."""
LEVELS = 8
"""Most levels (each splits a remaining cell in four: the last cells are 1/2048 of a range)."""
CAP = 1024
"""Most cells of one target at a level (beyond: no claim)."""


def _turn(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``Rz(angle)^T v``: v (3, K) seen from frames turned by angle (K,); (3, K)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]])


def _into(R: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R^T (v - p)`` per cell: R (3, 3, K), p (3, K), v (3, K)."""
    return np.einsum("jik,jk->ik", R, v - p)


def _child(
    v: np.ndarray, g: np.ndarray, m: np.ndarray | None, q: np.ndarray, sliding: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Point v, force g and moment m (3, K; None: no moment) of a joint's frame in its child
    frame at q (K,)."""
    angle = np.where(sliding, 0.0, q)
    v = _turn(v, angle)
    v[2] -= np.where(sliding, q, 0.0)
    return v, _turn(g, angle), None if m is None else _turn(m, angle)


def _torque(y: np.ndarray, g: np.ndarray, m: np.ndarray | None, sliding: np.ndarray) -> np.ndarray:
    """``|z . (y x g) + z . m|`` (revolute) or ``|z . g|`` (prismatic) in a joint's frame."""
    turning = y[0] * g[1] - y[1] * g[0]
    return np.abs(np.where(sliding, g[2], turning if m is None else turning + m[2]))


def _rotated(R: np.ndarray, v: np.ndarray | None) -> np.ndarray | None:
    """``R^T v`` per cell (R (3, 3, K), v (3, K)); None stays None."""
    return None if v is None else np.einsum("jik,jk->ik", R, v)


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt((v * v).sum(axis=0))


def pair_floors(
    batch: ChainBatch,
    effort: np.ndarray,
    point: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    tolerance: float,
) -> np.ndarray:
    """Lower bounds on ``max(|tau_2| / tau_max_2, |tau_3| / tau_max_3)`` over every
    configuration within the limits whose TCP is within ``tolerance`` [m] of ``point`` (base
    frame), shape (M,); above 1 (+ ``LIMIT_RTOL``) no such configuration holds the wrench,
    0 where the bound claims nothing. ``batch``: chains of at least 3 joints; ``effort``:
    tau_max (n, M)."""
    M = batch.size
    out = np.zeros(M)
    if batch.n < 3:
        return out
    f_abs, n_abs = float(np.linalg.norm(force)), float(np.linalg.norm(moment))
    R0, p0 = batch.R[0], batch.p[0]
    x = np.einsum("jim,j->im", R0, point) - np.einsum("jim,jm->im", R0, p0)  # joint 1 frame
    f1, n1 = np.einsum("jim,j->im", R0, force), np.einsum("jim,j->im", R0, moment)
    sliding = batch.prismatic
    rho = np.hypot(x[0], x[1])
    reach = _norm(x) + _norm(batch.p[1])
    L2 = np.where(
        sliding[0],
        f_abs,
        rho * f_abs + reach * np.hypot(f1[0], f1[1]) + np.hypot(n1[0], n1[1]),
    )
    s1 = np.where(sliding[0], 1.0, rho)
    rest = ChainBatch(
        batch.R[2:], batch.p[2:], batch.prismatic[2:], batch.lower[2:], batch.upper[2:]
    )
    bounds = WorkspaceBounds.of(rest)
    limit = effort[1:3] * (1.0 + LIMIT_RTOL)
    half = (batch.upper[:2] - batch.lower[:2]) / (2.0 * CELLS)  # (2, M)
    grid = (2.0 * np.arange(CELLS) + 1.0) / (2.0 * CELLS)
    owner = np.repeat(np.arange(M), CELLS * CELLS)
    u1, u2 = np.meshgrid(grid, grid, indexing="ij")
    span = batch.upper[:2] - batch.lower[:2]
    c = (
        batch.lower[:2, owner]
        + np.stack([np.tile(u1.ravel(), M), np.tile(u2.ravel(), M)]) * (span[:, owner])
    )
    best = np.full(M, np.inf)
    open_ = np.ones(M, dtype=bool)
    twist = bool(np.any(moment))  # without a moment its terms are exact zeros: left out
    for level in range(LEVELS):
        d = half[:, owner] / 2.0**level  # (2, K)
        y, g, m = _child(
            x[:, owner], f1[:, owner], n1[:, owner] if twist else None, c[0], sliding[0, owner]
        )
        R1 = batch.R[1][..., owner]
        y = _into(R1, batch.p[1][:, owner], y)  # p from joint 2's origin, its frame
        g, m = np.einsum("jik,jk->ik", R1, g), _rotated(R1, m)
        t2 = _torque(y, g, m, sliding[1, owner]) - L2[owner] * d[0] - f_abs * tolerance
        Y = _norm(y) + s1[owner] * d[0]
        s2 = np.where(sliding[1, owner], 1.0, Y)
        yc, gc, mc = _child(y, g, m, c[1], sliding[1, owner])
        R2 = batch.R[2][..., owner]
        w = _into(R2, batch.p[2][:, owner], yc)  # p from joint 3's origin, its frame
        g3, m3 = np.einsum("jik,jk->ik", R2, gc), _rotated(R2, mc)
        move = s1[owner] * d[0] + s2 * d[1]
        W = _norm(w) + move
        turning = ~sliding[:2, owner]  # (2, K)
        revolute3 = ~sliding[2, owner]
        r1 = np.where(
            revolute3, s1[owner] * f_abs + turning[0] * (W * f_abs + n_abs), turning[0] * f_abs
        )
        r2 = np.where(revolute3, s2 * f_abs + turning[1] * (W * f_abs + n_abs), turning[1] * f_abs)
        t3 = _torque(w, g3, m3, sliding[2, owner]) - r1 * d[0] - r2 * d[1] - f_abs * tolerance
        taken = replace(
            bounds,
            rho=bounds.rho[:, owner],
            z=bounds.z[:, owner],
            r=bounds.r[:, owner],
            box=bounds.box[..., owner],
        )
        reaches = taken.gaps_in_joint_frame(w[:, None, :])[0] <= tolerance + move
        holds = reaches & (t2 <= limit[0, owner]) & (t3 <= limit[1, owner])
        ratio = np.maximum(t2 / effort[1, owner], t3 / effort[2, owner])
        beyond = reaches & ~holds
        np.minimum.at(best, owner[beyond], ratio[beyond])
        left = np.bincount(owner[holds], minlength=M)
        done = open_ & (left == 0)
        out[done] = np.where(np.isfinite(best[done]), best[done], 0.0)
        open_ &= (left > 0) & (4 * left <= CAP)
        keep = holds & open_[owner]
        if level == LEVELS - 1 or not keep.any():
            break
        owner, c = owner[keep], c[:, keep]
        quarter = d[:, keep] / 2.0
        owner = np.tile(owner, 4)
        c = np.concatenate(
            [c + quarter * np.array([[a], [b]]) for a in (-1.0, 1.0) for b in (-1.0, 1.0)], axis=1
        )
    return out


def beyond_pair_floors(
    chains: Sequence[ChainSpec],
    effort: Sequence[np.ndarray],
    point: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    tolerance: float,
) -> list[float | None]:
    """For each chain, the floor of :func:`pair_floors` where it exceeds 1 (+ ``LIMIT_RTOL``):
    then no configuration at ``point`` holds the wrench; None where it allows it (one batch per
    DOF; chains of fewer than 3 joints: None)."""
    out: list[float | None] = [None] * len(chains)
    by_dof: dict[int, list[int]] = {}
    for k, chain in enumerate(chains):
        if chain.n >= 3:
            by_dof.setdefault(chain.n, []).append(k)
    for members in by_dof.values():
        batch = ChainBatch.stack([chains[k] for k in members])
        limits = np.stack([effort[k] for k in members], axis=1)
        floors = pair_floors(batch, limits, point, force, moment, tolerance)
        for k, floor in zip(members, floors.tolist(), strict=True):
            if floor > 1.0 + LIMIT_RTOL:
                out[k] = floor
    return out
