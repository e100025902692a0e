"""Closed-form distances to solid cylinders, vectorised over samples (numpy only).

For the independent re-check (:mod:`synth.io.recheck`): a sphere obstacle against a URDF
collision cylinder is the point-to-solid-cylinder distance less the sphere's radius (exact,
penetration included); two cylinders get a separating-axis lower bound. A cylinder's pose
``T`` (4x4) has its axis along its z axis and its centre at its origin, as in URDF.
"""

from __future__ import annotations

import numpy as np


def point_cylinder(p: np.ndarray, T: np.ndarray, radius: float, length: float) -> np.ndarray:
    """Signed distance [m] from points p (M, 3) to solid cylinders with poses T (M, 4, 4).

    In the cylinder's frame, with ``rho`` the distance from the axis and ``z`` along it,
    ``e_r = rho - radius`` and ``e_z = |z| - length / 2``: outside, the distance is
    ``|(max(e_r, 0), max(e_z, 0))|``; inside (both <= 0), it is ``max(e_r, e_z)``, minus the
    depth to the nearest face. For a sphere of radius R centred at p, the signed distance
    (negative: penetration depth) is this less R, since a cylinder is convex.
    """
    local = np.einsum("mji,mj->mi", T[:, :3, :3], p - T[:, :3, 3])  # R^T (p - t)
    e_r = np.hypot(local[:, 0], local[:, 1]) - radius
    e_z = np.abs(local[:, 2]) - length / 2
    outside = np.hypot(np.maximum(e_r, 0.0), np.maximum(e_z, 0.0))
    return np.where((e_r <= 0.0) & (e_z <= 0.0), np.maximum(e_r, e_z), outside)


def cylinder_support(T: np.ndarray, radius: float, length: float, n: np.ndarray) -> np.ndarray:
    """max over the solid cylinder of ``n . x`` [m], for directions n (M, 3) and poses T.

    ``n . c + radius |n_xy| + length / 2 |n_z|`` with n's components in the cylinder's frame.
    """
    local = np.einsum("mji,mj->mi", T[:, :3, :3], n)
    centre = np.sum(n * T[:, :3, 3], axis=1)
    return centre + radius * np.hypot(local[:, 0], local[:, 1]) + length / 2 * np.abs(local[:, 2])


def separation_bound(
    T_a: np.ndarray,
    a: tuple[float, float],
    T_b: np.ndarray,
    b: tuple[float, float],
    n: np.ndarray,
) -> np.ndarray:
    """A lower bound [m] on the distance between two solid cylinders (radius, length) a and b
    with poses T_a, T_b (M, 4, 4), from unit directions n (M, 3) pointing from a to b.

    The gap between the projections on n: ``min_b n.x - max_a n.x = -h_b(-n) - h_a(n)``
    (h: support function). For every unit n it is at most the distance (separating axis); it
    equals the distance along the direction between the closest points. Negative values say
    nothing beyond "not separated along n".
    """
    return -cylinder_support(T_b, b[0], b[1], -n) - cylinder_support(T_a, a[0], a[1], n)
