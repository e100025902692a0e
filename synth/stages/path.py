"""Stage 4, path: a cubic joint-space path from start to goal within limits and torques.

The torques are certified between samples, not only at them. Along one cubic segment every
joint moves monotonically, in the same proportion, so over a sample interval the payload
torque of revolute joint i, ``tau_i = -z_i . (r_i x f + n)`` with ``r_i`` from the joint to
the TCP, changes by at most ``|f| (2 l_i A_i + B_i) + |n| A_i``, where ``A_i`` sums the
revolute |dq_j| before joint i (how far its axis turns), ``B_i`` sums ``|dq_j| l_j`` from
joint i on (how far the TCP moves relative to the joint), and ``l_i`` bounds ``|r_i|`` over
the interval: its smaller end value (from :class:`~synth.chain.ChainBatch`'s FK) plus
``B_i``, tried when the chain length ``L_i`` as lever is not enough. A prismatic joint's
``-z_i . f`` changes by at most ``|f| A_i``. The modules' weight, when asked for, adds the same
terms with the weight beyond joint i and the chain length ``L_i`` as lever. An interval holds
when ``(|tau_i(t_k)| + |tau_i(t_k+1)| + b_i) / 2 <= tau_max_i`` for every joint; intervals
that do not are bisected (:mod:`synth.certify`). Joint limits need no such care: a cubic
segment between two configurations within the limits stays within them.
"""

from __future__ import annotations

import itertools

import numpy as np

from synth.certify import certify
from synth.chain import ChainBatch, ChainSpec
from synth.ik import distinct, seed_rng
from synth.path import JointPath, sample_times
from synth.robot import Robot
from synth.solutions import search_solutions
from synth.stages.base import (
    LIMIT_RTOL,
    Candidate,
    Context,
    PerCandidateStage,
    Verdict,
    torque_ratio,
)
from synth.stages.static import describe_excess, holding_torques, holds_payload
from synth.task import Task


class TorqueCertifier:
    """The bound of the module docstring for one robot and task."""

    @classmethod
    def of(cls, robot: Robot, task: Task) -> TorqueCertifier:
        """The robot's certifier for the task (kept in ``robot.cache``)."""
        key = ("torque", id(task))
        certifier = robot.cache.get(key)
        if certifier is None:
            certifier = robot.cache[key] = cls(robot, task)
        assert isinstance(certifier, TorqueCertifier)
        return certifier

    def __init__(self, robot: Robot, task: Task):
        self.robot = robot
        self.task = task
        force, moment, gravity = task.load_base
        radius = max(m.radius for m in robot.composition.modules) if robot.composition else 0.0
        self.f = float(np.linalg.norm(force))
        self.n = float(np.linalg.norm(moment))
        self.weight = (
            float(np.linalg.norm(gravity)) * robot.mass_beyond
            if gravity is not None
            else np.zeros(robot.nq)
        )
        self.L = robot.lever_bounds + radius
        self.chain = (
            ChainBatch.stack([ChainSpec.from_composition(robot.composition)])
            if robot.composition
            else None
        )
        self.revolute = ~robot.prismatic
        self.limit = robot.effort * (1.0 + LIMIT_RTOL)

    def _moves(self, dq: np.ndarray, lever: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        turn = dq * self.revolute
        A = np.cumsum(turn, axis=1) - turn
        B = np.cumsum((dq * np.where(self.robot.prismatic, 1.0, lever))[:, ::-1], axis=1)[:, ::-1]
        return A, B

    def bound(self, dq: np.ndarray, lever0: np.ndarray, lever1: np.ndarray) -> np.ndarray:
        """b (k, nq) for |dq| (k, nq) over k intervals with TCP levers |r_i| at their ends [m]."""
        A, B_global = self._moves(dq, self.L)
        lever = np.minimum(np.minimum(lever0, lever1) + B_global, self.L)
        _, B = self._moves(dq, lever)
        payload = np.where(
            self.robot.prismatic, self.f * A, self.f * (2.0 * lever * A + B) + self.n * A
        )
        weight = np.where(
            self.robot.prismatic, self.weight * A, self.weight * (2.0 * self.L * A + B_global)
        )
        return payload + weight

    def values(self, Q: np.ndarray) -> np.ndarray:
        """Torques [N m | N] at configurations Q, shape (k, nq)."""
        robot, task = self.robot, self.task
        return np.array([holding_torques(robot, task, q) for q in Q]).reshape(len(Q), robot.nq)

    def violates(self, tau: np.ndarray) -> np.ndarray:
        """Rows whose torques exceed the limits, shape (k,)."""
        return np.any(np.abs(tau) > self.limit, axis=1)

    def _levers(self, Q: np.ndarray) -> np.ndarray:
        """TCP levers (k, nq) [m] of revolute joints (prismatic entries are not used)."""
        if len(Q) <= 8 or self.chain is None:  # Pinocchio is quicker for a few
            return np.array([self.robot.levers(q) for q in Q]).reshape(Q.shape)
        return self.chain.levers(Q.T).T

    def holds(
        self, tau0: np.ndarray, tau1: np.ndarray, q0: np.ndarray, q1: np.ndarray
    ) -> np.ndarray:
        """Whether each interval is certified from its ends, shape (k,): first with the chain
        length as every lever, then, where that fails, with the levers at the ends."""
        dq = np.abs(q1 - q0)
        ends = np.abs(tau0) + np.abs(tau1)
        L = np.broadcast_to(self.L, dq.shape)
        ok = np.all((ends + self.bound(dq, L, L)) / 2.0 <= self.limit, axis=1)
        redo = np.flatnonzero(~ok)
        if len(redo):
            b = self.bound(dq[redo], self._levers(q0[redo]), self._levers(q1[redo]))
            ok[redo] = np.all((ends[redo] + b) / 2.0 <= self.limit, axis=1)
        return ok


def check_path(robot: Robot, task: Task, path: JointPath, dt: float) -> tuple[bool, str, float]:
    """Limits at every sample of dt; torques certified over the whole path.

    Returns:
        (ok, reason, peak sampled torque ratio max |tau_i| / tau_max_i).
    """
    times = np.union1d(sample_times(dt), path.breaks)
    Q = path.at(times)
    outside = (robot.lower - 1e-9 > Q) | (robot.upper + 1e-9 < Q)
    if outside.any():
        k, j = np.argwhere(outside)[0]
        return (
            False,
            (
                f"joint {j + 1} at {Q[k, j]:.4f} leaves [{robot.lower[j]:.4f}, "
                f"{robot.upper[j]:.4f}] at t = {times[k]:.3f}"
            ),
            np.inf,
        )
    certifier = TorqueCertifier.of(robot, task)
    tau = certifier.values(Q)
    over = np.flatnonzero(certifier.violates(tau))
    if len(over):
        k = over[0]
        return (
            False,
            describe_excess(robot, tau[k], f"at t = {times[k]:.3f}"),
            float(np.max(torque_ratio(tau[k], robot.effort))),
        )
    peak = float(np.max(torque_ratio(tau, robot.effort)))
    result = certify(path, times, tau, certifier.values, certifier.holds, certifier.violates)
    if result.ok:
        return True, "", peak
    assert result.values is not None
    if result.violated:
        return (
            False,
            describe_excess(robot, result.values, f"at t = {result.t:.4f}"),
            max(peak, float(np.max(torque_ratio(result.values, robot.effort)))),
        )
    assert result.end_values is not None
    ratio = np.maximum(np.abs(result.values), np.abs(result.end_values)) / robot.effort
    j = int(np.argmax(ratio))
    return (
        False,
        (
            f"joint {j + 1} comes within {100 * (1 - ratio[j]):.2g} % of its limit near "
            f"t = {result.t:.4f}, too close to certify between samples"
        ),
        peak,
    )


def solution_pairs(
    q_start: tuple[np.ndarray, ...], q_goal: tuple[np.ndarray, ...]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """All (start, goal) solution pairs, the closest in joint space (inf-norm) first."""
    pairs = list(itertools.product(q_start, q_goal))
    return sorted(pairs, key=lambda p: float(np.max(np.abs(p[1] - p[0]))))


SEARCH_COUNT = 8
"""Further solutions holding the payload searched per target when every kept pair fails."""
SEARCH_PAIRS = 32
"""Most new solution pairs (closest first) tried after that search."""


def more_solutions(
    robot: Robot, task: Task, candidate: Candidate
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Up to SEARCH_COUNT further solutions at the start and at the goal that hold the payload,
    from a search of each target's solution set (random seeds and null-space walks,
    :func:`synth.solutions.search_solutions`) seeded by the composition's own generator."""
    rng = seed_rng(task.seed, f"{candidate.name}:path sets")
    found = []
    for waypoint, kept in ((task.start, candidate.q_start), (task.goal, candidate.q_goal)):
        search = search_solutions(
            robot,
            task.target(waypoint),
            task.ik_settings(waypoint),
            rng,
            SEARCH_COUNT + len(kept),
            starts=kept,
            accept=lambda q: holds_payload(robot, task, q),
            seeds=2 * SEARCH_COUNT,
            rounds=1,
        )
        found.append(tuple(q for q in search.accepted if distinct(list(kept), q)))
    return found[0], found[1]


class PathStage(PerCandidateStage):
    """Tries solution pairs, closest first, until one cubic path holds limits and torques;
    when every pair of the kept solutions fails, searches more solutions of both targets and
    tries the new pairs."""

    name = "path"
    title = "obstacle-free path"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        robot = context.robot(candidate.composition)
        pairs = solution_pairs(candidate.q_start, candidate.q_goal)
        first_reason = ""
        for q_s, q_g in pairs:
            path = JointPath.cubic(q_s, q_g)
            ok, reason, peak = check_path(robot, task, path, task.dt)
            if ok:
                return Verdict(
                    True, "", candidate.but(path=path, data={"path_peak_ratio": round(peak, 6)})
                )
            first_reason = first_reason or reason
        new_start, new_goal = more_solutions(robot, task, candidate)
        starts, goals = candidate.q_start + new_start, candidate.q_goal + new_goal
        tried = set((a.tobytes(), b.tobytes()) for a, b in pairs)
        extra = [
            (a, b)
            for a, b in solution_pairs(starts, goals)
            if (a.tobytes(), b.tobytes()) not in tried
        ][:SEARCH_PAIRS]
        for q_s, q_g in extra:
            path = JointPath.cubic(q_s, q_g)
            ok, _, peak = check_path(robot, task, path, task.dt)
            if ok:
                data = {
                    "path_peak_ratio": round(peak, 6),
                    "path_searched": [len(new_start), len(new_goal)],
                }
                return Verdict(
                    True, "", candidate.but(q_start=starts, q_goal=goals, path=path, data=data)
                )
        tried_text = (
            "the only solution pair"
            if len(pairs) == 1
            else f"the closest of {len(pairs)} solution pairs; every pair fails"
        )
        searched = (
            f"; the closest {len(extra)} new pairs of {len(new_start)} start and "
            f"{len(new_goal)} goal solutions found by a search, holding the payload, fail too"
        )
        return Verdict(False, f"path: {first_reason} ({tried_text}{searched})", candidate)
