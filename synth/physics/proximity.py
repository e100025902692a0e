"""The collision model's values at many configurations at once, in closed form.

:class:`~synth.physics.collision.CollisionModel` asks Coal for one configuration at a time
(about 15 us of Python and Pinocchio per call). Along a path, :class:`BatchedShapes` computes
the same values for every sample with compiled loops (:mod:`synth.physics.kernels`): the
bodies' poses from the batched chain FK (:meth:`~synth.physics.chain.ChainBatch.frames`,
equal to Pinocchio's to 1e-15), then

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
        return self._values(rotations, origins, np.zeros((0, 2), dtype=np.int64), np.inf)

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
        exact_below = np.inf if floor is None else max(floor, self.refine) + 1e-9  # rounding
        return self._values(rotations, origins, self.self_pairs, exact_below)

    def _values(
        self, rotations: np.ndarray, origins: np.ndarray, pairs: np.ndarray, exact_below: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`values` over the self pairs ``pairs`` (P, 2), exact where their lower bound
        is at most ``exact_below`` [m]."""
        from synth.physics import kernels

        m = origins.shape[-1]
        out = np.empty((m, len(self.half) * len(self.obstacle_radii) + len(pairs)))
        coal = np.empty(m, dtype=bool)
        kernels.values(
            rotations, origins, *self._shapes(), pairs, self.refine, exact_below, out, coal
        )
        return out, coal
