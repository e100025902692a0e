"""Value types of an IK query: the search's settings and a target in the robot's base frame,
and the orientation test every part of synth applies to an oriented target.

They sit in the model layer so that a task can carry them without importing the solver
(:mod:`synth.physics.ik`), and so that the re-check (:mod:`synth.io.recheck`) applies the same
test as the solver.

The orientation error of a TCP rotation R_tcp at a target rotation R_goal is the rotation
vector of ``R_goal^T R_tcp`` (axis times angle [rad], in the goal's frame; its norm is the
angle between the two). An orientation tolerance is either a number, the largest angle, or
three numbers, the largest magnitude of each component of that vector: ``(1e-3, 1e-3, 3.15)``
lets the TCP turn freely about the goal's z axis (a component never exceeds pi) and holds the
other two within 1 mrad. The components are those of the rotation vector, not of a tilt: a TCP
tilted by a small angle a from the goal's z axis after a turn t about it has x, y components of
magnitude ``a (t/2) / sin(t/2)`` (up to ``a pi/2`` at t = pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

OrientationTolerance = float | tuple[float, float, float]
"""The angle of the orientation error [rad], or the largest magnitude of each of its components
in the goal's frame [rad] (a component at least pi leaves its axis free)."""

FREE = math.pi
"""A per-axis tolerance at least this [rad] leaves its axis free (no component exceeds it)."""


@dataclass(frozen=True)
class IKSettings:
    """Settings of the IK search.

    Attributes:
        tolerance: Largest accepted TCP position error [m].
        orientation_tolerance: Largest accepted orientation error for targets with an
            orientation: the angle [rad], or the largest component of each axis in the goal's
            frame [rad] (:data:`OrientationTolerance`).
        seeds: Seeds per composition and target: the mid-range configuration, then uniform
            random configurations within the limits.
        max_iterations: Iteration cap per seed.
        patience: Iterations without 1 % improvement before a seed is abandoned.
        max_solutions: Distinct solutions kept per target (later stages try them in turn).
    """

    tolerance: float = 1e-4
    orientation_tolerance: OrientationTolerance = 1e-3
    seeds: int = 8
    max_iterations: int = 100
    patience: int = 3
    max_solutions: int = 8


@dataclass(frozen=True)
class Target:
    """An IK target in the robot's base frame.

    Attributes:
        position: p_base_target [m], shape (3,).
        rotation: R_base_target (3, 3), or None for a position-only target.
    """

    position: np.ndarray
    rotation: np.ndarray | None = field(default=None)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle in [0, pi] [rad]) of rotations R (3, 3, ...):
    (3, ...), the inverse of the exponential map, batched over the trailing axes.

    The angle is ``atan2(|w|, (tr R - 1) / 2)`` with ``w = vee(R - R^T) / 2`` (accurate at every
    angle); near pi, where w vanishes, the axis comes from the symmetric part
    ``(R + R^T) / 2 = cos(t) I + (1 - cos(t)) a a^T`` and its sign from w.
    """
    R = np.asarray(R, dtype=float)
    w = 0.5 * np.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sqrt((w * w).sum(axis=0))
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    angle = np.arctan2(s, c)
    safe = np.where(s > 1e-300, s, 1.0)
    small = angle < 1e-4
    scale = np.where(small, 1.0 + angle * angle / 6.0, angle / safe)  # t / sin t
    result = w * scale
    near_pi = angle > math.pi - 1e-2
    if np.any(near_pi):
        diagonal = np.stack([R[0, 0], R[1, 1], R[2, 2]])
        B = 0.5 * (R + np.swapaxes(R, 0, 1))
        k = np.argmax(diagonal, axis=0)
        column = np.take_along_axis(B, k[None, None], axis=1)[:, 0]  # B[:, k]
        column = column - c * (np.arange(3).reshape((3,) + (1,) * (R.ndim - 2)) == k)
        axis = column / np.sqrt(np.maximum((column * column).sum(axis=0), 1e-300))
        sign = np.where((axis * w).sum(axis=0) < 0.0, -1.0, 1.0)
        result = np.where(near_pi, axis * sign * angle, result)
    return result


def orientation_error(R_goal: np.ndarray, R_tcp: np.ndarray) -> np.ndarray:
    """The rotation vector of ``R_goal^T R_tcp`` [rad] in the goal's frame, shape (3, ...);
    R_goal (3, 3), R_tcp (3, 3, ...)."""
    relative = np.einsum("ji,jk...->ik...", np.asarray(R_goal, dtype=float), R_tcp)
    return rotation_vector(relative)


def per_axis(tolerance: OrientationTolerance) -> bool:
    """True for a tolerance of three components (False for an angle)."""
    return not isinstance(tolerance, int | float)


def orientation_within(
    error: np.ndarray, tolerance: OrientationTolerance, slack: float = 0.0
) -> np.ndarray:
    """The orientation test: error (3, ...) [rad] within the tolerance, times ``1 + slack``.

    An angle bounds the error's norm; three components bound each component's magnitude.
    """
    e = np.asarray(error, dtype=float)
    if per_axis(tolerance):
        limits = np.asarray(tolerance, dtype=float).reshape((3,) + (1,) * (e.ndim - 1))
        return np.all(np.abs(e) <= limits * (1.0 + slack), axis=0)
    return np.sqrt((e * e).sum(axis=0)) <= float(tolerance) * (1.0 + slack)  # type: ignore[arg-type]


def describe_tolerance(tolerance: OrientationTolerance) -> str:
    """The tolerance as a reason writes it: ``1e-3 rad`` or ``[0.001, 0.001, free] rad about
    the goal's x, y, z``."""
    if not per_axis(tolerance):
        return f"{float(tolerance):g} rad"  # type: ignore[arg-type]
    parts = ["free" if t >= FREE else f"{t:g}" for t in tolerance]  # type: ignore[union-attr]
    return f"[{', '.join(parts)}] rad about the goal's x, y, z"


def describe_error(error: np.ndarray, tolerance: OrientationTolerance) -> str:
    """An orientation error (3,) as a reason writes it, in the tolerance's form: the angle, or
    the components in the goal's frame."""
    e = np.asarray(error, dtype=float)
    if not per_axis(tolerance):
        return f"{float(np.linalg.norm(e)):.4g} rad"
    return "[" + ", ".join(f"{v:.4g}" for v in e) + "] rad"
