"""The task-space avoidance planner of Sec. III-C 5 (Fig. 2).

Plan the cubic joint-space path to the goal; where the end effector first hits an obstacle,
draw the line through the obstacle's centre that bisects the angle between the collision
point and the goal, intersect it with the obstacle extended by the end effector's radius and
the task's extension, and try the two intersection points, the one closer to the goal first
(eq. 6). IK maps the point to joint space; the path to it must be free, and the planner goes
on from there towards the goal, segment by segment. Any other collision type rejects the
composition, as in the paper.

Obstacles other than spheres (:func:`avoiding_points`): the same bisector through the shape's
centre, with each point where the line leaves the shape extended by the same margin (the
distance to the shape, exact, equals the margin there; found by bisection along the line);
the floor gets one point, the collision point lifted to the margin above the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.model.targets import Target
from synth.physics.collision import Obstacle
from synth.physics.ik import draw_seeds, solve
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.torques import TorqueCertifier


@dataclass(frozen=True)
class PlanResult:
    """The outcome of a planner.

    Attributes:
        ok: Whether a path to the goal was found.
        reason: Why not, with numbers (empty on success).
        path: The joint path (start, via points, goal), or None.
        points: Task-space points the planner placed (intermediate points, or RRT nodes) in
            the base frame [m], shape (k, 3).
        edges: RRT tree edges as (parent, child) node indices; empty for the avoidance planner.
        evaluations: Configurations whose collision distances were computed.
    """

    ok: bool
    reason: str
    path: JointPath | None
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    edges: tuple[tuple[int, int], ...] = ()
    evaluations: int = 0


def intermediate_points(
    p_collision: np.ndarray, p_goal: np.ndarray, center: np.ndarray, radius: float
) -> list[np.ndarray]:
    """Fig. 2: the two points where the bisector line through the obstacle's centre meets the
    extended sphere (radius [m]), the one closer to the goal first (eq. 6)."""
    u1 = p_collision - center
    u2 = p_goal - center
    u1 = u1 / max(float(np.linalg.norm(u1)), 1e-12)
    u2 = u2 / max(float(np.linalg.norm(u2)), 1e-12)
    d = u1 + u2
    if np.linalg.norm(d) < 1e-9:  # collision point and goal opposite: any perpendicular line
        helper = np.array([0.0, 0.0, 1.0]) if abs(u1[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        d = np.cross(u1, helper)
    d = d / np.linalg.norm(d)
    points = [center + radius * d, center - radius * d]
    return sorted(points, key=lambda p: float(np.linalg.norm(p_goal - p)))


def avoiding_points(
    obstacle: Obstacle, p_collision: np.ndarray, p_goal: np.ndarray, margin: float
) -> list[np.ndarray]:
    """The intermediate points around an obstacle at ``margin`` [m] from it (base frame),
    the one closer to the goal first: Fig. 2 for a sphere (its radius extended by the
    margin), the bisector's exits of the shape extended by the margin for a box, a cylinder
    or a capsule, and the collision point lifted to the margin above the floor."""
    if obstacle.kind == "sphere":
        return intermediate_points(p_collision, p_goal, obstacle.center, obstacle.radius + margin)
    if obstacle.kind == "floor":
        up = obstacle.rotation[:, 2]
        return [p_collision + (margin - float(obstacle.distance(p_collision)[0])) * up]
    points = []
    for p in intermediate_points(p_collision, p_goal, obstacle.center, 1.0):
        d = p - obstacle.center  # unit; the distance along it grows from <= 0 at the centre
        low, high = 0.0, obstacle.radius + margin  # beyond the bounding ball: >= margin
        for _ in range(60):
            middle = 0.5 * (low + high)
            if obstacle.distance(obstacle.center + middle * d)[0] < margin:
                low = middle
            else:
                high = middle
        points.append(obstacle.center + high * d)
    return sorted(points, key=lambda p: float(np.linalg.norm(p_goal - p)))


def segment_ok(
    problem: Problem, path: JointPath, dt: float, segment: int = 0
) -> tuple[bool, str, int]:
    """(ok, reason, evaluations): limits and torques (the load of the task's ``segment``)
    every dt, then certified free."""
    if not TorqueCertifier.of(problem.robot, problem.loads[segment]).passes_surely(path, dt):
        ok, reason, _ = problem.check_path(path, dt, segment)
        if not ok:
            return False, reason, 0
    check = problem.collisions.check_path(path, dt)
    if not check.free:
        assert check.contact is not None
        return False, f"{check.contact.describe()} at t = {check.t:.3f}", check.samples
    return True, "", check.samples


def plan_avoiding(
    problem: Problem,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    rng: np.random.Generator,
    *,
    direct_holds: bool = False,
    segment: int = 0,
) -> PlanResult:
    """The paper's planner from q_start to q_goal (verified IK solutions at the goals that
    begin and end the task's ``segment``), under that segment's load.

    Args:
        direct_holds: The cubic path from q_start to q_goal is known to hold the torques
            (the path stage checked it), so it is not checked again.
    """
    robot, collisions, dt = problem.robot, problem.collisions, problem.dt
    settings = problem.planner
    end = problem.goals[segment + 1]
    goal, ik = end.target.position, end.settings
    ee_radius = collisions.bodies[-1].radius
    waypoints = [np.asarray(q_start, dtype=float)]
    points: list[np.ndarray] = []
    evaluations = 0

    def fail(reason: str) -> PlanResult:
        return PlanResult(
            False, reason, None, np.array(points).reshape(-1, 3), evaluations=evaluations
        )

    while True:
        current = waypoints[-1]
        part = JointPath.cubic(current, q_goal)
        check = collisions.check_path(part, dt)
        evaluations += check.samples
        if check.free:
            if not (direct_holds and len(waypoints) == 1):
                ok, reason, _ = problem.check_path(part, dt, segment)
                if not ok:
                    return fail(f"segment {len(waypoints)} to the goal: {reason}")
            waypoints.append(np.asarray(q_goal, dtype=float))
            return PlanResult(
                True,
                "",
                JointPath(np.array(waypoints)),
                np.array(points).reshape(-1, 3),
                evaluations=evaluations,
            )
        contact = check.contact
        assert contact is not None and check.q is not None
        where = f"{contact.describe()} at t = {check.t:.3f} of segment {len(waypoints)}"
        if contact.kind != "end_effector":
            return fail(f"{where}; only end-effector collisions are avoided (Sec. III-C 5)")
        if len(points) >= settings.max_intermediate:
            return fail(
                f"{where}, after {len(points)} intermediate points (the most allowed "
                f"is {settings.max_intermediate})"
            )
        assert contact.obstacle is not None
        obstacle = collisions.obstacles[contact.obstacle]
        p_collision = robot.tcp_position(check.q)
        failures = []
        margin = ee_radius + settings.extension
        for p in avoiding_points(obstacle, p_collision, goal, margin):
            seeds = np.vstack(
                [check.q, current, q_goal, draw_seeds(robot.lower, robot.upper, ik.seeds, rng)[1:]]
            )
            solutions = solve(robot, Target(p), ik, seeds=seeds)
            if not solutions:
                failures.append("no IK solution")
                continue
            solutions.sort(key=lambda q: float(np.max(np.abs(q - current))))
            q_int = solutions[0]
            ok, why, n = segment_ok(problem, JointPath.cubic(current, q_int), dt, segment)
            evaluations += n
            if ok:
                waypoints.append(q_int)
                points.append(p)
                break
            failures.append(why)
        else:
            return fail(
                f"{where}; {'neither' if len(failures) > 1 else 'no'} intermediate point "
                f"around {obstacle.name} works "
                f"({'; '.join(failures)})"
            )
