"""The verdict terms of survivors, recomputed by independent means."""

from __future__ import annotations

import numpy as np

from synth.funnel.synthesis import SynthesisResult
from synth.model.composition import Enumeration
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.robot import Robot


def finite_difference_jacobian(robot: Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    columns = []
    for j in range(robot.nq):
        e = np.zeros(robot.nq)
        e[j] = h
        columns.append((robot.tcp_position(q + e) - robot.tcp_position(q - e)) / (2 * h))
    return np.array(columns).T


def test_terms_match_independent_computations(ranked_run: SynthesisResult) -> None:
    task = ranked_run.task
    enumeration = Enumeration(ranked_run.library, task.min_dof, task.max_dof)
    assert ranked_run.survivors
    for record in ranked_run.survivors[:4]:
        terms = record.data["terms"]
        robot = Robot.from_composition(enumeration.at(record.index))
        path = JointPath(np.asarray(record.data["path_waypoints"]))
        _, Q = path.sample(task.dt)
        force, moment, _ = task.load_base
        # torques with Pinocchio, sample by sample (the terms use the batched chain)
        tau = np.array([robot.static_torques(q, force, moment) for q in Q])
        ratio = np.abs(tau) / robot.effort
        assert np.isclose(terms["peak_torque"], ratio.max(), rtol=1e-9)
        assert np.isclose(terms["margin_start"], 1 - ratio[0].max(), rtol=1e-9)
        assert np.isclose(terms["margin_goal"], 1 - ratio[-1].max(), rtol=1e-9)
        energy = np.abs(0.5 * (tau[1:] + tau[:-1]) * np.diff(Q, axis=0)).sum()
        assert np.isclose(terms["energy"], energy, rtol=1e-9)
        # joint travel: the closed form against a fine sampling (each segment is monotone)
        _, fine = path.sample(task.dt / 20)
        assert np.isclose(terms["joint_path_length"], np.abs(np.diff(fine, axis=0)).sum())
        # the TCP path length: the obstacle stage measured it from Pinocchio's FK
        assert np.isclose(terms["path_length"], record.data["obstacles"]["path_length"])
        # manipulability from a finite-difference Jacobian's singular values
        measures = [
            np.prod(np.linalg.svd(finite_difference_jacobian(robot, q), compute_uv=False)[:3])
            for q in (Q[0], Q[-1])
        ]
        assert np.isclose(terms["manipulability"], min(measures), rtol=1e-5)
        fine_check = record.data["obstacles"]["fine_check"]
        # obstacle pairs only, pair by pair (the term takes Coal's closest obstacle pair)
        collisions = Problem.of(robot, task).collisions
        world = [i for i, (_, other) in enumerate(collisions.pairs) if other >= 0]
        nearest = min(collisions.distances(q)[world].min() for q in Q)
        assert np.isclose(terms["clearance"], nearest, atol=1e-12)
        assert terms["clearance"] >= fine_check["min_clearance"] - 1e-9 and nearest > 0
        assert terms["peak_torque"] <= fine_check["peak_torque_ratio"] + 1e-12
        assert terms["price"] == sum(m.price for m in enumeration.at(record.index).modules)
