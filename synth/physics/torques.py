"""Torques under the payload: holding torques (eq. 4), the limit test (eq. 5) and its certificate
along a joint path.

Along a path the torques are certified between samples, not only at them. Along one cubic segment
every joint moves monotonically, in the same proportion, so over a sample interval the payload
torque of revolute joint i, ``tau_i = -z_i . (r_i x f + n)`` with ``r_i`` from the joint to
the TCP, changes by at most ``|f| (2 l_i A_i + B_i) + |n| A_i``, where ``A_i`` sums the
revolute |dq_j| before joint i (how far its axis turns), ``B_i`` sums ``|dq_j| l_j`` from
joint i on (how far the TCP moves relative to the joint), and ``l_i`` bounds ``|r_i|`` over
the interval: its smaller end value (from :class:`~synth.physics.chain.ChainBatch`'s FK) plus
``B_i``, tried when the chain length ``L_i`` as lever is not enough. A prismatic joint's
``-z_i . f`` changes by at most ``|f| A_i``. The modules' weight, when asked for, adds the same
terms with the weight beyond joint i and the chain length ``L_i`` as lever. An interval holds
when ``(|tau_i(t_k)| + |tau_i(t_k+1)| + b_i) / 2 <= tau_max_i`` for every joint; intervals
that do not are bisected (:mod:`synth.physics.certify`). Joint limits need no such care: a cubic
segment between two configurations within the limits stays within them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from synth.model.task import Task
from synth.physics.certify import certify
from synth.physics.chain import ChainBatch
from synth.physics.path import JointPath, times_with
from synth.physics.robot import Robot
from synth.physics.solutions import chain_of

LIMIT_RTOL = 1e-9
"""Relative tolerance on torque limits: |tau| <= tau_max (1 + 1e-9) absorbs rounding."""


def torque_ratio(tau: np.ndarray, effort: np.ndarray) -> np.ndarray:
    """|tau_i| / tau_max_i per joint."""
    return np.abs(tau) / effort


def unit(robot: Robot, joint: int) -> str:
    """The unit of a joint's torque: N m (revolute) or N (prismatic)."""
    return "N" if robot.prismatic[joint] else "N m"


@dataclass(frozen=True, eq=False)
class Load:
    """What the joints hold, in the robot's base axes (eqs. 4-5).

    Attributes:
        force: Force the payload exerts on the TCP [N], shape (3,).
        moment: Moment the payload exerts on the TCP [N m], shape (3,).
        gravity: Gravity [m/s^2] for the modules' own weight, or None without it.
    """

    force: np.ndarray
    moment: np.ndarray
    gravity: np.ndarray | None = None

    @classmethod
    def of(cls, task: Task) -> Load:
        """The task's payload (``Task.load_base``)."""
        return cls(*task.load_base)

    @cached_property
    def force_only(self) -> bool:
        """No moment and no modules' weight: the torques are ``-J^T f`` alone (one Pinocchio
        call, :meth:`~synth.physics.robot.Robot.force_torques`)."""
        return self.gravity is None and not np.any(self.moment)

    @property
    def key(self) -> tuple[float, ...]:
        """A hashable value of the load (equal loads, equal keys)."""
        gravity = () if self.gravity is None else tuple(self.gravity.tolist())
        return (*self.force.tolist(), *self.moment.tolist(), *gravity)

    def describe(self) -> str:
        """E.g. 'force [0, 0, -50] N, moment [0, 0, 0] N m' (base axes)."""
        f = ", ".join(f"{v:g}" for v in self.force)
        n = ", ".join(f"{v:g}" for v in self.moment)
        return f"force [{f}] N, moment [{n}] N m"


def holding_torques(robot: Robot, load: Load, q: np.ndarray) -> np.ndarray:
    """Joint torques/forces [N m | N] that hold the load at q (base frame)."""
    if load.force_only:
        return robot.force_torques(q, load.force)
    return robot.static_torques(q, load.force, load.moment, gravity=load.gravity)


def holds_payload(robot: Robot, load: Load, q: np.ndarray) -> bool:
    """|tau_i| <= tau_max_i for every joint at q (eq. 5's test, relative tolerance 1e-9)."""
    tau = holding_torques(robot, load, q).tolist()  # Python floats: quicker for a few joints
    return all(abs(t) <= limit for t, limit in zip(tau, _limits(robot), strict=True))


def _limits(robot: Robot) -> list[float]:
    """tau_max (1 + LIMIT_RTOL) per joint (kept in ``robot.cache``)."""
    limits = robot.cache.get("torque limits")
    if limits is None:
        limits = robot.cache["torque limits"] = (robot.effort * (1.0 + LIMIT_RTOL)).tolist()
    assert isinstance(limits, list)
    return limits


def describe_excess(robot: Robot, tau: np.ndarray, where: str) -> str:
    """'joint 3 needs 97.4 N m > 80 N m at the goal' for the most overloaded joint."""
    ratio = torque_ratio(tau, robot.effort)
    j = int(np.argmax(ratio))
    u = unit(robot, j)
    need, limit = abs(float(tau[j])), float(robot.effort[j])
    digits = 1
    while digits < 9 and f"{need:.{digits}f}" == f"{limit:.{digits}f}":
        digits += 1
    return f"joint {j + 1} needs {need:.{digits}f} {u} > {limit:g} {u} {where}"


class TorqueCertifier:
    """The bound of the module docstring for one robot and load."""

    @classmethod
    def of(cls, robot: Robot, load: Load) -> TorqueCertifier:
        """The robot's certifier for the load (kept in ``robot.cache``)."""
        key = ("torque", load.key)
        certifier = robot.cache.get(key)
        if certifier is None:
            certifier = robot.cache[key] = cls(robot, load)
        assert isinstance(certifier, TorqueCertifier)
        return certifier

    def __init__(self, robot: Robot, load: Load):
        self.robot = robot
        self.load = load
        force, moment, gravity = load.force, load.moment, load.gravity
        radius = max(m.radius for m in robot.composition.modules) if robot.composition else 0.0
        self.f = float(np.linalg.norm(force))
        self.n = float(np.linalg.norm(moment))
        self.weight = (
            float(np.linalg.norm(gravity)) * robot.mass_beyond
            if gravity is not None
            else np.zeros(robot.nq)
        )
        self.L = robot.lever_bounds + radius
        self.revolute = ~robot.prismatic
        self.limit = robot.effort * (1.0 + LIMIT_RTOL)

    @cached_property
    def chain(self) -> ChainBatch | None:
        """The robot's chain for batched levers (built when first needed; None without a
        composition)."""
        if self.robot.composition is None:
            return None
        return ChainBatch.stack([chain_of(self.robot)])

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
        load = self.load
        return self.robot.static_torques_many(Q, load.force, load.moment, gravity=load.gravity)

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
        ok = np.all((ends + self._bound_at_length(dq)) / 2.0 <= self.limit, axis=1)
        redo = np.flatnonzero(~ok)
        if len(redo):
            if len(redo) <= 8 or self.chain is None:
                lever0, lever1 = self._levers(q0[redo]), self._levers(q1[redo])
            else:  # both ends in one batch (the same values, column by column)
                lever0, lever1 = np.split(self._levers(np.concatenate([q0[redo], q1[redo]])), 2)
            b = self.bound(dq[redo], lever0, lever1)
            ok[redo] = np.all((ends[redo] + b) / 2.0 <= self.limit, axis=1)
        return ok

    @cached_property
    def _magnitudes(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """|tau_i| = |J_i . f| at each row of Q (m, nq), compiled
        (:func:`synth.physics.kernels.force_torque_rows`), for a force alone on a robot
        built from a composition; None otherwise."""
        chain = self.chain
        if chain is None or not self.load.force_only:
            return None
        from synth.physics import kernels

        revolute, sliding, R, p = chain.first
        force = np.asarray(self.load.force, dtype=float)

        def magnitudes(Q: np.ndarray) -> np.ndarray:
            out = np.empty(Q.shape)
            kernels.force_torque_rows(Q, force, revolute, sliding, R, p, out)
            return out

        return magnitudes

    def passes_surely(self, path: JointPath, dt: float) -> bool:
        """True when :func:`check_path` surely passes the path at step dt: its samples within
        the limits, and from the compiled torque magnitudes of a force alone every sample
        and every interval's bound with the chain length as the lever (:meth:`holds`' first
        test) more than ``SLACK x (1 + limit)`` below the limits (far above the rounding of
        either torque). False says nothing: :func:`check_path` decides (it bisects, takes the
        levers at the ends, finds the excess)."""
        magnitudes = self._magnitudes
        if magnitudes is None:
            return False
        _, Q = path.samples(dt)
        low, high, room = self._settled
        if (low > Q).any() or (high < Q).any():
            return False
        tau = magnitudes(Q)
        if not (tau <= room).all():
            return False
        bound = self._bound_at_length(np.abs(Q[1:] - Q[:-1]))
        return bool(((tau[:-1] + tau[1:] + bound) / 2.0 <= room).all())

    @cached_property
    def _settled(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`passes_surely`'s bounds: the limits as :func:`check_path` widens them, and
        the torques' room below their limits."""
        robot = self.robot
        return robot.lower - 1e-9, robot.upper + 1e-9, self.limit - SLACK * (1.0 + self.limit)

    def _bound_at_length(self, dq: np.ndarray) -> np.ndarray:
        """:meth:`bound` with the chain length as the lever at both ends (then the lever is
        the chain length: ``min(L + B, L) = L``), the same values with half the work."""
        A, B = self._moves(dq, self.L)
        payload = np.where(
            self.robot.prismatic, self.f * A, self.f * (2.0 * self.L * A + B) + self.n * A
        )
        weight = np.where(
            self.robot.prismatic, self.weight * A, self.weight * (2.0 * self.L * A + B)
        )
        return payload + weight


SLACK = 1e-9
"""Compiled torques settle a joint's load only more than SLACK x (1 + limit) [N m | N] from
its limit (:meth:`TorqueCertifier.passes_surely`, the edge checker's state test); closer,
Pinocchio's torques decide."""

COARSE = 8
""":func:`check_path` evaluates every ``COARSE``-th sample first: an overloaded path is
usually overloaded over many samples, and then only those before the first coarse excess
are needed to find the first excess."""


def _first_excess(certifier: TorqueCertifier, Q: np.ndarray) -> tuple[np.ndarray, int | None]:
    """The torques at the samples Q (m, nq) and the first sample that exceeds a limit (None:
    none), from the coarse samples first (:data:`COARSE`). The torques are per configuration
    (the same values however the samples are grouped); where a sample exceeds, only the rows
    up to the first excess are filled in."""
    tau = np.empty(Q.shape)
    coarse = np.arange(0, len(Q), COARSE)
    tau[coarse] = certifier.values(Q[coarse])
    bad = np.flatnonzero(certifier.violates(tau[coarse]))
    fine = np.arange(coarse[bad[0]] if len(bad) else len(Q))
    fine = fine[fine % COARSE != 0]
    tau[fine] = certifier.values(Q[fine])
    if not len(bad):
        over = np.flatnonzero(certifier.violates(tau))
        return tau, (int(over[0]) if len(over) else None)
    first = int(coarse[bad[0]])
    over = np.flatnonzero(certifier.violates(tau[:first]))
    return tau, (int(over[0]) if len(over) else first)


def fails_at_coarse(robot: Robot, load: Load, path: JointPath, dt: float) -> bool:
    """True when a coarse sample of the path (every :data:`COARSE`-th of :func:`check_path`'s)
    exceeds a torque limit: then :func:`check_path` fails (at the limits or at a torque
    excess no later than that sample), and this tells it from 1/COARSE of the samples.
    False says nothing (the path may still fail)."""
    times = times_with(dt, path.breaks)[::COARSE]
    certifier = TorqueCertifier.of(robot, load)
    return bool(certifier.violates(certifier.values(path.at(times))).any())


def check_path(robot: Robot, load: Load, path: JointPath, dt: float) -> tuple[bool, str, float]:
    """Limits at every sample of dt; torques under the load certified over the whole path.

    Returns:
        (ok, reason, peak sampled torque ratio max |tau_i| / tau_max_i).
    """
    times, Q = path.samples(dt)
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
    certifier = TorqueCertifier.of(robot, load)
    tau, k = _first_excess(certifier, Q)
    if k is not None:
        return (
            False,
            describe_excess(robot, tau[k], f"at t = {times[k]:.3f}"),
            float(np.max(torque_ratio(tau[k], robot.effort))),
        )
    peak = float(np.max(torque_ratio(tau, robot.effort)))
    result = certify(path, times, tau, certifier.values, certifier.holds, certifier.violates, Q=Q)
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
