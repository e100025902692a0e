"""The IK's orientation rows: the Jacobian of the goal-frame error, what a tolerance drives.

The error is ``e = log(R_goal^T R_tcp)`` (:func:`synth.model.targets.orientation_error`, the
rotation vector in the goal's frame [rad]). With ``omega = J_ang dq`` the TCP's angular velocity
in the base frame, ``R_goal^T R_tcp`` moves by the left perturbation ``R_goal^T omega``, so

    de = J_l^-1(e) R_goal^T J_ang dq,
    J_l^-1(e) = I - [e]/2 + c(t) [e]^2,   c(t) = (1 - (t/2) cot(t/2)) / t^2,   t = |e|,

SO(3)'s inverse left Jacobian (c = 1/12 at t = 0, 1/pi^2 at t = pi; finite up to 2 pi). The
factor matters where the error is large, as about a free axis: at a turn t about it, a tilt
moves the other two components along directions turned by t/2.

What the solver drives (the residual ``r``, the rows it keeps):

* an angle tolerance: the whole error, to zero (the test bounds its norm);
* three components: each component only beyond half its tolerance (a dead zone,
  ``r_k = e_k - clip(e_k, -tol_k/2, tol_k/2)``), so a loose axis is not pulled to zero at the
  expense of the position, and an axis whose tolerance is at least pi not at all: its row is
  dropped (neither driven nor held; no component of a rotation vector exceeds pi).

Shapes broadcast over trailing batch axes: e (3, ...), J_ang (3, n, ...).
"""

from __future__ import annotations

import numpy as np

from synth.model.targets import FREE, OrientationTolerance, per_axis


def _hat(e: np.ndarray) -> np.ndarray:
    """The skew matrices [e] (3, 3, ...) of vectors e (3, ...)."""
    zero = np.zeros_like(e[0])
    return np.stack(
        [
            np.stack([zero, -e[2], e[1]]),
            np.stack([e[2], zero, -e[0]]),
            np.stack([-e[1], e[0], zero]),
        ]
    )


def left_jacobian_inverse(e: np.ndarray) -> np.ndarray:
    """J_l^-1(e) (3, 3, ...) for rotation vectors e (3, ...) of angle below 2 pi [rad]."""
    e = np.asarray(e, dtype=float)
    t = np.sqrt((e * e).sum(axis=0))
    small = t < 1e-3
    half = np.where(small, 1.0, t / 2.0)
    c = np.where(
        small, 1.0 / 12.0 + t * t / 720.0, (1.0 - half / np.tan(half)) / (half * half * 4.0)
    )
    K = _hat(e)
    K2 = np.einsum("ij...,jk...->ik...", K, K)
    eye = np.eye(3).reshape((3, 3) + (1,) * (e.ndim - 1))
    return eye - 0.5 * K + c * K2


def error_jacobian(e: np.ndarray, R_goal: np.ndarray, J_angular: np.ndarray) -> np.ndarray:
    """d e / d q (3, n, ...) from the angular Jacobian J_ang (3, n, ...) [rad per joint unit]."""
    return np.einsum("ij...,kj,kn...->in...", left_jacobian_inverse(e), R_goal, J_angular)


def residual(e: np.ndarray, tolerance: OrientationTolerance) -> tuple[np.ndarray, np.ndarray]:
    """(r (3, ...), rows (3, ...) 1.0 for the rows the solver keeps, 0.0 for dropped ones)."""
    e = np.asarray(e, dtype=float)
    if not per_axis(tolerance):
        return e, np.ones_like(e)
    tol = np.asarray(tolerance, dtype=float).reshape((3,) + (1,) * (e.ndim - 1))
    r = e - np.clip(e, -tol / 2.0, tol / 2.0)
    rows = ((np.abs(e) > tol / 2.0) & (tol < FREE)).astype(float)
    return r * rows, rows
