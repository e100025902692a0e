"""A results folder as a 3D scene: the task's world, and a composition's bodies over time.

Shared by ``synth view`` (:mod:`synth.io.view`) and ``synth report`` (:mod:`synth.io.report_html`).
Everything is in the world frame [m]. The robot is drawn as its collision model
(:mod:`synth.physics.collision`): the base and links as capsules around their cylinders' axes,
joints as spheres at their cylinders' centres, the end effector as a sphere at the TCP. A body is a
segment ``a``-``b`` with a radius (a sphere has ``a == b``), so a pose over time is two points.

The clearance at each time is the closest body-obstacle pair of the collision model and its
two closest points (the closest self pair is kept beside it: links two apart touch their joint
sphere at a constant distance, so it says little), from closed-form segment-segment distances
(tests compare them with Coal's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np

from synth.exceptions import ResultsError, SynthError
from synth.io.results import SURVIVORS, Record, read_summary
from synth.model.shapes import Floor, Shape, shape_from_dict
from synth.model.transforms import rpy_matrix, transform
from synth.physics.path import JointPath

PLANNER_TITLES = {
    "path": "survivor's path",
    "obstacles": "proposed planner",
    "obstacles:rrt": "TS-RRT",
}


@dataclass(frozen=True)
class Target:
    """A task waypoint: position [m] and, when the task fixes it, orientation (3x3), world."""

    name: str
    position: np.ndarray
    rotation: np.ndarray | None


@dataclass(frozen=True)
class World:
    """What stands still: the task's obstacles, floor, start and goal, and the robot's base.

    Attributes:
        task: The task's name.
        obstacles: The task's shapes (:mod:`synth.model.shapes`), each with its name.
        floor: The floor, or None when the task has none.
        targets: The goals in order: the start, the goals between (``goal 2`` ...), the goal.
        T_world_base: 4x4 pose of the robot's base.
    """

    task: str
    obstacles: tuple[Shape, ...]
    floor: Floor | None
    targets: tuple[Target, ...]
    T_world_base: np.ndarray

    @classmethod
    def of(cls, summary: Mapping[str, Any]) -> World:
        """The world of a run's ``summary.json``."""
        task = summary["task"]
        targets = []
        via = [(f"goal {k + 2}", w) for k, w in enumerate(task.get("via", []))]
        for key, waypoint in [("start", task["start"]), *via, ("goal", task["goal"])]:
            rpy = waypoint.get("rpy")
            rotation = rpy_matrix(rpy) if rpy is not None else None
            label = f"{key} ({waypoint['name']})" if waypoint.get("name") and via else key
            targets.append(Target(label, np.asarray(waypoint["position"], float), rotation))
        obstacles = tuple(
            replace(shape_from_dict(o), name=o.get("name") or f"obstacle {i + 1}")
            for i, o in enumerate(task.get("obstacles", []))
        )
        return cls(
            task.get("name", ""),
            obstacles,
            _floor(task.get("floor")),
            tuple(targets),
            transform(task["base_position"], task["base_rpy"]),
        )

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) corners [m] of a box around the obstacles, targets and base."""
        points = [self.T_world_base[:3, 3]] + [t.position for t in self.targets]
        for o in self.obstacles:
            c = np.asarray(o.center, dtype=float)
            points += [c - o.bounding_radius, c + o.bounding_radius]
        cloud = np.array(points)
        return cloud.min(axis=0), cloud.max(axis=0)


def _floor(value: Any) -> Floor | None:
    """A task's floor: absent/None, a height [m], or a table with ``height`` (or ``z``)."""
    if value is None or value is False:
        return None
    if isinstance(value, int | float):
        return Floor(float(value))
    if isinstance(value, Mapping):
        return Floor(float(value.get("height", value.get("z", 0.0))))
    return Floor(0.0)


@dataclass(frozen=True)
class BodySpec:
    """One drawn body of the robot (see the module docstring).

    Attributes:
        label: E.g. ``link 2 (L1)``, as in rejection reasons.
        kind: ``base``, ``joint``, ``link`` or ``end_effector``.
        shape: ``capsule`` or ``sphere``.
        radius: [m].
    """

    label: str
    kind: str
    shape: str
    radius: float


@dataclass(frozen=True)
class Motion:
    """A robot moving along a path, sampled at the task's dt.

    Attributes:
        name: The composition.
        planner: Which path (``obstacles``, ``obstacles:rrt``, ``path``, ...).
        times: Normalised times (m,) in [0, 1].
        q: Joint positions (m, nq) [rad | m].
        segments: Body end points (m, n_bodies, 2, 3) [m], world frame.
        tcp: The TCP trace (m, 3) [m], world frame.
        clearance: The closest body-obstacle pair's signed distance (m,) [m] (of all pairs
            when the task has no obstacles; inf without pairs).
        closest: Its two closest points (m, 2, 3) [m], world frame.
        pair: Index of the closest pair in ``pairs`` (m,), -1 without pairs.
        pairs: (body index, other) per pair: an obstacle index >= 0, or -1 - body index.
        self_clearance: The closest pair of bodies' signed distance (m,) [m] (inf if none).
    """

    name: str
    planner: str
    times: np.ndarray
    q: np.ndarray
    segments: np.ndarray
    tcp: np.ndarray
    clearance: np.ndarray
    closest: np.ndarray
    pair: np.ndarray
    pairs: tuple[tuple[int, int], ...]
    self_clearance: np.ndarray


class RobotScene:
    """One composition of a results folder, posed in the task's world.

    Attributes:
        name: The composition.
        world: The task's world.
        robot: Its :class:`~synth.physics.robot.Robot` (Pinocchio).
        collisions: Its :class:`~synth.physics.collision.CollisionModel` for the task's obstacles.
        bodies: The drawn bodies, base to end effector.
    """

    def __init__(self, folder: Path | str, name: str, *, summary: Mapping[str, Any] | None = None):
        from synth.model.assembly import assemble_urdf
        from synth.model.composition import parse_composition
        from synth.physics.collision import CollisionModel, base_obstacles
        from synth.physics.robot import Robot

        self.folder = Path(folder)
        self.name = name
        self.summary = summary if summary is not None else read_summary(self.folder)
        self.world = World.of(self.summary)
        library = _library(self.summary)
        composition = parse_composition(name, library)
        urdf_path = self.folder / SURVIVORS / f"{name}.urdf"
        self.urdf = (
            urdf_path.read_text(encoding="utf-8")
            if urdf_path.exists()
            else assemble_urdf(composition)
        )
        self.robot = Robot(self.urdf, composition)
        obstacles = base_obstacles(self.world.obstacles, self.world.floor, self.world.T_world_base)
        self.collisions = CollisionModel(self.robot, obstacles)
        self.bodies = tuple(
            BodySpec(b.label, b.kind, b.shape, b.radius) for b in self.collisions.bodies
        )

    @cached_property
    def joint_names(self) -> list[str]:
        """The URDF's moving joints, base to tip (the order of q)."""
        model = self.robot.model
        return [model.names[j] for j in range(1, model.njoints)]

    def segments(self, q: np.ndarray) -> np.ndarray:
        """Body end points at q (n_bodies, 2, 3) [m], world frame (one forward kinematics)."""
        import pinocchio as pin

        robot = self.robot
        pin.framesForwardKinematics(robot.model, robot.data, np.asarray(q, dtype=float))
        frames = robot.data.oMf
        out = np.empty((len(self.bodies), 2, 3))
        for i, body in enumerate(self.collisions.bodies):
            if body.shape == "sphere":  # the TCP sphere
                out[i] = frames[robot.tcp_frame].translation
                continue
            shape = robot.bodies[body.module]
            T = frames[shape.frame_id].homogeneous @ shape.T_frame_cylinder
            half = shape.length / 2 * T[:3, 2]
            out[i, 0], out[i, 1] = T[:3, 3] - half, T[:3, 3] + half
        T = self.world.T_world_base
        return out @ T[:3, :3].T + T[:3, 3]

    def motion(self, waypoints: Sequence[Sequence[float]] | np.ndarray, planner: str) -> Motion:
        """The robot along a joint path through ``waypoints``, at the task's dt."""
        path = JointPath(np.asarray(waypoints, dtype=float))
        times, Q = path.sample(float(self.summary["task"]["dt"]))
        return self.poses(Q, times, planner)

    def poses(self, Q: np.ndarray, times: np.ndarray, planner: str) -> Motion:
        """The robot at configurations Q (m, nq) labelled by ``times``."""
        S = np.array([self.segments(q) for q in Q]).reshape(len(Q), len(self.bodies), 2, 3)
        solid = self.world.obstacles or self.world.floor is not None
        which: Literal["obstacles", "all"] = "obstacles" if solid else "all"
        clearance, closest, pair = self.closest_pairs(Q, which)
        own = self.closest_pairs(Q, "self")[0]
        return Motion(
            self.name,
            planner,
            np.asarray(times, float),
            np.asarray(Q, float),
            S,
            S[:, -1, 0].copy(),
            clearance,
            closest,
            pair,
            tuple(self.collisions.pairs),
            own,
        )

    def closest_pairs(
        self, Q: np.ndarray, which: Literal["all", "obstacles", "self"] = "all"
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(clearance (m,) [m], closest points (m, 2, 3) [m] world frame, pair (m,)) at
        configurations Q (m, nq), over all pairs, the body-obstacle ones or the self ones, by
        the collision model itself (Coal on the URDF's cylinders and the TCP sphere); pair
        indexes the collision model's ``pairs`` (-1 where there is none)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        m = len(Q)
        clearance, closest, pair = np.full(m, np.inf), np.zeros((m, 2, 3)), np.full(m, -1)
        T = self.world.T_world_base
        for k, q in enumerate(Q):
            d_world, i_world, d_own, i_own = self.collisions.clearances(q)
            options = []
            if which != "self" and i_world >= 0:
                options.append((d_world, i_world))
            if which != "obstacles" and i_own >= 0:
                options.append((d_own, i_own))
            if not options:
                continue
            clearance[k], pair[k] = min(options)
            closest[k] = self.collisions.nearest_points(int(pair[k])) @ T[:3, :3].T + T[:3, 3]
        return clearance, closest, pair

    def pair_label(self, pair: int) -> tuple[str, str]:
        """(the body's label, the other body's or obstacle's name) of a pair."""
        if pair < 0:
            return "", ""
        body, other = self.collisions.pairs[pair]
        if other >= 0:
            return self.bodies[body].label, self.collisions.obstacles[other].name
        return self.bodies[body].label, self.bodies[-1 - other].label


def _library(summary: Mapping[str, Any]) -> Any:
    from synth.model.library import load_library

    path = summary["library"]["path"]
    try:
        return load_library(path)
    except SynthError as e:
        raise ResultsError(f"summary.json: library.path {path!r} cannot be loaded ({e})") from e


def ranked_survivors(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The survivors best first, as ``{"name": ..., "rank": ..., <cost terms>}`` rows.

    Uses ``summary["ranking"]`` when the run ranked its survivors (a list of names or of
    rows with a ``name``, best first); otherwise the survivors in index order, unranked.
    """
    ranking = summary.get("ranking")
    if isinstance(ranking, Mapping):  # e.g. {"objective": ..., "ranked": [...]}
        ranking = next((v for v in ranking.values() if isinstance(v, list)), None)
    if isinstance(ranking, list) and ranking:
        rows = []
        for position, entry in enumerate(ranking):
            row = dict(entry) if isinstance(entry, Mapping) else {"name": str(entry)}
            row.setdefault("rank", position + 1)
            rows.append(row)
        return rows
    return [{"name": name} for name in summary.get("survivors", [])]


def is_ranked(summary: Mapping[str, Any]) -> bool:
    """Whether the run ranked its survivors."""
    return bool(ranked_survivors(summary)) and "rank" in ranked_survivors(summary)[0]


def stored_paths(document: Mapping[str, Any]) -> dict[str, list[list[float]]]:
    """Each planner's path of a survivor's JSON (``obstacles``, ``obstacles:rrt``, any other
    ``obstacles:<planner>`` entry with ``waypoints``), or its ``path`` when there are none."""
    paths: dict[str, list[list[float]]] = {}
    for key, value in document.items():
        if (
            key.startswith("obstacles")
            and isinstance(value, Mapping)
            and value.get("waypoints")
            and value.get("passed", True)
        ):
            paths[key] = value["waypoints"]
    main = document.get("path", {}).get("waypoints")
    if main is not None and not any(np.array_equal(main, w) for w in paths.values()):
        paths = {"path": main, **paths}
    return paths


def planner_title(key: str) -> str:
    """E.g. ``obstacles:rrt`` -> ``TS-RRT``."""
    return PLANNER_TITLES.get(key, key)


# ------------------------------------------------------------------ rejected compositions


@dataclass(frozen=True)
class Failure:
    """Why a composition was rejected, shown on a configuration.

    Attributes:
        stage: The stage that rejected it.
        reason: The record's reason.
        q: The configuration to show [rad | m].
        what: What ``q`` is (e.g. ``the deepest contact on the obstacle-free path, t = 0.456``).
        highlight: Indices of the bodies at fault (colliding, or the overloaded joint).
        obstacle: Index of the obstacle involved, or None.
    """

    stage: str
    reason: str
    q: np.ndarray
    what: str
    highlight: tuple[int, ...]
    obstacle: int | None


def failure(scene: RobotScene, record: Record) -> Failure:
    """The configuration that shows why ``record`` was rejected, and the bodies at fault.

    obstacles: the deepest contact of the obstacle-free path (where the planners begin), or
    the colliding start/goal configuration; static: the least loaded IK solution with its
    most loaded joint; path: the first overloaded sample of the closest solution pair's cubic
    path; earlier stages: an IK solution, or the middle of the joint ranges.
    """
    from synth.physics.solutions import solution_pairs

    robot, collisions, data = scene.robot, scene.collisions, record.data
    starts = [np.asarray(q, float) for q in data.get("q_start", [])]
    goals = [np.asarray(q, float) for q in data.get("q_goal", [])]
    if record.stage.startswith("obstacles"):
        configurations = []
        if "path_waypoints" in data:
            deepest = _deepest_contact(scene, np.asarray(data["path_waypoints"], float))
            if deepest is not None:
                configurations.append(deepest)
        configurations += [(q, "a start IK solution") for q in starts]
        configurations += [(q, "a goal IK solution") for q in goals]
        for q, what in configurations:
            contact = collisions.first_contact(q)
            if contact is not None:
                return _contact_failure(scene, record, q, what)
    if starts and goals and record.stage in ("static", "path"):
        q, joint, what = _most_loaded(scene, record.stage, starts, goals, solution_pairs)
        return Failure(record.stage, record.reason, q, what, _joint_body(scene, joint), None)
    if starts or goals:
        q = (starts or goals)[0]
        return Failure(
            record.stage,
            record.reason,
            q,
            f"an IK solution at the {'start' if starts else 'goal'}",
            (len(scene.bodies) - 1,),
            None,
        )
    middle = np.clip((robot.lower + robot.upper) / 2, -np.pi, np.pi)
    return Failure(record.stage, record.reason, middle, "the middle of the joint ranges", (), None)


def _deepest_contact(scene: RobotScene, waypoints: np.ndarray) -> tuple[np.ndarray, str] | None:
    """The sample of the obstacle-free path (at the task's dt) where the collision model's
    smallest value is lowest, when it is a contact (value <= 0 m): where the path goes
    deepest into an obstacle or another body, which shows the fault more plainly than the
    first, often grazing, contact."""
    times, Q = JointPath(waypoints).sample(float(scene.summary["task"]["dt"]))
    clearance = scene.collisions.closest_along(Q)
    k = int(np.argmin(clearance))
    if clearance[k] > 0.0:
        return None
    return Q[k], f"the deepest contact on the obstacle-free path, t = {times[k]:.3f}"


def _contact_failure(scene: RobotScene, record: Record, q: np.ndarray, what: str) -> Failure:
    d, _, pair = scene.closest_pairs(q[None])
    body, other = scene.collisions.pairs[int(pair[0])]
    bodies = (body,) if other >= 0 else (body, -1 - other)
    return Failure(
        record.stage,
        record.reason,
        q,
        f"{what} (clearance {float(d[0]):.3f} m)",
        bodies,
        other if other >= 0 else None,
    )


def _payload_base(scene: RobotScene) -> tuple[np.ndarray, np.ndarray]:
    R = scene.world.T_world_base[:3, :3]
    task = scene.summary["task"]
    return R.T @ np.asarray(task["force"], float), R.T @ np.asarray(task["moment"], float)


def _most_loaded(
    scene: RobotScene, stage: str, starts: list[np.ndarray], goals: list[np.ndarray], pairs: Any
) -> tuple[np.ndarray, int, str]:
    robot = scene.robot
    force, moment = _payload_base(scene)

    def ratio(q: np.ndarray) -> np.ndarray:
        return np.abs(robot.static_torques(q, force, moment)) / robot.effort

    if stage == "static":  # the end where even the least loaded solution fails
        best = [
            min(((q, where) for q in solutions), key=lambda c: float(ratio(c[0]).max()))
            for solutions, where in ((starts, "start"), (goals, "goal"))
        ]
        q, where = max(best, key=lambda c: float(ratio(c[0]).max()))
        r = ratio(q)
        what = f"the least loaded IK solution at the {where} ({r.max():.2f} x its limit)"
        return q, int(np.argmax(r)), what
    q_s, q_g = next(iter(pairs(tuple(starts), tuple(goals))))
    times, Q = JointPath.cubic(q_s, q_g).sample(float(scene.summary["task"]["dt"]))
    R = np.array([ratio(q) for q in Q])
    over = np.flatnonzero(R.max(axis=1) > 1.0 + 1e-9)  # the first excess, as the path stage
    k = int(over[0]) if len(over) else int(np.argmax(R.max(axis=1)))
    what = f"the first overloaded sample of the closest pair's cubic path, t = {times[k]:.3f}"
    return Q[k], int(np.argmax(R[k])), what


def _joint_body(scene: RobotScene, joint: int) -> tuple[int, ...]:
    """The body of the module that carries moving joint ``joint`` (0-based)."""
    composition = scene.robot.composition
    assert composition is not None
    movers = [k for k, m in enumerate(composition.modules) for _ in m.joints]
    module = movers[joint]
    return tuple(i for i, b in enumerate(scene.collisions.bodies) if b.module == module)
