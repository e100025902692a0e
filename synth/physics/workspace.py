"""Workspace bounds of serial chains: where the TCP can be, over the whole joint ranges.

A cheap necessary condition before IK: a target outside these bounds by more than the IK
tolerance cannot be reached by any configuration, so no IK can succeed there. Most
compositions of the paper's set are such chains (joints that turn about the chain's own axis,
prismatic joints that only slide), and proving it by multi-start IK costs as much as
succeeding.

The bound is a superset of the reachable TCP positions, described in each joint's frame by
three pieces, all with the batch on the last axis:

* a *cylinder*: the distance ``rho`` from the joint's z axis in ``[rho_lo, rho_hi]`` and the
  height ``z`` in ``[z_lo, z_hi]``;
* a *shell*: the distance ``r`` from the joint's origin in ``[r_lo, r_hi]``;
* a *box*: the coordinates within ``[lo, hi]`` (3 each), which keeps what prismatic joints
  and fixed offsets do not mix up.

It is built from the TCP backwards (:meth:`WorkspaceBounds.of`). In the child frame of the
last joint the TCP is one point: every piece is exact. Each step keeps a superset:

1. *A revolute joint* turns its child frame about z by q: ``rho``, ``z`` and ``r`` do not
   change (whatever the range of q), and the box becomes ``x, y in [-rho_hi, rho_hi]``.
2. *A prismatic joint* slides it along z by s in ``[lower, upper]``: ``rho`` does not change,
   ``z`` and the box's z gain ``[lower, upper]``, and ``r`` moves by at most ``max |s|``.
3. *A fixed transform* ``x' = R x + t`` into the previous joint's child frame: each new
   coordinate ``w . x + t_k`` (w a row of R) ranges over the old cylinder within
   ``t_k + w_3 [z_lo, z_hi] +- |w_12| rho_hi`` (exact: the angle about the old axis is free)
   and over the old box within ``t_k + w . centre +- |w| . half``; the new ``r`` is the
   distance from the point ``-R^T t``, whose range over a cylinder is closed form
   (``(z - c_z)^2 + (rho -+ rho_c)^2``) and within ``[r_lo - |t|, r_hi + |t|]`` by the
   triangle inequality; the new ``rho = |t_xy + zeta u + rho M e|`` (u the old axis and M the
   old x-y plane, projected) lies within ``max |t_xy + zeta u| + rho_hi sigma_max(M)`` and
   above ``min |t_xy + zeta u| - rho_hi sigma_max(M)`` and ``rho_lo sigma_min(M) -
   max |t_xy + zeta u|`` (triangle inequality, zeta over ``[z_lo, z_hi]``).

After each step the pieces tighten each other (:func:`_tighten`: each one's implied range of
the others' coordinates, e.g. ``r^2 = rho^2 + z^2``); an intersection of supersets is one.

The distance from a point to the set is at least how far its ``rho``, ``z`` or ``r`` lies
outside the range (each is 1-Lipschitz in the point) and at least its distance to the box
(:meth:`WorkspaceBounds.gap`). Frames: positions in [m], the base frame for targets; chain
joint frames as in :class:`~synth.physics.chain.ChainBatch` (every joint about its local z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.physics.chain import ChainBatch


def _abs_range(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min |x|, max |x|) over x in [lo, hi], elementwise."""
    low = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return low, np.maximum(np.abs(lo), np.abs(hi))


@dataclass(frozen=True)
class _Pieces:
    """The three pieces of a bound in one frame; each pair is (lower, upper), shape (M,),
    the box's (3, M)."""

    rho: tuple[np.ndarray, np.ndarray]
    z: tuple[np.ndarray, np.ndarray]
    r: tuple[np.ndarray, np.ndarray]
    box: tuple[np.ndarray, np.ndarray]


def _tighten(s: _Pieces) -> _Pieces:
    """Each piece cut down to what the others allow (all are supersets of the same set)."""
    (a, b), (c, d), (e, f) = s.rho, s.z, s.r
    lo = np.maximum(s.box[0], np.stack([-b, -b, c]))
    hi = np.minimum(s.box[1], np.stack([b, b, d]))
    lo, hi = np.maximum(lo, -f), np.minimum(hi, f)
    c, d = lo[2], hi[2]
    low, high = _abs_range(lo, hi)
    a = np.maximum(a, np.hypot(low[0], low[1]))
    b = np.minimum(b, np.hypot(high[0], high[1]))
    e = np.maximum(e, np.sqrt((low * low).sum(axis=0)))
    f = np.minimum(f, np.sqrt((high * high).sum(axis=0)))
    z_low, z_high = low[2], high[2]
    e = np.maximum(e, np.hypot(a, z_low))
    f = np.minimum(f, np.hypot(b, z_high))
    a = np.maximum(a, np.sqrt(np.maximum(e * e - z_high * z_high, 0.0)))
    b = np.minimum(b, np.sqrt(np.maximum(f * f - z_low * z_low, 0.0)))
    return _Pieces((a, b), (c, d), (e, f), (lo, hi))


def _point(p: np.ndarray) -> _Pieces:
    """The exact pieces of one point per chain, p (3, M)."""
    rho = np.hypot(p[0], p[1])
    r = np.sqrt((p * p).sum(axis=0))
    return _Pieces((rho, rho), (p[2], p[2]), (r, r), (p, p))


def _joint(s: _Pieces, prismatic: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> _Pieces:
    """Step 1 or 2 of the module docstring: the child frame's set moved by the joint."""
    (a, b), (c, d), (e, f) = s.rho, s.z, s.r
    lo = np.where(prismatic, lower, 0.0)
    hi = np.where(prismatic, upper, 0.0)
    travel = np.maximum(np.abs(lo), np.abs(hi))
    zero = np.zeros_like(lo)
    box_lo = np.where(prismatic, s.box[0] + np.stack([zero, zero, lo]), np.stack([-b, -b, c]))
    box_hi = np.where(prismatic, s.box[1] + np.stack([zero, zero, hi]), np.stack([b, b, d]))
    shell = (np.maximum(e - travel, 0.0), f + travel)
    return _tighten(_Pieces((a, b), (c + lo, d + hi), shell, (box_lo, box_hi)))


def _singular_values_2x2(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sigma_max, sigma_min) of 2x2 matrices B (2, 2, M)."""
    frob = (B * B).sum(axis=(0, 1))
    det = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
    disc = np.sqrt(np.maximum(frob * frob - 4.0 * det * det, 0.0))
    return np.sqrt((frob + disc) / 2.0), np.sqrt(np.maximum((frob - disc) / 2.0, 0.0))


def _transform(s: _Pieces, R: np.ndarray, t: np.ndarray) -> _Pieces:
    """Step 3 of the module docstring, ``x' = R x + t`` with R (3, 3, M), t (3, M)."""
    (a, b), (c, d), (e, f) = s.rho, s.z, s.r
    # The box: from the old box, and from the old cylinder (each new axis a linear function).
    centre, half = (s.box[0] + s.box[1]) / 2.0, (s.box[1] - s.box[0]) / 2.0
    mid = np.einsum("ijm,jm->im", R, centre) + t
    spread = np.einsum("ijm,jm->im", np.abs(R), half)
    w3, across = R[:, 2], np.hypot(R[:, 0], R[:, 1])  # (3, M) each
    lo = np.maximum(mid - spread, t + np.minimum(w3 * c, w3 * d) - across * b)
    hi = np.minimum(mid + spread, t + np.maximum(w3 * c, w3 * d) + across * b)
    lo, hi = np.maximum(lo, t - f), np.minimum(hi, t + f)  # |x' - t| = |x| <= r_hi
    # The shell about the new origin: distances from the point -R^T t in the old frame.
    centre_old = -np.einsum("jim,jm->im", R, t)
    shift = np.sqrt((t * t).sum(axis=0))
    rho_c = np.hypot(centre_old[0], centre_old[1])
    dz_low, dz_high = _abs_range(c - centre_old[2], d - centre_old[2])
    drho_low = np.where(
        (a <= rho_c) & (rho_c <= b), 0.0, np.minimum(abs(a - rho_c), abs(b - rho_c))
    )
    r_lo = np.maximum(np.maximum(e - shift, shift - f), np.hypot(dz_low, drho_low))
    r_hi = np.minimum(f + shift, np.hypot(dz_high, b + rho_c))
    # The distance from the new z axis: |t_xy + zeta u + rho M e| (triangle inequality).
    u = R[:2, 2]
    ends = np.maximum(np.hypot(*(t[:2] + c * u)), np.hypot(*(t[:2] + d * u)))
    uu = (u * u).sum(axis=0)
    zeta = np.clip(-(t[:2] * u).sum(axis=0) / np.where(uu > 0.0, uu, 1.0), c, d)
    nearest = np.hypot(*(t[:2] + zeta * u))
    s_max, s_min = _singular_values_2x2(R[:2, :2])
    rho_lo = np.maximum(np.maximum(nearest - b * s_max, a * s_min - ends), 0.0)
    rho_hi = ends + b * s_max
    return _tighten(_Pieces((rho_lo, rho_hi), (lo[2], hi[2]), (r_lo, r_hi), (lo, hi)))


@dataclass(frozen=True)
class WorkspaceBounds:
    """A superset of the TCP positions of M chains over their joint ranges (module docstring).

    Attributes:
        rho: (2, M) range of the TCP's distance from joint 1's axis [m].
        z: (2, M) range of its height along joint 1's axis, from joint 1's origin [m].
        r: (2, M) range of its distance from joint 1's origin [m].
        box: (2, 3, M) range of its coordinates in joint 1's frame [m].
        R_base_joint: (3, 3, M), p_base_joint: (3, M): joint 1's frame in the base frame.
    """

    rho: np.ndarray
    z: np.ndarray
    r: np.ndarray
    box: np.ndarray
    R_base_joint: np.ndarray
    p_base_joint: np.ndarray

    @classmethod
    def of(cls, batch: ChainBatch) -> WorkspaceBounds:
        """The bounds of every chain of a batch (a few dozen vector operations per joint)."""
        n = batch.n
        s = _point(batch.p[n])
        for i in range(n - 1, -1, -1):
            s = _joint(s, batch.prismatic[i], batch.lower[i], batch.upper[i])
            if i > 0:
                s = _transform(s, batch.R[i], batch.p[i])
        return cls(
            np.array(s.rho),
            np.array(s.z),
            np.array(s.r),
            np.array(s.box),
            batch.R[0],
            batch.p[0],
        )

    def gap(self, point: np.ndarray) -> np.ndarray:
        """A lower bound on the distance [m] from a base-frame point (3,) to every TCP position
        each chain can reach, shape (M,); 0 where the point lies within the bounds."""
        x = np.einsum("jim,j->im", self.R_base_joint, point) - np.einsum(
            "jim,jm->im", self.R_base_joint, self.p_base_joint
        )
        rho, r = np.hypot(x[0], x[1]), np.sqrt((x * x).sum(axis=0))

        def outside(v: np.ndarray, bounds: np.ndarray) -> np.ndarray:
            return np.maximum(np.maximum(bounds[0] - v, v - bounds[1]), 0.0)

        box = np.sqrt((np.maximum(np.maximum(self.box[0] - x, x - self.box[1]), 0.0) ** 2).sum(0))
        return np.maximum.reduce(
            [outside(rho, self.rho), outside(x[2], self.z), outside(r, self.r), box]
        )

    def gaps(self, points: np.ndarray) -> np.ndarray:
        """:meth:`gap` at K points per chain, points (3, K, M) in the base frame; (K, M)."""
        R, p = self.R_base_joint, self.p_base_joint
        x = np.einsum("jim,jkm->ikm", R, points) - np.einsum("jim,jm->im", R, p)[:, None]
        return self.gaps_in_joint_frame(x)

    def gaps_in_joint_frame(self, x: np.ndarray) -> np.ndarray:
        """:meth:`gaps` at points given in joint 1's frame, x (3, K, M); (K, M)."""
        rho, r = np.hypot(x[0], x[1]), np.sqrt((x * x).sum(axis=0))

        def outside(v: np.ndarray, bounds: np.ndarray) -> np.ndarray:
            return np.maximum(np.maximum(bounds[0][None] - v, v - bounds[1][None]), 0.0)

        lo, hi = self.box[0][:, None], self.box[1][:, None]
        box = np.sqrt((np.maximum(np.maximum(lo - x, x - hi), 0.0) ** 2).sum(axis=0))
        return np.maximum.reduce(
            [outside(rho, self.rho), outside(x[2], self.z), outside(r, self.r), box]
        )
