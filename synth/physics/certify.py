"""Certification of a property along a joint path, between samples as well as at them.

A certifier has a cheap interval test: from the values at an interval's two ends (torques,
clearances) and the joint motion across it, a bound that proves the property on the whole
interval. Intervals that fail the test are bisected, all of a level at once, until every
piece passes, a sample violates the property outright, or the pieces are 2^-depth of the
step. Tested on one cubic segment at a time (every joint monotone, in the same proportion),
which is what the bounds assume.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from synth.physics.path import JointPath

MAX_DEPTH = 8


@dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify`.

    Attributes:
        ok: The property holds on the whole path.
        t: Normalised time of the violation, or of the interval that could not be certified
            (nan when ok).
        values: The values at the violating sample, or at the start of the uncertified
            interval.
        end_values: The values at the end of the uncertified interval (None otherwise).
        q: The configuration at ``t``.
        violated: True for a violation at a sample, False for an interval left uncertified.
        evaluations: Configurations evaluated by the refinement.
    """

    ok: bool
    t: float = float("nan")
    values: np.ndarray | None = None
    end_values: np.ndarray | None = None
    q: np.ndarray | None = None
    violated: bool = False
    evaluations: int = 0


Values = np.ndarray  # one row per configuration
Evaluate = Callable[[np.ndarray], Values]
Holds = Callable[[Values, Values, np.ndarray, np.ndarray], np.ndarray]
Violates = Callable[[Values], np.ndarray]


def certify(
    path: JointPath,
    times: np.ndarray,
    values: Values,
    evaluate: Evaluate,
    holds: Holds,
    violates: Violates,
    max_depth: int = MAX_DEPTH,
    Q: np.ndarray | None = None,
) -> Certificate:
    """Certify the intervals between samples (times must include the path's breaks).

    Args:
        path: The joint path.
        times: Sample times (sorted), shape (m,).
        values: The property's values at the samples, shape (m, ...); no sample violates.
        evaluate: Values at configurations Q (k, nq).
        holds: ``holds(v0, v1, q0, q1)``: whether each interval, from values v and
            configurations q at its ends, passes the bound test, (k,).
        violates: Whether each configuration's values violate the property, (k,).
        max_depth: Most bisections of one sample step.
        Q: The configurations at the times (``path.at(times)`` when None).
    """
    Q = path.at(times) if Q is None else Q
    t0, t1, v0, v1, q0, q1 = times[:-1], times[1:], values[:-1], values[1:], Q[:-1], Q[1:]
    keep = ~holds(v0, v1, q0, q1)
    t0, t1, v0, v1, q0, q1 = t0[keep], t1[keep], v0[keep], v1[keep], q0[keep], q1[keep]
    evaluations = 0
    for _ in range(max_depth):
        if not len(t0):
            return Certificate(True, evaluations=evaluations)
        tm = 0.5 * (t0 + t1)
        qm = path.at(tm)
        vm = evaluate(qm)
        evaluations += len(tm)
        bad = np.flatnonzero(violates(vm))
        if len(bad):
            k = bad[np.argmin(tm[bad])]
            return Certificate(False, float(tm[k]), vm[k], None, qm[k], True, evaluations)
        t0, t1 = np.concatenate([t0, tm]), np.concatenate([tm, t1])
        v0, v1 = np.concatenate([v0, vm]), np.concatenate([vm, v1])
        q0, q1 = np.concatenate([q0, qm]), np.concatenate([qm, q1])
        keep = ~holds(v0, v1, q0, q1)
        order = np.argsort(t0[keep], kind="stable")
        t0, t1, v0, v1, q0, q1 = (x[keep][order] for x in (t0, t1, v0, v1, q0, q1))
    if not len(t0):
        return Certificate(True, evaluations=evaluations)
    return Certificate(False, float(t0[0]), v0[0], v1[0], q0[0], False, evaluations)


@dataclass(frozen=True)
class IntervalsCertificate:
    """The outcome of :func:`certify_intervals`.

    Attributes:
        failed: Index of the first interval (in the given order) that could not be certified,
            -1 when every one is.
        certificate: That interval's :class:`Certificate`, as :func:`certify` on it alone
            gives it (``ok`` when none failed).
        evaluations: Configurations evaluated for the intervals up to and including the
            failed one (all of them when none failed), as :func:`certify` called on each in
            turn, stopping at the first failure, counts them.
    """

    failed: int
    certificate: Certificate
    evaluations: int


def certify_intervals(
    path: JointPath,
    t0: np.ndarray,
    t1: np.ndarray,
    v0: Values,
    v1: Values,
    evaluate: Evaluate,
    holds: Holds,
    violates: Violates,
    max_depth: int = MAX_DEPTH,
) -> IntervalsCertificate:
    """:func:`certify` on each of several disjoint intervals, all of a level at once.

    The outcome is that of calling :func:`certify` on ``path``, ``[t0[i], t1[i]]`` and
    ``(v0[i], v1[i])`` for i = 0, 1, ... in turn until one fails: each interval is bisected
    on its own (a violation ends only its own interval, at the earliest violating midpoint
    of the level that finds it), but the midpoints of every interval of a level go to
    ``evaluate`` in one call, which removes the per-call overhead of many small intervals.
    Intervals after a failed one are dropped as soon as it fails.

    Args:
        path: The joint path.
        t0, t1: The intervals' ends (k,), sorted and disjoint.
        v0, v1: The values at their ends, (k, ...); no end violates.
        evaluate, holds, violates, max_depth: As for :func:`certify`.
    """
    n = len(t0)
    owner: np.ndarray = np.arange(n)
    q0, q1 = path.at(t0), path.at(t1)
    keep = ~holds(v0, v1, q0, q1)
    owner, t0, t1, v0, v1, q0, q1 = (x[keep] for x in (owner, t0, t1, v0, v1, q0, q1))
    spent = np.zeros(n, dtype=int)
    failed, certificate = n, Certificate(True)
    for _ in range(max_depth):
        if not len(t0):
            break
        tm = 0.5 * (t0 + t1)
        qm = path.at(tm)
        vm = evaluate(qm)
        spent += np.bincount(owner, minlength=n)
        bad = np.flatnonzero(violates(vm))
        if len(bad):
            first = int(owner[bad].min())  # rows are in time order: owners ascend
            k = bad[owner[bad] == first][0]  # its earliest violating midpoint
            failed = first
            certificate = Certificate(
                False, float(tm[k]), vm[k], None, qm[k], True, int(spent[first])
            )
            live = owner < first
            owner, t0, t1, v0, v1, q0, q1, tm, qm, vm = (
                x[live] for x in (owner, t0, t1, v0, v1, q0, q1, tm, qm, vm)
            )
        owner = np.concatenate([owner, owner])
        t0, t1 = np.concatenate([t0, tm]), np.concatenate([tm, t1])
        v0, v1 = np.concatenate([v0, vm]), np.concatenate([vm, v1])
        q0, q1 = np.concatenate([q0, qm]), np.concatenate([qm, q1])
        keep = ~holds(v0, v1, q0, q1)
        order = np.argsort(t0[keep], kind="stable")
        owner, t0, t1, v0, v1, q0, q1 = (x[keep][order] for x in (owner, t0, t1, v0, v1, q0, q1))
    if len(t0) and owner[0] < failed:  # the earliest interval left uncertified at full depth
        failed = int(owner[0])
        certificate = Certificate(
            False, float(t0[0]), v0[0], v1[0], q0[0], False, int(spent[failed])
        )
    if failed == n:
        return IntervalsCertificate(-1, Certificate(True), int(spent.sum()))
    return IntervalsCertificate(failed, certificate, int(spent[: failed + 1].sum()))
