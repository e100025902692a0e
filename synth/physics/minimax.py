"""Local minimax of the joints' load ratios on a target, by sequential quadratic programming.

For one robot, from a configuration q0 near a target, find q that minimises the worst load
ratio ``t = max_i |tau_i(q)| / tau_max_i`` (``tau = g(q) - J(q)^T F``, any load the caller's
torque function gives) subject to the TCP on the target and q within its limits::

    minimise t  over (q, t)
    subject to  t - tau_i(q) / tau_max_i >= 0,  t + tau_i(q) / tau_max_i >= 0,
                p_tcp(q) - p_target = 0,
                e(q) = 0  (an angle tolerance)  or  tol_k / 2 -+ e_k(q) >= 0  (per axis),
                lower <= q <= upper,

with e the goal-frame orientation error of 6-D targets (:mod:`synth.physics.orientation`; a
free axis has no constraint).

scipy's SLSQP solves it from q0 (torque gradients by central differences, the TCP constraint's
Jacobian from Pinocchio). The result is then brought to the IK tolerance with
:func:`synth.physics.ik.solve_from`; the caller checks what it keeps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from synth.model.targets import FREE, IKSettings, Target, orientation_error, per_axis
from synth.physics.ik import solve_from
from synth.physics.orientation import error_jacobian
from synth.physics.robot import Robot

Torques = Callable[[np.ndarray], np.ndarray]
"""tau(q) [N m | N] for a configuration q (nq,)."""


def minimise_peak_ratio(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    torques: Torques,
    q0: np.ndarray,
    *,
    iterations: int = 60,
) -> tuple[np.ndarray, float] | None:
    """A configuration at the target with the least worst load ratio SLSQP finds from q0.

    Returns:
        (q on the target within ``settings``' tolerances and the limits, its worst load ratio),
        or None when no such configuration came out.
    """
    n = robot.nq
    effort = robot.effort
    rows = 3 if target.rotation is None else 6
    h = 1e-6

    def ratios(q: np.ndarray) -> np.ndarray:
        return torques(q) / effort

    def ratio_jacobian(q: np.ndarray) -> np.ndarray:
        columns = []
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            columns.append((ratios(q + e) - ratios(q - e)) / (2 * h))
        return np.array(columns).T  # (n joints' ratios, n variables)

    tol = settings.orientation_tolerance
    axes = per_axis(tol) and rows == 6
    bounded = np.asarray(tol, dtype=float) < FREE if axes else np.ones(3, dtype=bool)

    def orientation(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The goal-frame error (3,) and its Jacobian (3, n + 1)."""
        assert target.rotation is not None
        e = orientation_error(target.rotation, robot.tcp_pose(x[:n])[:3, :3])
        J = error_jacobian(e, target.rotation, robot.jacobian(x[:n])[3:])
        return e, np.hstack([J, np.zeros((3, 1))])

    def pose_error(x: np.ndarray) -> np.ndarray:
        e = robot.tcp_pose(x[:n])[:3, 3] - target.position
        if rows == 6 and not axes:
            e = np.concatenate([e, orientation(x)[0]])
        return e

    def pose_jacobian(x: np.ndarray) -> np.ndarray:
        J = np.hstack([robot.jacobian(x[:n])[:3], np.zeros((3, 1))])
        if rows == 6 and not axes:
            J = np.vstack([J, orientation(x)[1]])
        return J

    half = np.asarray(tol, dtype=float)[bounded] / 2.0 if axes else np.empty(0)

    def turn(x: np.ndarray) -> np.ndarray:
        e = orientation(x)[0][bounded]
        return np.concatenate([half - e, half + e])

    def turn_jacobian(x: np.ndarray) -> np.ndarray:
        J = orientation(x)[1][bounded]
        return np.vstack([-J, J])

    def load(x: np.ndarray) -> np.ndarray:
        r = ratios(x[:n])
        return np.concatenate([x[n] - r, x[n] + r])

    def load_jacobian(x: np.ndarray) -> np.ndarray:
        G = ratio_jacobian(x[:n])
        ones = np.ones((n, 1))
        return np.vstack([np.hstack([-G, ones]), np.hstack([G, ones])])

    q0 = np.clip(np.asarray(q0, dtype=float), robot.lower, robot.upper)
    x0 = np.concatenate([q0, [float(np.max(np.abs(ratios(q0))))]])
    bounds = [(lo, hi) for lo, hi in zip(robot.lower, robot.upper, strict=True)] + [(0.0, None)]
    from scipy.optimize import minimize  # 0.4 s to import: only when the stage needs it

    result = minimize(
        lambda x: x[n],
        x0,
        jac=lambda x: np.eye(n + 1)[n],
        method="SLSQP",
        bounds=bounds,
        constraints=[
            {"type": "eq", "fun": pose_error, "jac": pose_jacobian},
            {"type": "ineq", "fun": load, "jac": load_jacobian},
        ]
        + ([{"type": "ineq", "fun": turn, "jac": turn_jacobian}] if axes and len(half) else []),
        options={"maxiter": iterations, "ftol": 1e-10},
    )
    q, _, _, ok = solve_from(
        robot, target, np.clip(result.x[:n], robot.lower, robot.upper), settings
    )
    if not ok or not robot.within_limits(q):
        return None
    return q, float(np.max(np.abs(ratios(q))))
