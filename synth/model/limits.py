"""Bounds on every number synth reads, and the resource estimate of a run before it starts.

Each bound is what the code can honour in memory and time on a workstation, not a taste:

* sizes that multiply (path samples = 1 / dt * check_factor per path, IK seeds x iterations,
  RRT nodes, obstacles x bodies) are bounded so that one composition's work stays within
  seconds and megabytes;
* positions and forces are bounded to scales where double precision still resolves the IK
  tolerance (1e3 m at 1e-9 m is 12 digits of the 16 a double has);
* the number of compositions is bounded by the memory the parent needs for their records
  (:func:`check_resources`, which states its estimate when it refuses).

``TASK_BOUNDS`` is keyed by the field's dotted name with list indices written ``[]``
(``obstacles[].radius``); the task parser looks every number up here, so a new task key gets
its bound by adding one line.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from synth.exceptions import TaskError

if TYPE_CHECKING:
    from synth.model.library import ModuleLibrary
    from synth.model.task import Task


@dataclass(frozen=True)
class Bound:
    """A closed interval [low, high] for a number, with its unit for messages."""

    low: float
    high: float
    unit: str = ""

    def problem(self, value: float) -> str | None:
        """None when ``value`` is within the bound, else what is valid."""
        if self.low <= value <= self.high:
            return None
        unit = f" {self.unit}" if self.unit else ""
        shown = f"{value:g}" if isinstance(value, float) else _int_text(value)
        return f"must be in [{self.low:g}, {self.high:g}]{unit}, got {shown}"


def _int_text(value: int) -> str:
    text = str(value) if abs(value) < 10**30 else f"an integer of {len(str(abs(value)))} digits"
    return text


MAX_COORDINATE = 1e3  # [m]
MAX_DOF = 99
TOLERANCE = Bound(1e-9, 0.01, "m")
LARGE_TOLERANCE = Bound(1e-9, 1.0, "m")
ORIENTATION_TOLERANCE = Bound(1e-9, 0.1, "rad")
LARGE_ORIENTATION_TOLERANCE = Bound(1e-9, math.pi, "rad")
MAX_OBSTACLES = 1000
MAX_GOALS = 64
"""Most goals of a task's ``[[goals]]``."""
MAX_SAMPLES = 100_001  # path samples per path at the fine re-check: 1 / dt * check_factor + 1
MAX_COMPOSITIONS = 5_000_000
MAX_NAME = 200  # characters of a task or obstacle name
MAX_EXPORT = 100_000  # URDF files one 'synth export --indices' writes

TASK_BOUNDS: dict[str, Bound] = {
    "seed": Bound(0, 2**63 - 1),
    "base.position[]": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "base.rpy[]": Bound(-2 * math.pi, 2 * math.pi, "rad"),
    "start.position[]": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "start.rpy[]": Bound(-2 * math.pi, 2 * math.pi, "rad"),
    "goal.position[]": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "goal.rpy[]": Bound(-2 * math.pi, 2 * math.pi, "rad"),
    "goals[].position[]": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "goals[].rpy[]": Bound(-2 * math.pi, 2 * math.pi, "rad"),
    "goals[].pick.force[]": Bound(-1e6, 1e6, "N"),
    "goals[].pick.moment[]": Bound(-1e6, 1e6, "N m"),
    "payload.force[]": Bound(-1e6, 1e6, "N"),
    "payload.moment[]": Bound(-1e6, 1e6, "N m"),
    "payload.gravity[]": Bound(-100.0, 100.0, "m/s^2"),
    "obstacles[].center[]": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "obstacles[].radius": Bound(0.0, 100.0, "m"),
    "obstacles[].size[]": Bound(0.0, 200.0, "m"),
    "obstacles[].rpy[]": Bound(-2 * math.pi, 2 * math.pi, "rad"),
    "obstacles[].length": Bound(0.0, 200.0, "m"),
    "floor.height": Bound(-MAX_COORDINATE, MAX_COORDINATE, "m"),
    "path.dt": Bound(1e-4, 0.1),
    "dof.min": Bound(1, MAX_DOF),
    "dof.max": Bound(1, MAX_DOF),
    "ik.seeds": Bound(1, 256),
    "ik.max_iterations": Bound(1, 10_000),
    "ik.patience": Bound(1, 10_000),
    "ik.max_solutions": Bound(1, 64),
    "planner.extension": Bound(0.0, 10.0, "m"),
    "planner.max_intermediate": Bound(0, 50),
    "planner.rrt_step": Bound(1e-3, 1.0, "m"),
    "planner.rrt_max_nodes": Bound(1, 20_000),
    "planner.rrt_max_samples": Bound(1, 100_000),
    "planner.rrt_goal_bias": Bound(0.0, 1.0),
    "planner.check_factor": Bound(1, 100),
    "planner.budget": Bound(1, 1_000_000),
    "planner.rounds": Bound(1, 1024),
    "planner.goal_samples": Bound(0, 1024),
    "planner.backtrack": Bound(0, 16),
}
"""The bound of every number of a task file, by field (list indices as ``[]``)."""

_TOLERANCES = {
    "tolerance": (TOLERANCE, LARGE_TOLERANCE),
    "orientation_tolerance": (ORIENTATION_TOLERANCE, LARGE_ORIENTATION_TOLERANCE),
}


def task_bound(field: str, *, large_tolerance: bool = False) -> Bound | None:
    """The bound of a task field (``obstacles[2].radius`` -> ``obstacles[].radius``)."""
    key = re.sub(r"\[\d+\]", "[]", field)
    last = key.rsplit(".", 1)[-1]
    if last in _TOLERANCES and key.split(".")[0] in ("ik", "start", "goal", "goals[]"):
        normal, large = _TOLERANCES[last]
        return large if large_tolerance else normal
    return TASK_BOUNDS.get(key)


# --------------------------------------------------------------------------- whole tasks

_MODEL_BYTES = 300_000  # a cached robot per candidate: 130 kB RSS measured at 6 DOF
_CACHED_MODELS = 2 * 1024  # robots the estimate allows in the workers' caches


def check_task(task: Task) -> None:
    """Refuse degenerate tasks and parameter products the code cannot honour.

    Raises:
        TaskError: start equal to the goal, a target at the base, an obstacle that contains
            the base, or more path samples than :data:`MAX_SAMPLES`.
    """
    source = task.source
    goals = task.waypoints
    for k in range(1, len(goals)):
        a, b = goals[k - 1], goals[k]
        gap = math.dist(a.position, b.position)
        if gap <= a.tolerance + b.tolerance and (a.rpy is None or a.rpy == b.rpy):
            before = "the start" if not task.sequence else f"goals[{k - 1}]"
            raise TaskError(
                source,
                f"{task.goal_field(k)}.position",
                f"equals {before} (distance {gap:.3g} m within the tolerances); "
                "a task moves the payload somewhere",
            )
    for k, w in enumerate(goals):
        distance = math.dist(w.position, task.base_position)
        if distance < 1e-3:
            raise TaskError(
                source,
                f"{task.goal_field(k)}.position",
                f"is at the base position ({distance:.3g} m from it); no TCP can be there",
            )
    for i, solid in enumerate(task.obstacles):
        depth = -float(solid.distance(task.base_position)[0])
        if depth > 0.0:
            raise TaskError(
                source,
                f"obstacles[{i}]",
                f"contains the base ({solid.describe()}; the base is {depth:.3f} m inside); "
                "every composition would collide",
            )
    samples = task.steps * task.planner.check_factor
    if samples > MAX_SAMPLES:
        raise TaskError(
            source,
            "planner.check_factor",
            f"with path.dt = {task.dt:g} gives {samples} samples per path at the fine "
            f"re-check; at most {MAX_SAMPLES} (raise dt or lower check_factor)",
        )


def count_text(n: int) -> str:
    """A count for a message: exact below 10^9, else its order of magnitude."""
    return str(n) if n < 10**9 else f"about 10^{len(str(n)) - 1}"


def available_memory() -> int:
    """Bytes of memory available to a new run (physical pages free or reclaimable) [B]."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


def check_resources(task: Task, library: ModuleLibrary, total: int) -> None:
    """Refuse a run whose estimated memory exceeds what the machine has, before it starts.

    The estimate (coarse, on the safe side): records and pending candidates live in the
    run's store on disk, not in memory, so it counts a path's samples at the fine re-check
    (samples x DOF x bodies x 16 doubles) and the workers' cached robots (allowed for
    ``_CACHED_MODELS`` of them).

    Raises:
        TaskError: Too many compositions, or the estimate above the available memory.
    """
    check_task(task)
    source = task.source
    if total > MAX_COMPOSITIONS:
        raise TaskError(
            source,
            "dof.max",
            f"gives {count_text(total)} compositions with library {library.name!r}; synth "
            f"runs at most {MAX_COMPOSITIONS}; lower dof.max",
        )
    dof = task.max_dof + 1
    samples = task.steps * task.planner.check_factor
    estimate = samples * dof * (2 * dof + 2) * 16 * 8 + min(total, _CACHED_MODELS) * _MODEL_BYTES
    available = available_memory()
    if estimate > available:
        raise TaskError(
            source,
            "",
            f"the run needs about {estimate / 2**30:.1f} GiB ({total} compositions, "
            f"{samples} samples per path at {dof - 1} DOF); {available / 2**30:.1f} GiB "
            "are available; lower dof.max or the path samples",
        )
