"""The verdict cost terms of a survivor, computed from its final joint path.

The path is sampled at the task's dt (t = 0, dt, ..., 1); in the base frame:

* ``peak_torque``: max over samples and joints of ``|tau_i| / tau_max_i`` for the holding
  torques ``tau = -J^T F`` (plus the modules' weight when the task asks for it);
* ``margin_start``, ``margin_goal``: ``1 - max_i |tau_i| / tau_max_i`` at the first and the
  last configuration;
* ``path_length``: ``sum_k |p(t_k+1) - p(t_k)|`` of the TCP [m];
* ``joint_path_length``: ``sum_i sum_k |q_i(t_k+1) - q_i(t_k)|`` [rad + m] (each cubic segment
  moves every joint monotonically, so this is exactly the sum of the waypoint differences);
* ``energy``: ``sum_k sum_i |(tau_i(t_k) + tau_i(t_k+1)) / 2 * (q_i(t_k+1) - q_i(t_k))|`` [J]:
  the work of the holding torques, trapezoidal, with no recovery of negative work;
* ``manipulability``: ``min`` over the start and the goal of ``sqrt(det(J_v J_v^T))``
  (Yoshikawa's measure of the position Jacobian);
* ``clearance``: the smallest signed distance between the robot and an obstacle along the
  path [m] (Coal, at the samples; None without obstacles). The distances between the robot's
  own bodies are left out: on chains of the paper's modules their minimum is a constant of the
  geometry (0.05 m for most survivors), which would say nothing about the task.

The payload torques and the TCP come from the batched chain kinematics in one call for all
samples; the Jacobians at the ends from Pinocchio.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from synth.funnel.obstacles import fine_torques
from synth.model.costs import module_terms
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import torque_ratio


def manipulability(robot: Robot, q: np.ndarray) -> float:
    """Yoshikawa's ``sqrt(det(J_v J_v^T))`` of the TCP's position Jacobian at q."""
    Jv = robot.jacobian(q)[:3]
    return float(np.sqrt(max(0.0, float(np.linalg.det(Jv @ Jv.T)))))


def tcp_positions(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """TCP positions (m, 3) in the base frame [m] at configurations Q (m, nq)."""
    if robot.composition is None:
        return np.array([robot.tcp_position(q) for q in Q])
    batch = ChainBatch.stack([ChainSpec.from_composition(robot.composition)])
    p_tcp, _, _ = batch.forward(np.ascontiguousarray(Q.T))
    return p_tcp.T


def verdict_terms(
    problem: Problem, path: JointPath, data: Mapping[str, Any]
) -> dict[str, float | None]:
    """The verdict terms of a survivor's final path (see the module docstring).

    Args:
        problem: The composition's problem (robot, task, loads, collision model).
        path: The final path (the obstacle planner's, else the obstacle-free one).
        data: The record's data (unused by the terms so far; for terms from the stages).
    """
    robot, task = problem.robot, problem.task
    times, Q = path.sample(task.dt)
    planned = data.get("obstacles")
    stops = planned.get("goal_waypoints") if isinstance(planned, Mapping) else None
    segment = problem.segment_at(path, stops, times)
    tau = np.zeros_like(Q)
    for k in np.unique(segment):  # each sample under its segment's load
        tau[segment == k] = fine_torques(robot, problem.loads[k], Q[segment == k])
    ratio = torque_ratio(tau, robot.effort).max(axis=1)
    dq = np.diff(Q, axis=0)
    energy = float(np.abs(0.5 * (tau[1:] + tau[:-1]) * dq).sum())
    tcp = tcp_positions(robot, Q)
    clearance = None
    if task.obstacles or task.floor is not None:
        distances, _ = problem.collisions.clearances_along(Q)
        clearance = float(distances[:, 0].min())
    return {
        "peak_torque": float(ratio.max()),
        "margin_start": float(1.0 - ratio[0]),
        "margin_goal": float(1.0 - ratio[-1]),
        "path_length": float(np.linalg.norm(np.diff(tcp, axis=0), axis=1).sum()),
        "joint_path_length": float(np.abs(np.diff(path.waypoints, axis=0)).sum()),
        "energy": energy,
        "manipulability": min(manipulability(robot, Q[0]), manipulability(robot, Q[-1])),
        "clearance": clearance,
    }


def survivor_terms(
    problem: Problem, path: JointPath | None, data: Mapping[str, Any]
) -> dict[str, float | None]:
    """Every term of a survivor: the module terms, then the verdict terms (None without a
    path)."""
    assert problem.robot.composition is not None
    terms = module_terms(problem.robot.composition.modules)
    if path is None:
        from synth.model.costs import VERDICT_TERMS

        terms.update(dict.fromkeys(VERDICT_TERMS))
    else:
        terms.update(verdict_terms(problem, path, data))
    return terms
