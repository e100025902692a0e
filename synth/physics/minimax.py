"""Local minimax of the joints' load ratios on a target, by sequential quadratic programming.

For one robot, from a configuration q0 near a target, find q that minimises the worst load
ratio ``t = max_i |tau_i(q)| / tau_max_i`` (``tau = g(q) - J(q)^T F``, any load the caller's
torque function gives) subject to the TCP on the target and q within its limits::

    minimise t  over (q, t)
    subject to  t - tau_i(q) / tau_max_i >= 0,  t + tau_i(q) / tau_max_i >= 0,
                p_tcp(q) - p_target = 0  (and the orientation error, for 6-D targets),
                lower <= q <= upper.

scipy's SLSQP solves it from q0 (torque gradients by central differences, the TCP constraint's
Jacobian from Pinocchio). The result is then brought to the IK tolerance with
:func:`synth.physics.ik.solve_from`; the caller checks what it keeps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from synth.model.targets import IKSettings, Target
from synth.physics.ik import solve_from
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

    def pose_error(x: np.ndarray) -> np.ndarray:
        T = robot.tcp_pose(x[:n])
        e = T[:3, 3] - target.position
        if rows == 6:
            assert target.rotation is not None
            e = np.concatenate([e, pin.log3(T[:3, :3] @ target.rotation.T)])
        return e

    def pose_jacobian(x: np.ndarray) -> np.ndarray:
        J = robot.jacobian(x[:n])[:rows]
        return np.hstack([J, np.zeros((rows, 1))])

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
        ],
        options={"maxiter": iterations, "ftol": 1e-10},
    )
    q, _, _, ok = solve_from(
        robot, target, np.clip(result.x[:n], robot.lower, robot.upper), settings
    )
    if not ok or not robot.within_limits(q):
        return None
    return q, float(np.max(np.abs(ratios(q))))
