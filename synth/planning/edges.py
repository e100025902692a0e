"""Certified joint-space edges with a deterministic cost count, for the sampling planners.

A state is valid when it is within the limits, collision-free (obstacles and self) and holds
the payload (:func:`~synth.physics.torques.holds_payload`). An edge between two valid states is
the single cubic segment between them (a straight line in joint space), valid when certified
as :func:`~synth.planning.avoidance.segment_ok` certifies a segment: torques within the limits and
no
collision anywhere between its samples, not only at them. Edges are sampled with a step of at most
:data:`EDGE_STEP` in every joint (the certificate bisects where the samples are not enough).

Every configuration whose collision distances are computed counts as one *evaluation*; the
planners' budgets are counted in evaluations, so that a verdict does not depend on how fast
the machine is.
"""

from __future__ import annotations

import functools
import math
import operator
import re
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from synth.physics.collision import Contact
from synth.physics.path import JointPath, cubic_blend
from synth.physics.problem import Problem
from synth.physics.robot import Robot
from synth.physics.torques import (
    LIMIT_RTOL,
    SLACK,
    Load,
    TorqueCertifier,
    check_path,
    describe_excess,
    holding_torques,
    holds_payload,
)

EDGE_STEP = 0.05
"""Largest joint step between the samples of an edge's check [rad | m]."""
SCREEN = 4
"""The screen before an edge's certificate looks at every SCREEN-th sample."""
DEPTH_SCALE = 0.05
"""A penetration of this depth [m] counts as a 100 % overload (:meth:`EdgeChecker.violation`)."""


class PayloadTest:
    """:func:`~synth.physics.torques.holds_payload` of one robot and load, with the limits
    taken once, for one configuration or several at once.

    The torques are :func:`~synth.physics.torques.holding_torques`' own (and, for several,
    :meth:`~synth.physics.robot.Robot.static_torques_many`'s, equal to them bit for bit), so
    the answers are ``holds_payload``'s whatever computes the torques."""

    def __init__(self, robot: Robot, load: Load):
        self.robot, self.load = robot, load
        self._limit = robot.effort * (1.0 + LIMIT_RTOL)
        self._limits = self._limit.tolist()
        self._torques: Callable[[np.ndarray], np.ndarray] = (
            robot.force_torques_of(load.force)
            if load.force_only
            else functools.partial(holding_torques, robot, load)
        )

    def __call__(self, q: np.ndarray) -> bool:
        """|tau_i| <= tau_max_i for every joint at q (nq,) float64, compared as Python floats
        (quicker than numpy for a few joints)."""
        return all(map(operator.le, map(abs, self._torques(q).tolist()), self._limits))

    def all(self, Q: np.ndarray) -> bool:
        """The test at every configuration of Q (m, nq) float64, in order, until one fails
        (the torques of a force alone one configuration at a time: ``static_torques_many``'s
        values, bit for bit; other loads' at once)."""
        if self.load.force_only:
            return all(map(self, Q))
        load = self.load
        tau = self.robot.static_torques_many(Q, load.force, load.moment, gravity=load.gravity)
        return bool((np.abs(tau) <= self._limit).all())


def describe_state(problem: Problem, q: np.ndarray, segment: int = 0) -> str:
    """Why q is not a valid state of a segment ('' when it is): its contact, or the load it
    drops."""
    robot, load = problem.robot, problem.loads[segment]
    if not robot.within_limits(q):
        return "outside the joint limits"
    contact: Contact | None = problem.collisions.first_contact(q)
    if contact is not None:
        return contact.describe()
    if not holds_payload(robot, load, q):
        return describe_excess(robot, holding_torques(robot, load, q), "").rstrip()
    return ""


class EdgeChecker:
    """State and edge validity for one problem's segment (its load), with a cache and an
    evaluation count.

    Attributes:
        evaluations: Configurations whose collision distances were computed so far.
        edge_failures: Why rejected edges failed, counted by the kind of failure.
    """

    def __init__(self, problem: Problem, segment: int = 0):
        self.problem = problem
        self.segment = segment
        self.robot = robot = problem.robot
        self.collisions = problem.collisions
        self.load = problem.loads[segment]
        self.holds = PayloadTest(robot, self.load)
        self._torques = TorqueCertifier.of(robot, self.load)
        self.evaluations = 0
        self.edge_failures: Counter[str] = Counter()
        self._edges: dict[bytes, bool] = {}
        self._screens: dict[bytes, bool] = {}
        self._states: dict[bytes, bool] = {}
        self._why: dict[bytes, tuple[int, float] | None] = {}  # an invalid state's contact
        self._kinds: dict[int, str] = {}  # a pair's failure kind
        # as Robot.within_limits, as Python floats (comparing 6 floats costs less than numpy)
        lower, upper = (robot.lower - 1e-9).tolist(), (robot.upper + 1e-9).tolist()
        self._limits = tuple(zip(lower, upper, strict=True))
        self._state, self._rows = self._compiled(robot.lower - 1e-9, robot.upper + 1e-9)

    def _compiled(
        self, low: np.ndarray, high: np.ndarray
    ) -> tuple[Callable[[np.ndarray], tuple[int, int, float]] | None, Callable[..., int] | None]:
        """The compiled state test and rows' load test (:func:`synth.physics.kernels.state`,
        ``force_holds_rows``) where the collision model has closed forms and the load is a
        force alone, else (None, None). Their load test settles only what is more than
        SLACK x (1 + limit) from a limit (far above the rounding of either torque)."""
        arguments = self.collisions.closed_forms
        if arguments is None or not self.load.force_only:
            return None, None
        from synth.physics import kernels

        limit = self.holds._limit
        force = np.asarray(self.load.force, dtype=float)
        load: tuple[Any, ...] = (force, limit, SLACK * (1.0 + limit))
        state: tuple[Any, ...] = (low, high, *load, *arguments)
        return (
            lambda q: kernels.state(q, *state),
            lambda Q: kernels.force_holds_rows(Q, *load, *arguments[:4]),
        )

    def state_ok(self, q: np.ndarray) -> bool:
        """Within limits, collision-free and holding the payload (one evaluation; cached)."""
        key = q.tobytes()
        known = self._states.get(key)
        if known is None:
            self.evaluations += 1
            known = self._states[key] = self._valid(q)
        return known

    def state_ok_at(self, key: bytes) -> bool:
        """:meth:`state_ok` of the configuration whose float64 bytes are ``key`` (as
        ``q.tobytes()``; a planner's state read once into bytes, the array built only when
        the cache does not know it)."""
        known = self._states.get(key)
        if known is None:
            return self.state_ok(np.frombuffer(key).copy())
        return known

    def screen_ok_at(self, a: bytes, b: bytes) -> bool:
        """:meth:`screen_ok` of the configurations whose float64 bytes are ``a`` and ``b``."""
        key = a + b
        known = self._edges.get(key)
        if known is None:
            known = self._screens.get(key)
        if known is None:
            known = self._screen(np.frombuffer(a).copy(), np.frombuffer(b).copy())
            self._screens[key] = self._screens[b + a] = known
        return known

    def _valid(self, q: np.ndarray) -> bool:
        if self._state is not None:
            return self._valid_compiled(q)
        for v, (low, high) in zip(q.tolist(), self._limits, strict=True):
            if v < low or v > high:  # as Robot.within_limits
                return False
        free = bool(self.collisions.free_prefix(q[None]))  # free by the closed forms
        return self._collision_free_and_holding(q, free=free, settled=True)

    def _collision_free_and_holding(self, q: np.ndarray, *, free: bool, settled: bool) -> bool:
        """The rest of :meth:`_valid` within the limits: the contact (:meth:`_contact`, unless
        ``free``; ``settled``: the closed forms not asked yet), then the load, each refusal's
        why kept."""
        contact = None if free else self._contact(q, settled=settled)
        if contact is not None:
            self._why[q.tobytes()] = contact
            return False
        if not self.holds(q):
            self._why[q.tobytes()] = None
            return False
        return True

    def _valid_compiled(self, q: np.ndarray) -> bool:
        """:meth:`_valid` from :func:`synth.physics.kernels.state`'s code, Coal and Pinocchio
        for what it leaves open."""
        assert self._state is not None
        code, pair, value = self._state(q)
        if code == 0:
            return True
        if code == 1:
            return False
        if code in (2, 5):
            self._why[q.tobytes()] = (int(pair), float(value)) if code == 2 else None
            return False
        # 3: neither free nor settled (Coal decides); 4: free, the load not settled
        return self._collision_free_and_holding(q, free=code == 4, settled=False)

    def failure(self, q: np.ndarray) -> tuple[str, str]:
        """(kind, reason) of an invalid state that :meth:`state_ok` refused, as
        :func:`failure_kind` of :func:`describe_state` (without computing its distances
        again)."""
        key = q.tobytes()
        if key not in self._why:
            why = describe_state(self.problem, q, self.segment)
            return failure_kind(why), why
        contact = self._why[key]
        if contact is None:  # collision-free, overloaded
            why = describe_excess(self.robot, holding_torques(self.robot, self.load, q), "")
            return failure_kind(why.rstrip()), why.rstrip()
        pair, clearance = contact
        why = self.collisions.contact(pair, clearance).describe()
        kind = self._kinds.get(pair)
        if kind is None:
            kind = self._kinds[pair] = failure_kind(why)
        return kind, why

    def failure_kind(self, q: np.ndarray) -> str:
        """The kind of :meth:`failure` alone (the reason's text is not built where the kind
        is known without it: an overloaded state's, a pair's seen before)."""
        key = q.tobytes()
        if key in self._why:
            contact = self._why[key]
            if contact is None:
                return "overloaded"  # failure_kind of describe_excess's 'joint j needs ...'
            if contact[0] in self._kinds:
                return self._kinds[contact[0]]
        return self.failure(q)[0]

    def violation(self, q: np.ndarray) -> float:
        """How far q is from valid (0 when :meth:`state_ok` accepted it): its collision's
        penetration depth [m] over :data:`DEPTH_SCALE`, plus the worst load ratio's excess
        over 1 (computed for colliding states too); inf outside the limits. For ranking
        invalid configurations (the start and goal sets' walks), after :meth:`state_ok`."""
        key = q.tobytes()
        if self.state_ok(q):
            return 0.0
        if key not in self._why:
            return math.inf
        contact = self._why[key]
        depth = 0.0 if contact is None else max(0.0, -contact[1])
        tau = holding_torques(self.robot, self.load, q)
        excess = max(0.0, float(np.max(np.abs(tau) / self.robot.effort, initial=0.0)) - 1.0)
        return depth / DEPTH_SCALE + excess

    def screen_ok(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The lazy test of the cubic segment from a to b (cached, in either direction): both
        ends valid states and every SCREEN-th of its samples collision-free and holding the
        payload, or, once the segment
        was certified, the certificate's answer. Necessary for :meth:`edge_ok`, not sufficient:
        a path of screened edges is certified edge by edge before it counts."""
        key = a.tobytes() + b.tobytes()
        known = self._edges.get(key)
        if known is None:
            known = self._screens.get(key)
        if known is None:
            known = self._screen(a, b)
            self._screens[key] = self._screens[b.tobytes() + a.tobytes()] = known
        return known

    def _screen(self, a: np.ndarray, b: np.ndarray) -> bool:
        for q in (a, b):  # RRTConnect's start tree leaves its new state to the motion check
            if not self.state_ok(q):
                self.edge_failures[self.failure_kind(q)] += 1
                return False
        longest = max(map(abs, (b - a).tolist()), default=0.0)  # np.abs(b - a).max()
        m = max(2, max(2, math.ceil(longest / EDGE_STEP)) // SCREEN)
        rest, s = _blends(m)
        Q = np.empty((m - 1, len(a)))  # JointPath.cubic(a, b).at(t), its interior samples
        k = 0
        while k < len(Q):  # free by the closed forms up to k; at k settled or Coal's
            k, contact = self.collisions.blend_free(a, b, rest, s, k, Q)
            if k == len(Q):
                break
            if contact is None:
                contact = self._contact(Q[k], settled=False)
            if contact is not None:
                self.evaluations += k + 1
                self._count_contact(*contact)
                return False
            k += 1
        self.evaluations += len(Q)
        settled = -1 if self._rows is None else self._rows(Q)
        if not (settled == 1 or (settled < 0 and self.holds.all(Q))):  # after the collisions
            self.edge_failures["overloaded"] += 1
            return False
        return True

    def _contact(self, q: np.ndarray, settled: bool = True) -> tuple[int, float] | None:
        """(pair, value [m]) of the closest pair at q when it is in contact, as
        :meth:`~synth.physics.collision.CollisionModel.first_contact` finds it, else None: from
        the closed forms where they settle it (unless ``settled`` is False: they were asked
        already), else from Coal."""
        contact = self.collisions.sure_contact(q) if settled else None
        if contact is not None:
            return contact
        d_world, i_world, d_own, i_own = self.collisions.clearances(q)
        if d_world <= 0.0 or d_own <= 0.0:
            return (i_world, d_world) if d_world <= d_own else (i_own, d_own)
        return None

    def _count_contact(self, pair: int, clearance: float) -> None:
        kind = self._kinds.get(pair)
        if kind is None:
            kind = self._kinds[pair] = failure_kind(
                self.collisions.contact(pair, clearance).describe()
            )
        self.edge_failures[kind] += 1

    def edge_ok(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The cubic segment from a to b certified (cached, in either direction).

        The same test as :func:`~synth.planning.avoidance.segment_ok` (certified free, then torques
        certified), after a screen at every SCREEN-th sample, in order, that stops at the
        first contact: it rejects most colliding edges before the certificate's work."""
        key = a.tobytes() + b.tobytes()
        known = self._edges.get(key)
        if known is None:
            known = self._check(JointPath(np.array([a, b])))
            self._edges[key] = self._edges[b.tobytes() + a.tobytes()] = known
        return known

    def _check(self, segment: JointPath) -> bool:
        a, b = segment.waypoints
        steps = max(2, math.ceil(float(np.max(np.abs(b - a), initial=0.0)) / EDGE_STEP))
        if not self.screen_ok(a, b):
            return False
        check = self.collisions.check_path(segment, 1.0 / steps)
        self.evaluations += check.samples
        if not check.free:
            assert check.contact is not None
            self.edge_failures[failure_kind(check.contact.describe())] += 1
            return False
        if self._torques.passes_surely(segment, 1.0 / steps):
            return True
        ok, reason, _ = check_path(self.robot, self.load, segment, 1.0 / steps)
        if not ok:
            self.edge_failures[failure_kind(reason)] += 1
        return ok


@functools.cache
def _blends(m: int) -> tuple[np.ndarray, np.ndarray]:
    """(1 - s, s) (m - 1, 1) at the interior samples t = k / m, k = 1 .. m - 1, of a cubic
    segment (``cubic_blend``), for the screen's m (kept: the same few m recur)."""
    s = cubic_blend(np.arange(1, m) / m)[:, None]
    rest = 1.0 - s
    rest.flags.writeable = s.flags.writeable = False  # shared by every call
    return rest, s


def failure_kind(reason: str) -> str:
    """A reason's kind, for counting: 'link 3 (L1) hits O2 (...)' -> 'link hits O2',
    'self': 'link hits link'; torques -> 'overloaded'."""
    for verb in (" hits ", " touches "):
        if verb in reason:
            body, other = reason.split(verb, 1)
            name = re.sub(r" \d+$", "", body.split(" (")[0])
            return f"{name} hits {re.sub(r' [0-9]+$', '', other.split(' (')[0])}"
    return "overloaded" if ("needs" in reason or "certify" in reason) else reason.split(" at t")[0]


def shortcut(path: list[np.ndarray], checker: EdgeChecker, budget: int) -> list[np.ndarray]:
    """Greedy shortcutting: from each kept via point, jump to the farthest later one whose
    edge is certified (within ``budget`` further evaluations; deterministic)."""
    limit = checker.evaluations + budget
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and (checker.evaluations >= limit or not checker.edge_ok(path[i], path[j])):
            j -= 1
        out.append(path[j])
        i = j
    return out
