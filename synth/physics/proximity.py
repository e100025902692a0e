"""The collision model's values at many configurations at once, in closed form.

:class:`~synth.physics.collision.CollisionModel` asks Coal for one configuration at a time
(about 15 us of Python and Pinocchio per call). Along a path, :class:`BatchedShapes` computes
the same values for every sample in a few dozen vector operations (the closest pairs in
compiled loops, :mod:`synth.physics.kernels`): the bodies' poses from the batched chain FK
(:meth:`~synth.physics.chain.ChainBatch.frames`, equal to Pinocchio's to 1e-15), then

* a cylinder (centre c, unit axis a, half-length h, radius r) and an obstacle sphere (centre
  o, radius R): with ``v = o - c``, ``x = v . a`` and ``y = |v - x a|``, the distance from o to
  the solid cylinder is ``y - r`` beside it (``|x| <= h``), ``|x| - h`` over a cap
  (``y <= r``), ``hypot(|x| - h, y - r)`` beyond the rim, less R. Coal's sphere-cylinder
  distance is this closed form (equal to 3e-16 m in 34,000 random placements outside, and
  when they overlap with o outside the cylinder); with o inside the solid cylinder Coal's
  penetration depth differs, so such configurations are handed back to Coal;
* the TCP sphere and an obstacle: ``|o - c| - r - R``;
* two capsules (the self pairs' screen) or a capsule and the TCP sphere: the distance
  between the two segments (the closest points of two segments, clamped to both, as in
  Ericson's *Real-Time Collision Detection*, 5.1.9), less both radii; Coal's capsule-capsule
  distance is the same closed form (equal to 2e-16 m in 20,000 random placements).

Configurations where a self pair's capsules come within ``REFINE`` (the collision model then
refines with Coal's cylinders) or an obstacle's centre is inside a cylinder are reported, and
the caller evaluates them with Coal: the values are those of
:meth:`~synth.physics.collision.CollisionModel.distances` either way (tested to 1e-12 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products over the coordinate axis -2 of (..., 3, m) arrays (quicker than a sum over
    a strided axis)."""
    return u[..., 0, :] * v[..., 0, :] + u[..., 1, :] * v[..., 1, :] + u[..., 2, :] * v[..., 2, :]


def cylinder_point_distance(
    v: np.ndarray, axis: np.ndarray, half: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(distance from points to solid cylinders [m], whether each point is inside).

    Args:
        v: Points less the cylinders' centres, (..., 3, m).
        axis: Unit axes, broadcast against v.
        half: Half-lengths [m], broadcast against the result (..., m).
        radius: Radii [m], the same.
    """
    x = _dot(v, axis)
    w = v - x[..., None, :] * axis
    y = np.sqrt(_dot(w, w))
    over, out = np.abs(x) - half, y - radius
    inside = (over <= 0.0) & (out <= 0.0)
    d = np.where(over <= 0.0, out, np.where(out <= 0.0, over, np.hypot(over, out)))
    return d, inside


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance [m] between segments p1-q1 and p2-q2, points (..., 3, m); the second may be a
    point (p2 = q2), the first has positive length."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, b, c, f = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2), _dot(d1, r), _dot(d2, r)
    point = e <= 1e-18
    e_safe = np.where(point, 1.0, e)
    denom = a * e - b * b  # a e sin^2 of the angle: 0 for parallel segments (then s = 0)
    skew = denom > 1e-14 * a * e_safe
    s = np.where(skew, np.clip((b * f - c * e) / np.where(skew, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_safe
    s = np.where(t < 0.0, -c / a, np.where(t > 1.0, (b - c) / a, s))  # t clamped: s again
    s, t = np.clip(s, 0.0, 1.0), np.clip(t, 0.0, 1.0)
    s = np.where(point, np.clip(-c / a, 0.0, 1.0), s)
    t = np.where(point, 0.0, t)
    gap = (p1 + d1 * s[..., None, :]) - (p2 + d2 * t[..., None, :])
    return np.sqrt(_dot(gap, gap))


@dataclass(frozen=True)
class BatchedShapes:
    """The collision model's shapes as the batched FK sees them.

    Attributes:
        carrier: (B,) index of the chain joint whose child frame carries each body, -1 for
            the base.
        R_local: (B, 3, 3), p_local: (B, 3): each body's pose in its carrier frame.
        half: (B,) cylinder half-lengths [m] (0 for the TCP sphere).
        radius: (B,) radii [m].
        sphere: (B,) True for the TCP sphere.
        obstacle_centres: (O, 3) [m], obstacle_radii: (O,) [m] (base frame).
        self_pairs: (P, 2) body indices of the self pairs.
        refine: self pairs within this [m] are refined with Coal by the caller.
    """

    carrier: np.ndarray
    R_local: np.ndarray
    p_local: np.ndarray
    half: np.ndarray
    radius: np.ndarray
    sphere: np.ndarray
    obstacle_centres: np.ndarray
    obstacle_radii: np.ndarray
    self_pairs: np.ndarray
    refine: float

    def poses(self, rotations: np.ndarray, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres and axes (B, 3, m) of the bodies from the joints' child frames
        (:meth:`~synth.physics.chain.ChainBatch.frames`)."""
        m = origins.shape[-1]
        R = np.concatenate([np.broadcast_to(np.eye(3)[None, :, :, None], (1, 3, 3, m)), rotations])
        p = np.concatenate([np.zeros((1, 3, m)), origins])
        Rb, pb = R[self.carrier + 1], p[self.carrier + 1]
        centre = np.einsum("bijm,bj->bim", Rb, self.p_local) + pb
        axis = np.einsum("bijm,bj->bim", Rb, self.R_local[:, :, 2])
        return centre, axis

    def _world(self, centre: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(body-obstacle values (B * O, m), obstacles fastest; (m,) whether an obstacle's
        centre is inside a cylinder)."""
        m = centre.shape[-1]
        v = self.obstacle_centres[None, :, :, None] - centre[:, None]  # (B, O, 3, m)
        d, inside = cylinder_point_distance(
            v, axis[:, None], self.half[:, None, None], self.radius[:, None, None]
        )
        ball = np.sqrt(_dot(v, v)) - self.radius[:, None, None]
        d = np.where(self.sphere[:, None, None], ball, d) - self.obstacle_radii[None, :, None]
        inside &= ~self.sphere[:, None, None]
        return d.reshape(-1, m), np.asarray(inside.reshape(-1, m).any(axis=0))

    def _segments(
        self, centre: np.ndarray, axis: np.ndarray, a: np.ndarray, b: np.ndarray, k: np.ndarray
    ) -> np.ndarray:
        """Distances [m] between the axis segments of bodies a and b at configurations k
        (all (N,))."""
        ca, cb = centre[a, :, k].T, centre[b, :, k].T  # (3, N)
        xa = axis[a, :, k].T * self.half[a]
        xb = axis[b, :, k].T * self.half[b]
        return segment_distance(ca - xa, ca + xa, cb - xb, cb + xb)

    def _shapes(
        self,
    ) -> tuple[
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
    ]:
        """The kernels' shape arguments."""
        return (
            self.carrier,
            self.p_local,
            self.R_local[:, :, 2],
            self.half,
            self.radius,
            self.sphere,
            self.obstacle_centres,
            self.obstacle_radii,
        )

    def closest(
        self, rotations: np.ndarray, origins: np.ndarray, *, overall: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The closest value and pair of each kind at each configuration, as
        :meth:`~synth.physics.collision.CollisionModel.clearances` gives them, without every
        self pair's distance: (obstacle value, its pair, self value, its self pair, whether
        the configuration needs Coal), each (m,); a kind without pairs has inf and -1.

        Self pairs are narrowed first with their capsules' centres: a pair's capsule distance
        lies between ``|c_a - c_b| - (h_a + r_a + h_b + r_b)`` and ``|c_a - c_b| - r_a - r_b``
        (the centres are points of the segments), so only pairs whose lower end is at most
        the smallest upper end can be the closest; only those get the segments' distance.
        With ``overall`` only the smallest value over both kinds counts: self pairs whose lower
        end exceeds the closest obstacle value are not computed either, and the self value is
        inf where none can be below it (refining only raises self values).

        Args:
            rotations: (n, 3, 3, m), origins: (n, 3, m): the joints' child frames
                (:meth:`~synth.physics.chain.ChainBatch.frames`).
        """
        from synth.physics import kernels

        m = origins.shape[-1]
        w_value, s_value = np.empty(m), np.empty(m)
        w_pair, s_pair = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
        coal = np.empty(m, dtype=bool)
        kernels.closest(
            rotations, origins, *self._shapes(), self.self_pairs, self.refine, overall,
            w_value, w_pair, s_value, s_pair, coal,
        )  # fmt: skip
        return w_value, w_pair, s_value, s_pair, coal

    def obstacle_values(
        self, rotations: np.ndarray, origins: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(the body-obstacle values (m, B * O), obstacles fastest, and (m,) whether a
        configuration needs Coal: an obstacle centre inside a cylinder)."""
        world, coal = self._world(*self.poses(rotations, origins))
        return world.T, coal

    def values(
        self, rotations: np.ndarray, origins: np.ndarray, floor: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(values (m, B * O + P) in the collision model's pair order, and (m,) whether a
        configuration needs Coal: an obstacle centre inside a cylinder, or a self pair's
        capsules within ``refine``).

        With a ``floor`` [m], a self pair's value is exact only where it can be at most
        ``max(floor, refine)``: elsewhere it is the lower bound ``|c_a - c_b| - (h_a + r_a +
        h_b + r_b)`` of its capsules' distance, which then exceeds that. A test of the values
        against thresholds of at most ``floor`` has the same outcome either way, and so have
        the smallest value and its pair wherever that is at most ``floor``, and the Coal
        flags; the exact values are the same bits as without a floor.
        """
        centre, axis = self.poses(rotations, origins)
        world, coal = self._world(centre, axis)
        if len(self.self_pairs):
            a, b = self.self_pairs[:, 0], self.self_pairs[:, 1]
            radii = (self.radius[a] + self.radius[b])[:, None]
            if floor is None:
                ha, hb = self.half[a][:, None, None], self.half[b][:, None, None]
                ca, cb, xa, xb = centre[a], centre[b], axis[a] * ha, axis[b] * hb
                own = segment_distance(ca - xa, ca + xa, cb - xb, cb + xb) - radii
            else:
                gap = centre[a] - centre[b]  # (P, 3, m)
                own = np.sqrt(_dot(gap, gap)) - radii - (self.half[a] + self.half[b])[:, None]
                pair, k = np.nonzero(own <= max(floor, self.refine) + 1e-9)  # rounding
                own[pair, k] = self._segments(centre, axis, a[pair], b[pair], k) - radii[pair, 0]
            coal |= (own <= self.refine).any(axis=0)
            world = np.concatenate([world, own])
        return world.T, coal
