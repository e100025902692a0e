"""TS-RRT, the paper's baseline (Sec. IV, after [19]): a rapidly-exploring tree in task space.

Samples are drawn uniformly in the ball around the base whose radius is the chain's reach
length (the goal with probability ``rrt_goal_bias``); the tree grows from its nearest node by
at most ``rrt_step`` [m]; IK maps the new point to joint space from the parent's joint
positions; the joint-space segment from the parent must hold limits and torques and be
certified free by the same collision model. The tree is done when a node within one step of
the goal connects to it, and fails when it holds ``rrt_max_nodes`` nodes or has drawn
``rrt_max_samples`` samples.
"""

from __future__ import annotations

import numpy as np

from synth.collision import CollisionModel
from synth.ik import Target, solve_from
from synth.path import JointPath
from synth.planner import PlanResult, segment_ok
from synth.robot import Robot
from synth.task import Task

SEGMENT_DT = 1.0
"""Sample step within one tree edge: its two ends; the certified checks bisect where needed."""


def sample_ball(rng: np.random.Generator, center: np.ndarray, radius: float) -> np.ndarray:
    """A point drawn uniformly in the ball (centre [m], radius [m])."""
    direction = rng.normal(size=3)
    direction /= max(float(np.linalg.norm(direction)), 1e-12)
    return center + direction * radius * rng.random() ** (1.0 / 3.0)


def ts_rrt(
    robot: Robot,
    collisions: CollisionModel,
    task: Task,
    q_start: np.ndarray,
    rng: np.random.Generator,
) -> PlanResult:
    """Grow a TS-RRT from q_start to the task's goal."""
    settings = task.planner
    assert robot.composition is not None
    goal = task.target(task.goal).position
    ik = task.ik_settings(task.goal)
    radius = robot.composition.reach_length
    tree = np.empty((settings.rrt_max_nodes + 1, 3))  # node positions, for nearest neighbours
    points = [robot.tcp_position(q_start)]
    tree[0] = points[0]
    configurations = [np.asarray(q_start, dtype=float)]
    parents = [-1]
    evaluations = 0
    attempts, max_attempts = 0, settings.rrt_max_samples
    goal_node = -1
    while len(points) < settings.rrt_max_nodes and attempts < max_attempts:
        attempts += 1
        sample = (
            goal if rng.random() < settings.rrt_goal_bias else sample_ball(rng, np.zeros(3), radius)
        )
        nodes = tree[: len(points)]
        near = int(np.argmin(np.sum((nodes - sample) ** 2, axis=1)))
        step = sample - nodes[near]
        distance = float(np.linalg.norm(step))
        if distance < 1e-9:
            continue
        p_new = nodes[near] + step * min(1.0, settings.rrt_step / distance)
        q_new, _, _, ok = solve_from(robot, Target(p_new), configurations[near], ik)
        if not ok:
            continue
        fine, _, n = _edge(robot, collisions, task, configurations[near], q_new)
        evaluations += n
        if not fine:
            continue
        points.append(robot.tcp_position(q_new))
        tree[len(points) - 1] = points[-1]
        configurations.append(q_new)
        parents.append(near)
        if float(np.linalg.norm(points[-1] - goal)) <= settings.rrt_step:
            q_goal, _, _, ok = solve_from(robot, Target(goal), q_new, ik)
            if ok:
                fine, _, n = _edge(robot, collisions, task, q_new, q_goal)
                evaluations += n
                if fine:
                    points.append(robot.tcp_position(q_goal))
                    configurations.append(q_goal)
                    parents.append(len(points) - 2)
                    goal_node = len(points) - 1
                    break
    edges = tuple((p, c) for c, p in enumerate(parents) if p >= 0)
    cloud = np.asarray(points)
    if goal_node < 0:
        why = (
            f"no path within {settings.rrt_max_nodes} nodes"
            if len(points) >= settings.rrt_max_nodes
            else f"no path after {attempts} samples ({len(points)} nodes)"
        )
        return PlanResult(False, why, None, cloud, edges, evaluations)
    chain = []
    node = goal_node
    while node >= 0:
        chain.append(configurations[node])
        node = parents[node]
    return PlanResult(True, "", JointPath(np.array(chain[::-1])), cloud, edges, evaluations)


def _edge(
    robot: Robot, collisions: CollisionModel, task: Task, q0: np.ndarray, q1: np.ndarray
) -> tuple[bool, str, int]:
    """One tree edge: the cubic segment q0 -> q1, limits, torques and certified free."""
    return segment_ok(robot, collisions, task, JointPath.cubic(q0, q1), SEGMENT_DT)
