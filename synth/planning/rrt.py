"""TS-RRT, the paper's baseline (Sec. IV, after [19]): a rapidly-exploring tree in task space.

Samples are drawn uniformly in the ball around the base whose radius is the chain's reach
length (the goal with probability ``rrt_goal_bias``); the tree grows from its nearest node by
at most ``rrt_step`` [m]; IK maps the new point to joint space from the parent's joint
positions; the joint-space segment from the parent must hold limits and torques and be
certified free by the same collision model (lazily: see :func:`ts_rrt`). The tree is done when
a node within one step of the goal connects to it, and fails when it holds ``rrt_max_nodes``
nodes or has drawn ``rrt_max_samples`` samples.
"""

from __future__ import annotations

import numpy as np

from synth.model.targets import Target
from synth.physics.ik import solve_from
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.torques import holds_payload
from synth.planning.avoidance import PlanResult, segment_ok

SEGMENT_DT = 1.0
"""Sample step within one tree edge: its two ends; the certified checks bisect where needed."""


def sample_ball(rng: np.random.Generator, center: np.ndarray, radius: float) -> np.ndarray:
    """A point drawn uniformly in the ball (centre [m], radius [m])."""
    direction = rng.normal(size=3)
    direction /= max(float(np.linalg.norm(direction)), 1e-12)
    return center + direction * radius * rng.random() ** (1.0 / 3.0)


class _Tree:
    """A tree of task-space nodes with their configurations; pruned subtrees leave it."""

    def __init__(self, capacity: int):
        self.points = np.empty((capacity, 3))
        self.configurations: list[np.ndarray] = []
        self.parents: list[int] = []
        self.children: list[list[int]] = []
        self.alive = np.zeros(capacity, dtype=bool)
        self.certified: set[int] = set()  # nodes whose edge from their parent is certified

    @property
    def size(self) -> int:
        return int(self.alive.sum())

    def add(self, point: np.ndarray, q: np.ndarray, parent: int) -> int:
        node = len(self.configurations)
        if node == len(self.points):  # pruned nodes keep their slots: grow
            self.points = np.vstack([self.points, np.empty_like(self.points)])
            self.alive = np.concatenate([self.alive, np.zeros_like(self.alive)])
        self.points[node] = point
        self.configurations.append(q)
        self.parents.append(parent)
        self.children.append([])
        self.alive[node] = True
        if parent >= 0:
            self.children[parent].append(node)
        return node

    def nearest(self, point: np.ndarray) -> int:
        d = np.sum((self.points[: len(self.configurations)] - point) ** 2, axis=1)
        d[~self.alive[: len(self.configurations)]] = np.inf
        return int(np.argmin(d))

    def branch(self, node: int) -> list[int]:
        """The nodes from the root to ``node``."""
        nodes = []
        while node >= 0:
            nodes.append(node)
            node = self.parents[node]
        return nodes[::-1]

    def prune(self, node: int) -> None:
        """Remove ``node`` and everything below it."""
        stack = [node]
        while stack:
            n = stack.pop()
            self.alive[n] = False
            stack.extend(self.children[n])
        parent = self.parents[node]
        if parent >= 0:
            self.children[parent].remove(node)

    def edges(self) -> tuple[tuple[int, int], ...]:
        return tuple((p, c) for c, p in enumerate(self.parents) if p >= 0 and self.alive[c])


def ts_rrt(
    problem: Problem, q_start: np.ndarray, rng: np.random.Generator, segment: int = 0
) -> PlanResult:
    """Grow a TS-RRT from q_start to the goal that ends the task's ``segment``, under that
    segment's load.

    As in the paper, each new configuration is checked (collision-free, torques within the
    limits) when it joins the tree; the joint-space edges are certified lazily, only those on
    a branch that reaches the goal, and a branch whose edge fails loses the subtree below it.
    """
    robot, settings = problem.robot, problem.planner
    assert robot.composition is not None
    target, ik = problem.goals[segment + 1].target, problem.goals[segment + 1].settings
    goal = target.position
    radius = robot.composition.reach_length
    tree = _Tree(settings.rrt_max_nodes + 2)
    tree.add(robot.tcp_position(q_start), np.asarray(q_start, dtype=float), -1)
    evaluations, attempts, goal_node = 0, 0, -1
    while tree.size < settings.rrt_max_nodes and attempts < settings.rrt_max_samples:
        attempts += 1
        sample = (
            goal if rng.random() < settings.rrt_goal_bias else sample_ball(rng, np.zeros(3), radius)
        )
        near = tree.nearest(sample)
        step = sample - tree.points[near]
        distance = float(np.linalg.norm(step))
        if distance < 1e-9:
            continue
        p_new = tree.points[near] + step * min(1.0, settings.rrt_step / distance)
        q_new, _, _, ok = solve_from(robot, Target(p_new), tree.configurations[near], ik)
        evaluations += 1
        if not ok or not _configuration_ok(problem, segment, q_new):
            continue
        new = tree.add(robot.tcp_position(q_new), q_new, near)
        if float(np.linalg.norm(tree.points[new] - goal)) > settings.rrt_step:
            continue
        q_goal, _, _, ok = solve_from(robot, target, q_new, ik)  # with its orientation
        evaluations += 1
        if not ok or not _configuration_ok(problem, segment, q_goal):
            continue
        end = tree.add(robot.tcp_position(q_goal), q_goal, new)
        failed, n = _first_failing_edge(problem, segment, tree, end)
        evaluations += n
        if failed < 0:
            goal_node = end
            break
        tree.prune(failed)
    cloud = tree.points[: len(tree.configurations)]
    if goal_node < 0:
        why = (
            f"no path within {settings.rrt_max_nodes} nodes"
            if tree.size >= settings.rrt_max_nodes
            else f"no path after {attempts} samples ({tree.size} nodes)"
        )
        return PlanResult(False, why, None, cloud, tree.edges(), evaluations)
    chain = [tree.configurations[n] for n in tree.branch(goal_node)]
    return PlanResult(True, "", JointPath(np.array(chain)), cloud, tree.edges(), evaluations)


def _configuration_ok(problem: Problem, segment: int, q: np.ndarray) -> bool:
    """A new node: collision-free, and the joints hold the segment's load."""
    load = problem.loads[segment]
    return problem.collisions.first_contact(q) is None and holds_payload(problem.robot, load, q)


def _first_failing_edge(problem: Problem, segment: int, tree: _Tree, end: int) -> tuple[int, int]:
    """(the child node of the first edge from the root to ``end`` that fails, or -1;
    evaluations)."""
    evaluations = 0
    for node in tree.branch(end)[1:]:
        if node in tree.certified:
            continue
        parent = tree.parents[node]
        edge = JointPath.cubic(tree.configurations[parent], tree.configurations[node])
        ok, _, n = segment_ok(problem, edge, SEGMENT_DT, segment)
        evaluations += n + 2
        if not ok:
            return node, evaluations
        tree.certified.add(node)
    return -1, evaluations
