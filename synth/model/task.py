"""Tasks: where the robot stands, what it carries from where to where, and what is in the way.

A task is read from TOML (``synth task --write FILE`` writes the built-in one to start from).
World-frame quantities are converted into the robot's base frame by the ``*_base`` helpers.
Every problem in a task file raises one :class:`~synth.exceptions.TaskError` naming the field.

The TCP visits a sequence of goals: either ``[[goals]]`` (an ordered array of tables, at least
two: ``position``, optional ``rpy``, ``tolerance``, ``orientation_tolerance``, ``name``, and a
payload change, ``pick = { force = [...], moment = [...] }`` to take the payload up there or
``place = true`` to put it down), or the paper's ``[start]`` and ``[goal]``, which are the
two-goal case and keep working unchanged: the task of a ``[start]``/``[goal]`` file equals the
task of its ``[[goals]]`` rewrite with the same ``[payload]``. ``[payload]`` gives the load
carried from the first goal on (and the modules' own weight); a file with both forms is refused.
The load of segment k (goal k to goal k+1) is the one held after goal k's change; at a goal
where it changes, the joints must hold both the load before and the load after.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np

from synth.exceptions import TaskError
from synth.model.costs import DEFAULT_OBJECTIVE, Objective, parse_objective
from synth.model.files import MAX_TASK_BYTES, read_utf8
from synth.model.limits import MAX_GOALS, MAX_NAME, MAX_OBSTACLES, check_task, task_bound
from synth.model.shapes import SHAPES, Box, Capsule, Cylinder, Floor, Shape, Sphere
from synth.model.targets import FREE, IKSettings, OrientationTolerance, Target
from synth.model.transforms import rpy_matrix, transform

Planner = Literal["proposed", "rrt", "cascade", "both"]
PLANNERS: tuple[str, ...] = ("proposed", "rrt", "cascade", "both")
CASCADE_PLANNERS: tuple[str, ...] = ("proposed", "rrtconnect", "bitstar")


@dataclass(frozen=True)
class Waypoint:
    """A task position for the TCP, in the world frame.

    Attributes:
        position: [m], shape (3,).
        rpy: TCP orientation [rad] (URDF roll-pitch-yaw), or None for position only.
        tolerance: Largest position error accepted [m].
        orientation_tolerance: Largest orientation error accepted: the angle [rad], or the
            largest component of the rotation vector of R_goal^T R_tcp about each of the
            goal's axes [rad] (at least pi: that axis is free).
        name: A label for reasons (``goals[].name``; empty for the start and goal).
        pick: (force [N], moment [N m]) of a payload taken up at this goal (world frame), or
            None; it is carried on the segments after it until a ``place``.
        place: The payload carried is put down at this goal.
    """

    position: tuple[float, float, float]
    rpy: tuple[float, float, float] | None = None
    tolerance: float = 1e-4
    orientation_tolerance: OrientationTolerance = 1e-3
    name: str = ""
    pick: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    place: bool = False


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the obstacle stage (Sec. III-C and IV).

    Attributes:
        method: ``proposed`` (the avoidance planner alone), ``rrt`` (TS-RRT alone),
            ``cascade`` (the planners of ``cascade`` in turn) or ``both`` (the cascade, with
            TS-RRT beside it as the paper's baseline).
        cascade: The obstacles stage's planners, in order: ``proposed``, then OMPL's
            ``rrtconnect`` and ``bitstar`` in joint space; a composition passes when one solves it.
        budget: Evaluations (configurations whose collision distances are computed) each OMPL
            planner may spend on one composition; a deterministic measure of work.
        rounds: Most lazy planning rounds of an OMPL planner on one segment (a round ends at a
            found path with an edge that fails certification; the next plans again around it).
        goal_samples: Valid configurations wanted per target in the OMPL planners' start and
            goal sets, searched from the kept IK solutions (also the search's random seeds).
        extension: Margin by which an obstacle is extended to place intermediate points [m].
        max_intermediate: Most intermediate points the avoidance planner may insert.
        rrt_step: TS-RRT step in task space [m].
        rrt_max_nodes: TS-RRT node budget.
        rrt_max_samples: TS-RRT sample budget (samples whose IK or edge fails add no node).
        rrt_goal_bias: Probability of sampling the goal in TS-RRT.
        check_factor: The fine re-check uses dt / check_factor.
        backtrack: Goal sequences: when a segment fails from where the one before ended, that
            one is planned again to another end, up to ``backtrack`` times per segment that
            fails (and ``backtrack * (segments - 1)`` re-plans in all).
        cut: Before the OMPL planners, try to prove that no motion joins a segment's targets
            (:mod:`synth.planning.separation`); a proof rejects the composition at once.
    """

    method: Planner = "both"
    cascade: tuple[str, ...] = ("proposed", "rrtconnect")
    budget: int = 10000
    rounds: int = 8
    goal_samples: int = 32
    extension: float = 0.15
    max_intermediate: int = 6
    rrt_step: float = 0.05
    rrt_max_nodes: int = 500
    rrt_max_samples: int = 2000
    rrt_goal_bias: float = 0.1
    check_factor: int = 10
    backtrack: int = 2
    cut: bool = True


@dataclass(frozen=True)
class Task:
    """A synthesis task.

    Attributes:
        name: A label for reports.
        base_position: P_b [m], world frame.
        base_rpy: Base orientation [rad], world frame.
        start: The start waypoint P_s.
        goal: The goal waypoint P_g.
        force: Force the payload exerts on the TCP [N], world frame.
        moment: Moment the payload exerts on the TCP [N m], world frame.
        module_gravity: Add the modules' own weight (their URDF masses) to the torque test.
        gravity: Gravity [m/s^2], world frame (used with ``module_gravity``).
        obstacles: Spheres, boxes, cylinders and capsules (:mod:`synth.model.shapes`), exact.
        floor: The floor (``[floor]``): no body but the base may go below its height; None
            when the task has no ``[floor]`` table.
        dt: Normalised time step of the paths (t in [0, 1]).
        min_dof: Smallest DOF of the compositions.
        max_dof: Largest DOF of the compositions.
        ik: IK settings.
        planner: Obstacle stage settings.
        seed: Seed of every random choice (IK seeds, RRT samples).
        source: Where the task came from (a path, or ``<built-in>``).
        objective: How survivors are ranked (``[objective]``, :mod:`synth.model.costs`).
        via: The goals between the start and the last goal, in order (``[[goals]]``).
        sequence: The task file gave ``[[goals]]`` (reasons name ``goals[k]``), not
            ``[start]``/``[goal]``; not part of the task's value.
    """

    name: str
    base_position: tuple[float, float, float]
    base_rpy: tuple[float, float, float]
    start: Waypoint
    goal: Waypoint
    force: tuple[float, float, float]
    moment: tuple[float, float, float]
    module_gravity: bool
    gravity: tuple[float, float, float]
    obstacles: tuple[Shape, ...]
    dt: float
    min_dof: int
    max_dof: int
    ik: IKSettings
    planner: PlannerSettings
    seed: int
    source: str = field(default="<task>", compare=False)
    objective: Objective = DEFAULT_OBJECTIVE
    floor: Floor | None = None
    via: tuple[Waypoint, ...] = ()
    sequence: bool = field(default=False, compare=False)

    # ---------------------------------------------------------------- frames

    @cached_property
    def T_world_base(self) -> np.ndarray:
        """4x4 pose of the robot base in the world."""
        return transform(self.base_position, self.base_rpy)

    @cached_property
    def load_base(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(force [N], moment [N m], gravity [m/s^2] or None) in base axes, for eqs. (4-5).

        The gravity is None unless ``module_gravity`` asks for the modules' own weight.
        """
        gravity = self.vector_base(self.gravity) if self.module_gravity else None
        return self.vector_base(self.force), self.vector_base(self.moment), gravity

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        """The goals in order: the start, the via goals, the (last) goal."""
        return (self.start, *self.via, self.goal)

    def goal_field(self, k: int) -> str:
        """How an error names goal k: ``goals[k]``, or ``start``/``goal`` in the older form."""
        if self.sequence:
            return f"goals[{k}]"
        return "start" if k == 0 else "goal"

    @property
    def phase_wrenches(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """(force [N], moment [N m]) in the world frame before the first goal (``[payload]``)
        and after each goal's change: ``len(waypoints) + 1`` entries."""
        wrench = (np.asarray(self.force, dtype=float), np.asarray(self.moment, dtype=float))
        phases = [wrench]
        for w in self.waypoints:
            if w.pick is not None:
                wrench = (np.asarray(w.pick[0], dtype=float), np.asarray(w.pick[1], dtype=float))
            elif w.place:
                wrench = (np.zeros(3), np.zeros(3))
            phases.append(wrench)
        return tuple(phases)

    @cached_property
    def phase_loads_base(self) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray | None], ...]:
        """The loads (as :attr:`load_base`) of :attr:`phase_wrenches`: before the first goal,
        then after each goal (segment k carries entry k + 1)."""
        gravity = self.vector_base(self.gravity) if self.module_gravity else None
        return tuple(
            (self.vector_base(f), self.vector_base(n), gravity) for f, n in self.phase_wrenches
        )

    @property
    def segment_loads_base(self) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray | None], ...]:
        """The load (as :attr:`load_base`) carried on each segment between consecutive goals."""
        return self.phase_loads_base[1:-1]

    def point_base(self, p_world: tuple[float, float, float] | np.ndarray) -> np.ndarray:
        """A world point in the base frame [m]."""
        T = self.T_world_base
        return T[:3, :3].T @ (np.asarray(p_world, dtype=float) - T[:3, 3])

    def vector_base(self, v_world: tuple[float, float, float] | np.ndarray) -> np.ndarray:
        """A world vector (force, moment, gravity) in base axes."""
        return self.T_world_base[:3, :3].T @ np.asarray(v_world, dtype=float)

    def target(self, waypoint: Waypoint) -> Target:
        """The IK target of a waypoint, in the base frame."""
        rotation = None
        if waypoint.rpy is not None:
            rotation = self.T_world_base[:3, :3].T @ rpy_matrix(waypoint.rpy)
        return Target(self.point_base(waypoint.position), rotation)

    def ik_settings(self, waypoint: Waypoint) -> IKSettings:
        """The IK settings with the waypoint's tolerances."""
        return replace(
            self.ik,
            tolerance=waypoint.tolerance,
            orientation_tolerance=waypoint.orientation_tolerance,
        )

    @property
    def distance_to_start(self) -> float:
        """|P_s - P_b| [m]."""
        return float(np.linalg.norm(np.subtract(self.start.position, self.base_position)))

    @property
    def distance_to_goal(self) -> float:
        """d_b2g = |P_g - P_b| [m] (eq. 3's right-hand side)."""
        return float(np.linalg.norm(np.subtract(self.goal.position, self.base_position)))

    @property
    def steps(self) -> int:
        """Number of path samples: t = 0, dt, ..., 1."""
        return round(1.0 / self.dt) + 1

    # ---------------------------------------------------------------- loading

    @classmethod
    def load(cls, path: Path | str) -> Task:
        """Read and validate a task file (TOML)."""
        path = Path(path)
        text = read_utf8(
            path, MAX_TASK_BYTES, lambda problem: TaskError(path, "", f"the task file {problem}")
        )
        return cls.from_toml(text, source=str(path))

    @classmethod
    def from_toml(cls, text: str, source: str = "<task>") -> Task:
        """Parse and validate task TOML text."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise TaskError(source, "", f"malformed TOML: {e}") from e
        except RecursionError:
            raise TaskError(source, "", "malformed TOML: nested too deeply") from None
        except ValueError as e:  # e.g. an integer literal of more than 4300 digits
            raise TaskError(source, "", f"malformed TOML: {e}") from None
        return cls.from_dict(data, source=source)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<task>") -> Task:
        """Build and validate a task from a mapping with the TOML file's structure."""
        task = _Parser(source).task(data)
        check_task(task)
        return task

    @classmethod
    def default(cls) -> Task:
        """The seed paper's task (Sec. IV), the built-in default."""
        return cls.from_toml(default_task_text(), source="<built-in>")

    def is_default(self) -> bool:
        """True when this task equals the built-in paper task."""
        return self == Task.default()

    @classmethod
    def built_in(cls, name: str) -> Task:
        """A built-in task by name (:data:`BUILT_IN_TASKS`)."""
        text = built_in_task_text(name)
        return cls.from_toml(text, source="<built-in>" if name == "paper" else f"<built-in {name}>")


BUILT_IN_TASKS: dict[str, str] = {
    "paper": "the seed paper's task (Sec. IV): 50 N from P_s to P_g past two spheres",
    "pick-place": "pick above a table, place past a column pointing down, return; over a floor",
}
"""The built-in tasks (``synth task --list``), each ``data/<name>_task.toml``."""


def built_in_task_text(name: str) -> str:
    """The TOML text of a built-in task, with comments."""
    if name not in BUILT_IN_TASKS:
        raise TaskError(
            "--name", "", f"no built-in task {name!r}; valid: {', '.join(BUILT_IN_TASKS)}"
        )
    path = f"data/{name.replace('-', '_')}_task.toml"
    return resources.files("synth.model").joinpath(path).read_text(encoding="utf-8")


def default_task_text() -> str:
    """The TOML text of the built-in task, with comments."""
    return built_in_task_text("paper")


# --------------------------------------------------------------------------- validation

_TOP = {
    "name",
    "seed",
    "base",
    "start",
    "goal",
    "goals",
    "payload",
    "obstacles",
    "path",
    "dof",
    "ik",
    "planner",
    "objective",
    "floor",
}


class _Parser:
    def __init__(self, source: str):
        self.source = source
        self.large_tolerance = False  # [ik] large_tolerance = true lifts the 1 cm cap

    def fail(self, name: str, problem: str) -> TaskError:
        return TaskError(self.source, name, problem)

    def table(
        self,
        data: Any,
        name: str,
        allowed: set[str],
        required: set[str] = frozenset(),  # type: ignore[assignment]
    ) -> Mapping[str, Any]:
        if not isinstance(data, Mapping):
            raise self.fail(name or "the file", f"must be a table, got {type(data).__name__}")
        for key in data:
            if key not in allowed:
                key = key if key.isidentifier() and len(key) <= 60 else _short(key)
                raise self.fail(
                    f"{name}.{key}" if name else key,
                    f"unknown key; valid keys: {', '.join(sorted(allowed))}",
                )
        for key in sorted(required):
            if key not in data:
                raise self.fail(f"{name}.{key}" if name else key, "is required")
        return data

    def number(
        self,
        value: Any,
        name: str,
        *,
        minimum: float | None = None,
        positive: bool = False,
        maximum: float | None = None,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(name, f"must be a number, got {_short(value)}")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(name, f"must be a finite number, got {value}")
        self.bounded(value, name)
        value = float(value)
        if positive and value <= 0:
            raise self.fail(name, f"must be > 0, got {value:g}")
        if minimum is not None and value < minimum:
            raise self.fail(name, f"must be >= {minimum:g}, got {value:g}")
        if maximum is not None and value > maximum:
            raise self.fail(name, f"must be <= {maximum:g}, got {value:g}")
        return value

    def integer(self, value: Any, name: str, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"must be an integer, got {_short(value)}")
        self.bounded(value, name)
        if value < minimum:
            raise self.fail(name, f"must be >= {minimum}, got {value}")
        return value

    def bounded(self, value: float, name: str) -> None:
        """Refuse a number outside its field's bound (``synth.model.limits.TASK_BOUNDS``)."""
        bound = task_bound(name, large_tolerance=self.large_tolerance)
        if bound is None:
            return
        problem = bound.problem(value)
        if problem is not None:
            hint = ""
            if name.endswith("tolerance") and not self.large_tolerance and value <= 1.0:
                hint = " (set ik.large_tolerance = true if so loose a tolerance is intended)"
            raise self.fail(name, problem + hint)

    def string(self, value: Any, name: str) -> str:
        if not isinstance(value, str):
            raise self.fail(name, f"must be a string, got {_short(value)}")
        if len(value) > MAX_NAME or not value.isprintable():
            raise self.fail(
                name, f"must be at most {MAX_NAME} printable characters, got {_short(value)}"
            )
        return value

    def vector(self, value: Any, name: str) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(name, f"must be a list of 3 numbers, got {_short(value)}")
        x, y, z = (self.number(v, f"{name}[{i}]") for i, v in enumerate(value))
        return (x, y, z)

    def orientation_tolerance(self, value: Any, name: str) -> OrientationTolerance:
        """An angle [rad], or three per-axis components [rad] in the goal's frame: each
        within the angle's bound, or at least pi (that axis free, up to 2 pi)."""
        if isinstance(value, tuple):  # a default already parsed
            value = list(value)
        if not isinstance(value, list):
            return self.number(value, name, positive=True)
        if len(value) != 3:
            raise self.fail(
                name,
                f"must be a number (the angle [rad]) or a list of 3 numbers (the largest "
                f"rotation error about the goal's x, y, z [rad]), got {_short(value)}",
            )
        bound = task_bound(name, large_tolerance=self.large_tolerance)
        parts = []
        for i, v in enumerate(value):
            component = self.number(v, f"{name}[{i}]", positive=True, maximum=2 * math.pi)
            if bound is not None and component < FREE and bound.problem(component):
                hint = "" if self.large_tolerance else " (ik.large_tolerance = true: up to pi)"
                raise self.fail(
                    f"{name}[{i}]",
                    f"must be in [{bound.low:g}, {bound.high:g}] rad or >= pi (a free axis), "
                    f"got {component:g}{hint}",
                )
            parts.append(component)
        return (parts[0], parts[1], parts[2])

    def waypoint(self, data: Any, name: str, ik: IKSettings, sequence: bool = False) -> Waypoint:
        keys = {"position", "rpy", "tolerance", "orientation_tolerance"}
        t = self.table(
            data, name, keys | ({"name", "pick", "place"} if sequence else set()), {"position"}
        )
        rpy = self.vector(t["rpy"], f"{name}.rpy") if "rpy" in t else None
        pick = None
        if "pick" in t:
            if "place" in t:
                raise self.fail(
                    f"{name}.place", "a goal either picks or places the payload, not both"
                )
            p = self.table(t["pick"], f"{name}.pick", {"force", "moment"}, {"force"})
            moment = self.vector(p.get("moment", [0.0, 0.0, 0.0]), f"{name}.pick.moment")
            pick = (self.vector(p["force"], f"{name}.pick.force"), moment)
        if "place" in t and t["place"] is not True:
            raise self.fail(
                f"{name}.place", f"must be true (omit it for no change), got {_short(t['place'])}"
            )
        return Waypoint(
            name=self.string(t.get("name", ""), f"{name}.name"),
            pick=pick,
            place="place" in t,
            position=self.vector(t["position"], f"{name}.position"),
            rpy=rpy,
            tolerance=self.number(
                t.get("tolerance", ik.tolerance), f"{name}.tolerance", positive=True
            ),
            orientation_tolerance=self.orientation_tolerance(
                t.get("orientation_tolerance", ik.orientation_tolerance),
                f"{name}.orientation_tolerance",
            ),
        )

    def obstacle(self, data: Any, name: str) -> Shape:
        """One ``[[obstacles]]`` entry: ``shape`` (or the older ``type``) picks its fields."""
        keys = {"shape", "type", "name", "center", "radius", "size", "length", "rpy"}
        t = self.table(data, name, keys, {"center"})
        key = "type" if "type" in t else "shape"
        if "type" in t and "shape" in t:
            raise self.fail(f"{name}.type", "is the older spelling of shape; give only shape")
        kind = t.get(key, "sphere")
        if not isinstance(kind, str) or kind not in SHAPES:
            valid = ", ".join(SHAPES)
            raise self.fail(
                f"{name}.{key}", f"unknown obstacle shape {_short(kind)}; valid: {valid}"
            )
        fields = _SHAPE_FIELDS[kind]
        for k in ("radius", "size", "length", "rpy"):
            if k in t and k not in fields:
                problem = f"is not a field of a {kind}; it has {_fields(kind)}"
                raise self.fail(f"{name}.{k}", problem)
        for k in fields - {"rpy"}:
            if k not in t:
                raise self.fail(f"{name}.{k}", f"is required for a {kind} ({_fields(kind)})")
        label = self.string(t.get("name", ""), f"{name}.name")
        center = self.vector(t["center"], f"{name}.center")
        rpy = self.vector(t.get("rpy", [0.0, 0.0, 0.0]), f"{name}.rpy")
        if kind == "sphere":
            return Sphere(center, self.number(t["radius"], f"{name}.radius", minimum=0.0), label)
        if kind == "box":
            size = self.vector(t["size"], f"{name}.size")
            if min(size) <= 0:
                raise self.fail(f"{name}.size", f"edge lengths must be > 0, got {list(size)}")
            return Box(center, size, rpy, label)
        radius = self.number(t["radius"], f"{name}.radius", positive=True)
        length = self.number(t["length"], f"{name}.length", positive=True)
        solid = Cylinder if kind == "cylinder" else Capsule
        return solid(center, radius, length, rpy, label)

    def floor(self, data: Any) -> Floor:
        t = self.table(data, "floor", {"height"})
        return Floor(self.number(t.get("height", 0.0), "floor.height"))

    def goals(
        self, top: Mapping[str, Any], ik: IKSettings, held: bool
    ) -> tuple[list[tuple[str, Waypoint]], bool]:
        """The goals as (field, waypoint), and whether the file gave ``[[goals]]``; ``held``:
        the ``[payload]`` is carried from the first goal on."""
        if "goals" not in top:
            for key in ("start", "goal"):
                if key not in top:
                    raise self.fail(key, "is required (or give the goals as [[goals]])")
            return [
                ("start", self.waypoint(top["start"], "start", ik)),
                ("goal", self.waypoint(top["goal"], "goal", ik)),
            ], False
        if "start" in top or "goal" in top:
            key = "start" if "start" in top else "goal"
            raise self.fail(
                key,
                "give the goals either as [[goals]] or as [start] and [goal], not both "
                "([start] and [goal] are goals[0] and goals[1])",
            )
        data = top["goals"]
        if not isinstance(data, list) or not all(isinstance(g, Mapping) for g in data):
            raise self.fail("goals", "must be an array of tables ([[goals]])")
        if not 2 <= len(data) <= MAX_GOALS:
            raise self.fail(
                "goals", f"holds {len(data)} goals; a task has 2 to {MAX_GOALS} (the start first)"
            )
        out = []
        for k, entry in enumerate(data):
            name = f"goals[{k}]"
            w = self.waypoint(entry, name, ik, sequence=True)
            if w.pick is not None and held:
                raise self.fail(
                    f"{name}.pick",
                    "the payload is still held here; place it at an earlier goal first",
                )
            if w.place and not held:
                raise self.fail(f"{name}.place", "no payload is held here to place")
            held = (held or w.pick is not None) and not w.place
            out.append((name, w))
        return out, True

    def task(self, data: Mapping[str, Any]) -> Task:
        top = self.table(data, "", _TOP)
        name = self.string(top.get("name", "task"), "name")
        seed = self.integer(top.get("seed", 0), "seed", 0)

        ikt = self.table(
            top.get("ik", {}),
            "ik",
            {
                "seeds",
                "max_iterations",
                "patience",
                "max_solutions",
                "tolerance",
                "orientation_tolerance",
                "large_tolerance",
            },
        )
        large = ikt.get("large_tolerance", False)
        if not isinstance(large, bool):
            raise self.fail("ik.large_tolerance", f"must be true or false, got {_short(large)}")
        self.large_tolerance = large
        defaults = IKSettings()
        ik = IKSettings(
            tolerance=self.number(
                ikt.get("tolerance", defaults.tolerance), "ik.tolerance", positive=True
            ),
            orientation_tolerance=self.orientation_tolerance(
                ikt.get("orientation_tolerance", defaults.orientation_tolerance),
                "ik.orientation_tolerance",
            ),
            seeds=self.integer(ikt.get("seeds", defaults.seeds), "ik.seeds", 1),
            max_iterations=self.integer(
                ikt.get("max_iterations", defaults.max_iterations), "ik.max_iterations", 1
            ),
            patience=self.integer(ikt.get("patience", defaults.patience), "ik.patience", 1),
            max_solutions=self.integer(
                ikt.get("max_solutions", defaults.max_solutions), "ik.max_solutions", 1
            ),
        )

        base = self.table(top.get("base", {}), "base", {"position", "rpy"})
        base_position = self.vector(base.get("position", [0.0, 0.0, 0.0]), "base.position")
        base_rpy = self.vector(base.get("rpy", [0.0, 0.0, 0.0]), "base.rpy")
        payload = self.table(
            top.get("payload", {}), "payload", {"force", "moment", "module_gravity", "gravity"}
        )
        force = self.vector(payload.get("force", [0.0, 0.0, 0.0]), "payload.force")
        moment = self.vector(payload.get("moment", [0.0, 0.0, 0.0]), "payload.moment")
        goals, sequence = self.goals(top, ik, held=any(force) or any(moment))
        start, goal = goals[0][1], goals[-1][1]
        module_gravity = payload.get("module_gravity", False)
        if not isinstance(module_gravity, bool):
            raise self.fail(
                "payload.module_gravity", f"must be true or false, got {_short(module_gravity)}"
            )

        obstacles_data = top.get("obstacles", [])
        if not isinstance(obstacles_data, list):
            raise self.fail("obstacles", "must be an array of tables ([[obstacles]])")
        if len(obstacles_data) > MAX_OBSTACLES:
            raise self.fail(
                "obstacles", f"holds {len(obstacles_data)} obstacles; at most {MAX_OBSTACLES}"
            )
        obstacles = tuple(self.obstacle(o, f"obstacles[{i}]") for i, o in enumerate(obstacles_data))
        floor = self.floor(top["floor"]) if "floor" in top else None
        for label, wp in goals:
            for i, solid in enumerate(obstacles):
                gap = float(solid.distance(wp.position)[0])
                if gap < 0.0:
                    raise self.fail(
                        f"{label}.position",
                        f"lies inside obstacles[{i}] ({solid.describe()}; {-gap:.3f} m "
                        "deep); move it or the obstacle",
                    )
            if floor is not None and wp.position[2] < floor.height:
                raise self.fail(
                    f"{label}.position",
                    f"lies below the floor (z = {wp.position[2]:g} m < floor.height = "
                    f"{floor.height:g} m)",
                )

        path = self.table(top.get("path", {}), "path", {"dt"})
        dt = self.number(path.get("dt", 0.004), "path.dt", positive=True)
        dof = self.table(top.get("dof", {}), "dof", {"min", "max"})
        min_dof = self.integer(dof.get("min", 2), "dof.min", 1)
        max_dof = self.integer(dof.get("max", 6), "dof.max", 1)
        if max_dof < min_dof:
            raise self.fail("dof.max", f"must be >= dof.min ({min_dof}), got {max_dof}")

        pl = self.table(
            top.get("planner", {}),
            "planner",
            {
                "method",
                "cascade",
                "budget",
                "rounds",
                "goal_samples",
                "extension",
                "max_intermediate",
                "rrt_step",
                "rrt_max_nodes",
                "rrt_max_samples",
                "rrt_goal_bias",
                "check_factor",
                "backtrack",
                "cut",
            },
        )
        pd = PlannerSettings()
        cut = pl.get("cut", pd.cut)
        if not isinstance(cut, bool):
            raise self.fail("planner.cut", f"must be true or false, got {_short(cut)}")
        method = pl.get("method", pd.method)
        if not isinstance(method, str) or method not in PLANNERS:
            raise self.fail(
                "planner.method",
                f"unknown planner {_short(method)}; valid: {', '.join(PLANNERS)}",
            )
        cascade = pl.get("cascade", list(pd.cascade))
        if (
            not isinstance(cascade, list)
            or not cascade
            or any(c not in CASCADE_PLANNERS for c in cascade)
            or len(set(cascade)) < len(cascade)
        ):
            raise self.fail(
                "planner.cascade",
                f"must be a list of distinct planners from {', '.join(CASCADE_PLANNERS)}, "
                f"got {cascade!r}",
            )
        planner = PlannerSettings(
            method=cast(Planner, method),
            cascade=tuple(cascade),
            budget=self.integer(pl.get("budget", pd.budget), "planner.budget", 1),
            rounds=self.integer(pl.get("rounds", pd.rounds), "planner.rounds", 1),
            goal_samples=self.integer(
                pl.get("goal_samples", pd.goal_samples), "planner.goal_samples", 0
            ),
            extension=self.number(
                pl.get("extension", pd.extension), "planner.extension", minimum=0.0
            ),
            max_intermediate=self.integer(
                pl.get("max_intermediate", pd.max_intermediate), "planner.max_intermediate", 0
            ),
            rrt_step=self.number(
                pl.get("rrt_step", pd.rrt_step), "planner.rrt_step", positive=True
            ),
            rrt_max_nodes=self.integer(
                pl.get("rrt_max_nodes", pd.rrt_max_nodes), "planner.rrt_max_nodes", 1
            ),
            rrt_max_samples=self.integer(
                pl.get("rrt_max_samples", pd.rrt_max_samples), "planner.rrt_max_samples", 1
            ),
            rrt_goal_bias=self.number(
                pl.get("rrt_goal_bias", pd.rrt_goal_bias),
                "planner.rrt_goal_bias",
                minimum=0.0,
                maximum=1.0,
            ),
            check_factor=self.integer(
                pl.get("check_factor", pd.check_factor), "planner.check_factor", 1
            ),
            backtrack=self.integer(pl.get("backtrack", pd.backtrack), "planner.backtrack", 0),
            cut=cut,
        )
        return Task(
            name=name,
            base_position=base_position,
            base_rpy=base_rpy,
            start=start,
            goal=goal,
            force=force,
            moment=moment,
            module_gravity=module_gravity,
            gravity=self.vector(payload.get("gravity", [0.0, 0.0, -9.81]), "payload.gravity"),
            obstacles=obstacles,
            dt=dt,
            min_dof=min_dof,
            max_dof=max_dof,
            ik=ik,
            planner=planner,
            seed=seed,
            source=self.source,
            objective=(
                parse_objective(top["objective"], self.source)
                if "objective" in top
                else DEFAULT_OBJECTIVE
            ),
            floor=floor,
            via=tuple(w for _, w in goals[1:-1]),
            sequence=sequence,
        )


_SHAPE_FIELDS: dict[str, set[str]] = {
    "sphere": {"radius"},
    "box": {"size", "rpy"},
    "cylinder": {"radius", "length", "rpy"},
    "capsule": {"radius", "length", "rpy"},
}


def _fields(kind: str) -> str:
    """E.g. 'center, size, rpy' for a box."""
    order = ("radius", "size", "length", "rpy")
    return ", ".join(["center", *(k for k in order if k in _SHAPE_FIELDS[kind])])


def _short(value: Any) -> str:
    """A value for a message: its repr, cut to 60 characters."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else "a huge integer"
    return text if len(text) <= 60 else text[:57] + "..."
