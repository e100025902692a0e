"""Joint-space paths: the cubic polynomial of Sec. III-B and piecewise paths through via points."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt


def cubic_blend(t: npt.ArrayLike) -> np.ndarray:
    """s(t) = 3 t^2 - 2 t^3: s(0) = 0, s(1) = 1, s'(0) = s'(1) = 0."""
    t = np.asarray(t, dtype=float)
    return t * t * (3.0 - 2.0 * t)


def sample_times(dt: float) -> np.ndarray:
    """Normalised times 0, dt, 2 dt, ..., 1 (the last step may be shorter)."""
    steps = int(np.ceil(1.0 / dt - 1e-9))
    return np.minimum(np.arange(steps + 1) * dt, 1.0)


@functools.lru_cache(maxsize=64)
def _sample_times(dt: float, breaks: bytes) -> np.ndarray:
    times = np.union1d(sample_times(dt), np.frombuffer(breaks))
    times.flags.writeable = False
    return times


def times_with(dt: float, breaks: np.ndarray) -> np.ndarray:
    """Every dt and the given breaks, sorted and distinct (``np.union1d``; kept for the few
    (dt, breaks) that recur; read-only)."""
    return _sample_times(float(dt), np.ascontiguousarray(breaks, dtype=float).tobytes())


@dataclass(frozen=True, eq=False)
class JointPath:
    """A joint-space path through via points, one cubic segment (zero end velocities) each.

    The segments share the normalised time [0, 1] in proportion to their joint-space length
    (inf-norm), so that a path of one segment is exactly the paper's cubic polynomial.

    Attributes:
        waypoints: (k+1, nq) joint positions [rad | m]: start, via points, goal.
    """

    waypoints: np.ndarray

    @classmethod
    def cubic(cls, q_start: npt.ArrayLike, q_goal: npt.ArrayLike) -> JointPath:
        """The single cubic segment from q_start to q_goal."""
        return cls(np.array([q_start, q_goal], dtype=float))

    @cached_property
    def breaks(self) -> np.ndarray:
        """Normalised times at the waypoints, (k+1,), from 0 to 1 (one segment: [0, 1], what
        the general formula gives, ``l / l`` or the ``linspace`` of a zero-length path)."""
        if len(self.waypoints) == 2:
            return np.array([0.0, 1.0])
        lengths = np.max(np.abs(np.diff(self.waypoints, axis=0)), axis=1)
        total = float(lengths.sum())
        if total <= 0.0:
            return np.linspace(0.0, 1.0, len(self.waypoints))
        return np.concatenate([[0.0], np.cumsum(lengths) / total])

    def at(self, t: npt.ArrayLike) -> np.ndarray:
        """Joint positions at normalised times t, shape (len(t), nq)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if len(self.waypoints) == 2:
            s = cubic_blend(np.clip(t, 0.0, 1.0))[:, None]
            return self.waypoints[0] * (1.0 - s) + self.waypoints[1] * s  # exact at both ends
        breaks = self.breaks
        segment = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(breaks) - 2)
        t0, t1 = breaks[segment], breaks[segment + 1]
        width = np.where(t1 > t0, t1 - t0, 1.0)
        s = cubic_blend(np.clip((t - t0) / width, 0.0, 1.0))[:, None]
        q0, q1 = self.waypoints[segment], self.waypoints[segment + 1]
        return q0 * (1.0 - s) + q1 * s

    def samples(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(times (m,), joint positions (m, nq)) at every dt and at the breaks
        (:func:`times_with`): the samples of a path's checks, computed once per dt for this
        path (the collision and torque checks of an edge share them: not to be changed)."""
        dt = float(dt)
        known = self._samples.get(dt)
        if known is None:
            times = times_with(dt, self.breaks)
            known = self._samples[dt] = (times, self.at(times))
        return known

    @cached_property
    def _samples(self) -> dict[float, tuple[np.ndarray, np.ndarray]]:
        return {}

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(times (m,), joint positions (m, nq)) at the normalised step dt."""
        times = sample_times(dt)
        return times, self.at(times)
