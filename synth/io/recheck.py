"""The independent re-check of survivors, from their exported files alone.

Nothing here uses Pinocchio, Coal or synth's own kinematics: the survivor's URDF is parsed by
yourdfpy; the TCP at the start and goal comes from yourdfpy's forward kinematics; the path
samples go through a separate forward kinematics over yourdfpy's joints (checked against
yourdfpy's at the start and goal); the torques come from the geometric Jacobian of that
kinematics, the limits and efforts from the URDF, and the clearances of the URDF's own
collision cylinders (and the payload's sphere at the TCP) from closed-form distances (see
:func:`_clearance`; Coal only proposes directions for a separating-axis bound between two
cylinders). The orientation at an oriented waypoint is yourdfpy's TCP rotation put through the
same test as the IK's (:func:`synth.model.targets.orientation_within`, plain numpy: the angle,
or per-axis components in the goal's frame).
"""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import ResultsError
from synth.io.results import SURVIVORS, read_summary
from synth.model.shapes import Box, Cylinder, Shape, Sphere, shape_from_dict
from synth.model.targets import (
    OrientationTolerance,
    describe_error,
    describe_tolerance,
    orientation_error,
    orientation_within,
)
from synth.physics.distances import cylinder_support, point_cylinder, separation_bound
from synth.physics.path import JointPath, sample_times

RTOL = 1e-9


@dataclass(frozen=True)
class RecheckReport:
    """The re-check of one survivor's path.

    Attributes:
        name: Composition name.
        path: Which path: ``path`` (the final one) or ``rrt``.
        fk_error: Largest TCP position error at the start and the goal [m] (yourdfpy FK).
        samples: Path samples checked.
        peak_torque_ratio: Largest |tau_i| / tau_max_i along the path.
        min_clearance: Smallest distance (a lower bound between two cylinders) of the URDF's
            collision cylinders and the TCP sphere to the obstacles or each other along the
            path [m].
        problems: What failed; empty when the survivor passes.
    """

    name: str
    path: str
    fk_error: float
    samples: int
    peak_torque_ratio: float
    min_clearance: float
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems

    def describe(self) -> str:
        verdict = "ok" if self.ok else "FAIL: " + "; ".join(self.problems)
        return (
            f"{self.name} [{self.path}]: FK error {self.fk_error:.2e} m, peak torque "
            f"{self.peak_torque_ratio:.4f} of limit, clearance {self.min_clearance:.4f} m over "
            f"{self.samples} samples: {verdict}"
        )


def _rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (M, 3, 3) about a unit axis by angles (M,) (Rodrigues)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


class UrdfKinematics:
    """Forward kinematics over yourdfpy's parsed joints, vectorised over configurations."""

    def __init__(self, urdf_text: str):
        import yourdfpy  # it imports trimesh and scipy: only when a re-check runs

        self.urdf = yourdfpy.URDF.load(
            io.StringIO(urdf_text), load_meshes=False, build_collision_scene_graph=False
        )
        robot = self.urdf.robot
        self.joint_of = {j.child: j for j in robot.joints}
        self.actuated = [j.name for j in robot.joints if j.type in ("revolute", "prismatic")]
        self.root = self.urdf.base_link
        self.links = {link.name: link for link in robot.links}

    def chain(self, link: str) -> list[Any]:
        """The joints from the root to ``link``."""
        joints = []
        while link != self.root:
            joint = self.joint_of[link]
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def frames(self, Q: np.ndarray) -> dict[str, np.ndarray]:
        """Pose (M, 4, 4) of every link for configurations Q (M, n), and per actuated joint
        its frame before the motion under the joint's name."""
        M = len(Q)
        index = {name: i for i, name in enumerate(self.actuated)}
        poses: dict[str, np.ndarray] = {self.root: np.broadcast_to(np.eye(4), (M, 4, 4)).copy()}
        pending = [self.root]
        children: dict[str, list[Any]] = {}
        for joint in self.urdf.robot.joints:
            children.setdefault(joint.parent, []).append(joint)
        while pending:
            parent = pending.pop()
            for joint in children.get(parent, []):
                T = poses[parent] @ (joint.origin if joint.origin is not None else np.eye(4))
                if joint.name in index:
                    poses[joint.name] = T
                    q = Q[:, index[joint.name]]
                    axis = np.asarray(joint.axis, dtype=float)
                    motion = np.broadcast_to(np.eye(4), (M, 4, 4)).copy()
                    if joint.type == "revolute":
                        motion[:, :3, :3] = _rotation(axis, q)
                    else:
                        motion[:, :3, 3] = axis[None] * q[:, None]
                    T = T @ motion
                poses[joint.child] = T
                pending.append(joint.child)
        return poses


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (M,) from points p (M, 3) to segments a-b (M, 3)."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances (M,) between segments p1-q1 and p2-q2 (each (M, 3), possibly points);
    Ericson, Real-Time Collision Detection, Sec. 5.1.9."""
    eps = 1e-12
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = np.sum(d1 * d1, 1), np.sum(d2 * d2, 1), np.sum(d2 * r, 1)
    c, b = np.sum(d1 * r, 1), np.sum(d1 * d2, 1)
    safe_a, safe_e = np.maximum(a, eps), np.maximum(e, eps)
    denom = a * e - b * b
    s = np.where(
        denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1.0), 0, 1), 0.0
    )
    t = (b * s + f) / safe_e
    s = np.where(
        t < 0, np.clip(-c / safe_a, 0, 1), np.where(t > 1, np.clip((b - c) / safe_a, 0, 1), s)
    )
    t = np.clip(t, 0, 1)
    point2 = e <= eps  # the second segment is a point: t = 0
    s = np.where(point2, np.clip(-c / safe_a, 0, 1), s)
    t = np.where(point2, 0.0, t)
    point1 = a <= eps  # the first is a point: s = 0
    s = np.where(point1, 0.0, s)
    t = np.where(point1, np.where(point2, 0.0, np.clip(f / safe_e, 0, 1)), t)
    return np.linalg.norm((p1 + d1 * s[:, None]) - (p2 + d2 * t[:, None]), axis=1)


def recheck_path(
    urdf_text: str,
    kinds: Sequence[str],
    waypoints: np.ndarray,
    task: dict[str, Any],
    dt: float,
    name: str,
    label: str,
    stops: Sequence[int] | None = None,
) -> RecheckReport:
    """Re-check one path of one survivor (see the module docstring).

    Args:
        urdf_text: The survivor's URDF.
        kinds: Module kinds from base to end effector (``base``, ``joint``, ...).
        waypoints: The path's joint waypoints (k, n) [rad | m].
        task: The task as written in ``summary.json``.
        dt: Sample step (normalised time).
        name: Composition name, label: which path.
        stops: The indices of the waypoints at the task's goals, in order (None: the first
            and the last for a two-goal task, every waypoint for a goal sequence).
    """
    kin = UrdfKinematics(urdf_text)
    path = JointPath(np.asarray(waypoints, dtype=float))
    times = np.union1d(sample_times(dt), path.breaks)
    Q = path.at(times)
    problems: list[str] = []
    T_wb = np.eye(4)
    T_wb[:3, :3] = _rpy(task["base_rpy"])
    T_wb[:3, 3] = task["base_position"]
    goals = [task["start"], *task.get("via", []), task["goal"]]
    if stops is None:
        stops = [0, len(path.waypoints) - 1] if len(goals) == 2 else range(len(path.waypoints))
    stops = list(stops)
    if len(stops) != len(goals):
        problems.append(f"the path stops at {len(stops)} goals, the task has {len(goals)}")
        stops = [0, len(path.waypoints) - 1]
        goals = [goals[0], goals[-1]]
    names = (
        ["the start", "the goal"]
        if len(goals) == 2
        else [f"goal {k + 1}" for k in range(len(goals))]
    )

    # FK at every goal through yourdfpy itself, and agreement with ours.
    fk_error = 0.0
    at_goals = path.waypoints[stops]
    ours = kin.frames(at_goals)["tcp"]
    for k, (label_wp, q, wp) in enumerate(zip(names, at_goals, goals, strict=True)):
        kin.urdf.update_cfg(dict(zip(kin.actuated, q, strict=True)))
        T = kin.urdf.get_transform("tcp", kin.root)
        error = float(np.linalg.norm((T_wb @ T)[:3, 3] - np.asarray(wp["position"])))
        fk_error = max(fk_error, error)
        if error > wp["tolerance"] * (1 + 1e-6):
            problems.append(f"the TCP misses {label_wp} by {error:.2e} m")
        if wp.get("rpy") is not None:  # the rotation vector of R_goal^T R_tcp, the IK's test
            turn = orientation_error(_rpy(wp["rpy"]), (T_wb @ T)[:3, :3])
            tolerance = _orientation_tolerance(wp["orientation_tolerance"])
            if not orientation_within(turn, tolerance, slack=1e-6):
                problems.append(
                    f"the TCP is turned {describe_error(turn, tolerance)} from {label_wp}'s "
                    f"orientation (tolerance {describe_tolerance(tolerance)})"
                )
        # yourdfpy drops joint angles of a few 1e-9 rad, hence the 1e-6 m (not 1e-12).
        if np.abs(T - ours[k]).max() > 1e-6:
            problems.append(f"two FKs of the URDF disagree at {label_wp}")

    joints = {j.name: j for j in kin.urdf.robot.joints}
    lower = np.array([joints[n].limit.lower for n in kin.actuated])
    upper = np.array([joints[n].limit.upper for n in kin.actuated])
    effort = np.array([joints[n].limit.effort for n in kin.actuated])
    if np.any(lower - 1e-9 > Q) or np.any(upper + 1e-9 < Q):
        problems.append("a joint leaves its URDF limits")

    poses = kin.frames(Q)
    R_wb = T_wb[:3, :3]
    masses = []
    if task["module_gravity"]:
        g = R_wb.T @ np.asarray(task["gravity"], dtype=float)
        for link in kin.links.values():
            if link.inertial is not None and link.inertial.mass > 0:
                com = poses[link.name] @ (
                    link.inertial.origin if link.inertial.origin is not None else np.eye(4)
                )
                masses.append((link.name, link.inertial.mass * g, com[:, :3, 3]))
    # Each segment under the load it carries (a goal's sample under both of its loads).
    goal_times = path.breaks[stops]
    peak = 0.0
    for k, (force, moment) in enumerate(_segment_wrenches(task, goals)):
        inside = (times >= goal_times[k] - 1e-12) & (times <= goal_times[k + 1] + 1e-12)
        tau = _torques(kin, joints, poses, R_wb.T @ force, R_wb.T @ moment, masses, inside)
        peak = max(peak, float(np.max(np.abs(tau) / effort)))
    if peak > 1.0 + RTOL:
        problems.append(f"a joint needs {peak:.6f} times its effort limit")

    clearance = _clearance(kin, poses, kinds, task, T_wb)
    if clearance <= 0.0:
        problems.append(f"a URDF collision shape touches an obstacle or itself ({clearance:.4f} m)")
    return RecheckReport(name, label, fk_error, len(times), peak, clearance, tuple(problems))


def _segment_wrenches(
    task: dict[str, Any], goals: list[dict[str, Any]]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(force [N], moment [N m]) in the world frame carried on each segment between goals:
    the payload from the start on, taken up at a goal that picks, put down at one that
    places."""
    wrench = (np.asarray(task["force"], dtype=float), np.asarray(task["moment"], dtype=float))
    out = []
    for wp in goals[:-1]:
        if wp.get("pick") is not None:
            wrench = (
                np.asarray(wp["pick"][0], dtype=float),
                np.asarray(wp["pick"][1], dtype=float),
            )
        elif wp.get("place"):
            wrench = (np.zeros(3), np.zeros(3))
        out.append(wrench)
    return out


def _torques(
    kin: UrdfKinematics,
    joints: dict[str, Any],
    poses: dict[str, np.ndarray],
    force: np.ndarray,
    moment: np.ndarray,
    masses: list[tuple[str, np.ndarray, np.ndarray]],
    rows: np.ndarray,
) -> np.ndarray:
    """Holding torques (m, n) at the samples ``rows`` of the poses (base axes)."""
    poses = {name: pose[rows] for name, pose in poses.items()}
    masses = [(link, weight, c[rows]) for link, weight, c in masses]
    p_tcp = poses["tcp"][:, :3, 3]
    tau = np.zeros((len(p_tcp), len(kin.actuated)))
    for i, jname in enumerate(kin.actuated):
        frame = poses[jname]
        z = frame[:, :3, :3] @ np.asarray(joints[jname].axis, dtype=float)
        o = frame[:, :3, 3]
        if joints[jname].type == "prismatic":
            tau[:, i] = -(z @ force)
            beyond = _beyond(kin, jname)
            for link, weight, _ in masses:
                if link in beyond:
                    tau[:, i] -= z @ weight
        else:
            tau[:, i] = -np.sum(np.cross(z, p_tcp - o) * force, axis=1) - z @ moment
            beyond = _beyond(kin, jname)
            for link, weight, c in masses:
                if link in beyond:
                    tau[:, i] -= np.sum(np.cross(z, c - o) * weight, axis=1)
    return tau


def _beyond(kin: UrdfKinematics, joint: str) -> set[str]:
    """Links moved by a joint."""
    child = next(j.child for j in kin.urdf.robot.joints if j.name == joint)
    return {
        name for name in kin.links if name == child or any(j.name == joint for j in kin.chain(name))
    }


def _orientation_tolerance(value: float | list[float]) -> OrientationTolerance:
    """A waypoint's orientation tolerance as ``summary.json`` has it: a number or 3 numbers."""
    if isinstance(value, list):
        x, y, z = (float(v) for v in value)
        return (x, y, z)
    return float(value)


def _rpy(rpy: list[float]) -> np.ndarray:
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _clearance(
    kin: UrdfKinematics,
    poses: dict[str, np.ndarray],
    kinds: Sequence[str],
    task: dict[str, Any],
    T_wb: np.ndarray,
) -> float:
    """Smallest clearance of the URDF's collision cylinders and the TCP sphere [m].

    Every ``<collision>`` cylinder of the URDF, posed by our own FK, and a sphere of the end
    effector's radius at the TCP (the payload). Against each sphere obstacle: the exact
    closed form (:func:`~synth.physics.distances.point_cylinder`). Self: every two shapes whose
    modules are at least two apart; the TCP sphere by the same closed form, two cylinders by a
    lower bound on their distance, the larger of the enclosing capsules' distance (closed
    form) and, where that is not positive, the separating-axis bound along the direction
    between the closest points Coal finds on the URDF's cylinders (closed form again, so
    Coal only proposes the direction: the bound holds whatever Coal returns).
    """
    cylinders = []  # (module, pose (M, 4, 4), radius, length)
    for name, link in kin.links.items():
        for collision in link.collisions:
            module = int(name[1 : name.index("_")])  # m<position>_<module>_...
            cylinder = collision.geometry.cylinder
            if cylinder is None:
                raise ResultsError(f"{name}: a collision shape that is not a cylinder")
            origin = collision.origin if collision.origin is not None else np.eye(4)
            cylinders.append((module, poses[name] @ origin, cylinder.radius, cylinder.length))
    end = len(kinds) - 1
    tcp = poses["tcp"][:, :3, 3]
    tcp_radius = next(r for m, _, r, _ in cylinders if m == end)
    lowest = np.inf
    for obstacle in task["obstacles"]:
        if obstacle.get("shape", "sphere") != "sphere":
            solid = shape_from_dict(obstacle)
            lowest = min(lowest, _solid_clearance(solid, cylinders, tcp, tcp_radius, T_wb))
            continue
        c = np.broadcast_to(
            (np.linalg.inv(T_wb) @ np.array([*obstacle["center"], 1.0]))[:3], tcp.shape
        )
        d = np.linalg.norm(tcp - c, axis=1) - tcp_radius
        for _, pose, radius, length in cylinders:
            d = np.minimum(d, point_cylinder(c, pose, radius, length))
        lowest = min(lowest, float(d.min()) - obstacle["radius"])
    if task.get("floor") is not None:
        height, up = float(task["floor"]["height"]), np.array([0.0, 0.0, 1.0])
        world = [(T_wb @ pose, r, length) for m, pose, r, length in cylinders if m != 0]
        z = tcp @ T_wb[:3, :3].T[:, 2] + T_wb[2, 3]
        lowest = min(lowest, float((z - tcp_radius).min()) - height)
        for T, r, length in world:  # the lowest point of a cylinder: -h(-e_z)
            low = -cylinder_support(T, r, length, np.broadcast_to(-up, (len(T), 3)))
            lowest = min(lowest, float(low.min()) - height)
    for i, (m_a, T_a, r_a, l_a) in enumerate(cylinders):
        if end - m_a >= 2:
            lowest = min(lowest, float((point_cylinder(tcp, T_a, r_a, l_a) - tcp_radius).min()))
        for m_b, T_b, r_b, l_b in cylinders[i + 1 :]:
            if abs(m_b - m_a) >= 2:
                lowest = min(
                    lowest, float(_cylinders_bound(T_a, (r_a, l_a), T_b, (r_b, l_b)).min())
                )
    return lowest


def _solid_clearance(
    shape: Shape,
    cylinders: Sequence[tuple[int, np.ndarray, float, float]],
    tcp: np.ndarray,
    tcp_radius: float,
    T_wb: np.ndarray,
) -> float:
    """The smallest clearance [m] of the TCP sphere (exact) and the cylinders (lower bounds)
    to a box, cylinder or capsule obstacle, in the world frame.

    A cylinder's bound is the larger of its centre's distance to the solid less its
    circumradius (the centre's ball holds it) and, where that is not positive, the
    separating-axis bound ``-h_solid(-n) - h_cylinder(n)`` along the direction n between the
    closest points Coal finds (closed form: it holds whatever Coal returns)."""
    tcp_w = tcp @ T_wb[:3, :3].T + T_wb[:3, 3]
    lowest = float((shape.distance(tcp_w) - tcp_radius).min())
    for _, pose, radius, length in cylinders:
        T = T_wb @ pose
        bound = shape.distance(T[:, :3, 3]) - np.hypot(radius, length / 2)
        close = np.flatnonzero(bound <= 0.0)
        if len(close):
            n = _coal_directions(shape, T[close], radius, length)
            sep = -shape.support(-n) - cylinder_support(T[close], radius, length, n)
            bound[close] = np.maximum(bound[close], sep)
        lowest = min(lowest, float(bound.min()))
    return lowest


def _coal_directions(shape: Shape, T: np.ndarray, radius: float, length: float) -> np.ndarray:
    """Unit directions (M, 3) from cylinders with poses T (M, 4, 4) towards a solid, from the
    closest points Coal finds (Coal only proposes them)."""
    import coal

    if isinstance(shape, Box):
        other = coal.Box(*shape.size)
    elif isinstance(shape, Sphere):
        other = coal.Sphere(shape.radius)
    elif isinstance(shape, Cylinder):
        other = coal.Cylinder(shape.radius, shape.length)
    else:
        other = coal.Capsule(shape.radius, shape.length)
    placement = coal.Transform3s(shape.rotation, np.asarray(shape.center, dtype=float))
    request, cylinder = coal.DistanceRequest(), coal.Cylinder(radius, length)
    n = np.zeros((len(T), 3))
    for k in range(len(T)):
        result = coal.DistanceResult()
        pose = coal.Transform3s(T[k, :3, :3], T[k, :3, 3])
        coal.distance(cylinder, pose, other, placement, request, result)
        w = result.getNearestPoint2() - result.getNearestPoint1()
        if result.min_distance < 0:
            w = -w  # penetrating: the witness points cross
        n[k] = w / max(float(np.linalg.norm(w)), 1e-300)
    return n


def _cylinders_bound(
    T_a: np.ndarray, a: tuple[float, float], T_b: np.ndarray, b: tuple[float, float]
) -> np.ndarray:
    """Lower bounds [m] on the distance of two cylinders (radius, length) along samples."""
    ends = []
    for T, (_, length) in ((T_a, a), (T_b, b)):
        centre, axis = T[:, :3, 3], T[:, :3, 2]
        ends.append((centre - axis * length / 2, centre + axis * length / 2))
    bound = _segment_segment(*ends[0], *ends[1]) - a[0] - b[0]  # capsules enclose them
    close = np.flatnonzero(bound <= 0.0)
    if len(close):
        import coal  # only proposes a direction; the bound is closed form

        shape_a, shape_b = coal.Cylinder(*a), coal.Cylinder(*b)
        request = coal.DistanceRequest()
        n = np.zeros((len(close), 3))
        for row, k in enumerate(close):
            result = coal.DistanceResult()
            coal.distance(
                shape_a,
                coal.Transform3s(T_a[k, :3, :3], T_a[k, :3, 3]),
                shape_b,
                coal.Transform3s(T_b[k, :3, :3], T_b[k, :3, 3]),
                request,
                result,
            )
            w = result.getNearestPoint2() - result.getNearestPoint1()
            if result.min_distance < 0:
                w = -w  # penetrating: the witness points cross
            n[row] = w / max(float(np.linalg.norm(w)), 1e-300)
        sep = separation_bound(T_a[close], a, T_b[close], b, n)
        bound[close] = np.maximum(bound[close], sep)
    return bound


def recheck_results(folder: Path | str) -> list[RecheckReport]:
    """Re-check every survivor of a results folder: its final path, and its TS-RRT path."""
    folder = Path(folder)
    summary = read_summary(folder)
    task = summary["task"]
    dt = task["dt"] / task["planner"]["check_factor"]
    from synth.model.library import load_library

    library = load_library(summary["library"]["path"])
    reports = []
    for name in summary["survivors"]:
        urdf = folder / SURVIVORS / f"{name}.urdf"
        document_path = folder / SURVIVORS / f"{name}.json"
        if not urdf.exists() or not document_path.exists():
            raise ResultsError(f"{folder}: survivor {name} has no URDF or JSON in {SURVIVORS}/")
        document = json.loads(document_path.read_text(encoding="utf-8"))
        kinds = [library[m].kind for m in name.split("-")]
        text = urdf.read_text(encoding="utf-8")
        final = np.array(document["path"]["waypoints"])
        planned = document.get("obstacles", {})
        stops = planned.get("goal_waypoints") if isinstance(planned, dict) else None
        reports.append(recheck_path(text, kinds, final, task, dt, name, "path", stops))
        rrt = document.get("obstacles:rrt", {})
        if rrt.get("passed") and "waypoints" in rrt:
            reports.append(
                recheck_path(
                    text,
                    kinds,
                    np.array(rrt["waypoints"]),
                    task,
                    dt,
                    name,
                    "rrt",
                    rrt.get("goal_waypoints"),
                )
            )
    return reports
