"""certify_intervals against certify called on each interval in turn (its definition)."""

from __future__ import annotations

import numpy as np
import pytest

from synth.physics.certify import Certificate, certify, certify_intervals
from synth.physics.path import JointPath, sample_times


def _property(rng: np.random.Generator, path: JointPath, lipschitz: float):
    """A clearance-like property of configurations (the distances to two discs, one of them
    on the path between samples) and a bound test (sound: distances are 1-Lipschitz; a
    large ``lipschitz`` leaves intervals uncertified at a small depth)."""
    on_path = path.at(rng.uniform(0.0, 1.0, 1))[0]
    centres = np.vstack([on_path, rng.uniform(-1.0, 1.0, 2)])
    radius = rng.uniform(0.002, 0.05, 2)

    def evaluate(Q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(Q[:, None, :] - centres[None], axis=2) - radius

    def holds(v0, v1, q0, q1) -> np.ndarray:
        need = lipschitz * np.linalg.norm(q1 - q0, axis=1)[:, None] / 2.0 + 1e-3
        return np.all(np.minimum(v0, v1) >= need, axis=1)

    def violates(v: np.ndarray) -> np.ndarray:
        return v.min(axis=1) <= 0.0

    return evaluate, holds, violates


def _sequential(path, t0, t1, evaluate, holds, violates, max_depth):
    """The reference: certify on each interval in turn, stopping at the first failure."""
    spent = 0
    for i in range(len(t0)):
        times = np.array([t0[i], t1[i]])
        result = certify(
            path, times, evaluate(path.at(times)), evaluate, holds, violates, max_depth
        )
        spent += result.evaluations
        if not result.ok:
            return i, result, spent
    return -1, Certificate(True), spent


def _same(a: Certificate, b: Certificate) -> None:
    assert (a.ok, a.violated, a.evaluations) == (b.ok, b.violated, b.evaluations)
    if a.ok:
        return
    assert a.t == b.t
    assert a.values is not None and b.values is not None and a.q is not None and b.q is not None
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.q, b.q)
    if a.end_values is None:
        assert b.end_values is None
    else:
        assert b.end_values is not None
        np.testing.assert_array_equal(a.end_values, b.end_values)


@pytest.mark.parametrize("seed", range(40))
def test_intervals_equal_certify_on_each(seed: int) -> None:
    rng = np.random.default_rng(seed)
    path = JointPath.cubic(rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.5, 1.5, 2))
    lipschitz = rng.choice([1.0, 1.0, 30.0])
    evaluate, holds, violates = _property(rng, path, lipschitz)
    times = sample_times(rng.choice([0.02, 0.05, 0.1]))
    values = evaluate(path.at(times))
    free = ~violates(values)
    pick = np.flatnonzero(free[:-1] & free[1:] & (rng.random(len(times) - 1) < 0.7))
    t0, t1 = times[pick], times[pick + 1]
    depth = int(rng.integers(1, 9))
    failed, expected, spent = _sequential(path, t0, t1, evaluate, holds, violates, depth)
    outcome = certify_intervals(
        path, t0, t1, values[pick], values[pick + 1], evaluate, holds, violates, depth
    )
    assert outcome.failed == failed
    assert outcome.evaluations == spent
    _same(outcome.certificate, expected)


def test_intervals_cover_every_outcome() -> None:
    """The seeds above meet all three outcomes (so the equality is not vacuous)."""
    kinds = set()
    for seed in range(40):
        rng = np.random.default_rng(seed)
        path = JointPath.cubic(rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.5, 1.5, 2))
        evaluate, holds, violates = _property(rng, path, rng.choice([1.0, 1.0, 30.0]))
        times = sample_times(rng.choice([0.02, 0.05, 0.1]))
        values = evaluate(path.at(times))
        free = ~violates(values)
        pick = np.flatnonzero(free[:-1] & free[1:] & (rng.random(len(times) - 1) < 0.7))
        outcome = certify_intervals(
            path,
            times[pick],
            times[pick + 1],
            values[pick],
            values[pick + 1],
            evaluate,
            holds,
            violates,
            int(rng.integers(1, 9)),
        )
        c = outcome.certificate
        kinds.add("ok" if c.ok else "violated" if c.violated else "uncertified")
    assert kinds == {"ok", "violated", "uncertified"}


def test_no_intervals() -> None:
    path = JointPath.cubic(np.zeros(2), np.ones(2))
    empty = np.zeros(0)
    outcome = certify_intervals(
        path,
        empty,
        empty,
        np.zeros((0, 2)),
        np.zeros((0, 2)),
        lambda Q: np.zeros((len(Q), 2)),
        lambda *a: np.ones(0, dtype=bool),
        lambda v: np.zeros(len(v), dtype=bool),
    )
    assert (outcome.failed, outcome.certificate.ok, outcome.evaluations) == (-1, True, 0)


def test_one_segment_breaks_are_the_general_formula() -> None:
    """A one-segment path's breaks are [0, 1], what the lengths' formula gives (l / l; the
    linspace of a path that does not move), on random and zero-length segments."""
    rng = np.random.default_rng(41)
    segments = [rng.normal(size=(2, n)) * rng.uniform(1e-12, 10.0) for n in range(1, 8)] * 20
    segments += [np.zeros((2, 3)), np.ones((2, 6)), np.array([[0.0, 1e-300], [0.0, 0.0]])]
    for waypoints in segments:
        lengths = np.max(np.abs(np.diff(waypoints, axis=0)), axis=1)
        total = float(lengths.sum())
        general = (
            np.linspace(0.0, 1.0, 2)
            if total <= 0.0
            else np.concatenate([[0.0], np.cumsum(lengths) / total])
        )
        assert np.array_equal(JointPath(waypoints).breaks, general)
        assert JointPath(waypoints).breaks.tobytes() == general.tobytes()
