"""One composition's problem: the task unpacked once into the robot's base frame.

A :class:`Problem` is built once per composition (``Context.problem``) and handed to the stages
and planners instead of ``(robot, collisions, task, ...)``: the robot, the goals in the base
frame with their IK settings (a :class:`~synth.model.targets.Target` and an
:class:`~synth.model.targets.IKSettings` per goal), the load carried on each segment in base
axes, the obstacles in the base frame, the collision model and the torque certifiers. The task
is a sequence of goals; the paper's start and goal are its two-goal case (one segment).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import pinocchio as pin

from synth.model.targets import IKSettings, Target
from synth.model.task import PlannerSettings, Task, Waypoint
from synth.physics.collision import CollisionModel, Obstacle, base_obstacles
from synth.physics.path import JointPath
from synth.physics.robot import Robot
from synth.physics.torques import (
    Load,
    TorqueCertifier,
    check_path,
    fails_at_coarse,
    holds_payload,
)


@dataclass(frozen=True, eq=False)
class Goal:
    """One goal of the sequence, in the robot's base frame.

    Attributes:
        index: Position in the sequence (0 = the start).
        label: How reasons name it: ``start`` and ``goal`` for a two-goal task, else
            ``goal 3`` (1-based) with the goal's name, e.g. ``goal 3 (place)``.
        target: The IK target (position, orientation or None) in the base frame.
        settings: The IK settings with the goal's tolerances.
        waypoint: The goal as the task gives it (world frame).
    """

    index: int
    label: str
    target: Target
    settings: IKSettings
    waypoint: Waypoint

    @property
    def called(self) -> str:
        """The goal in a sentence: 'the start', 'the goal', 'goal 3 (place)'."""
        return f"the {self.label}" if self.label in ("start", "goal") else self.label


@dataclass(frozen=True, eq=False)
class Problem:
    """A composition's task in its base frame (module docstring).

    Attributes:
        robot: The composition's Pinocchio robot.
        task: The task it was built from (settings: dt, seed, planner, IK).
        goals: The goals in order; a path runs through them segment by segment.
        phases: The load held before the first goal, then after each goal's change (base axes,
            ``len(goals) + 1`` entries): segment ``k`` (goal ``k`` to goal ``k + 1``) carries
            ``phases[k + 1]``, goal ``k`` holds ``phases[k]`` and ``phases[k + 1]``.
        obstacles: The task's obstacles and floor in the base frame.
    """

    robot: Robot
    task: Task
    goals: tuple[Goal, ...]
    phases: tuple[Load, ...]
    obstacles: tuple[Obstacle, ...]

    @classmethod
    def of(cls, robot: Robot, task: Task) -> Problem:
        """The problem of ``robot`` for ``task``."""
        phases = tuple(Load(*load) for load in task.phase_loads_base)
        obstacles = tuple(base_obstacles(task.obstacles, task.floor, task.T_world_base))
        return cls(robot, task, task_goals(task), phases, obstacles)

    # ---------------------------------------------------------------- settings

    @property
    def name(self) -> str:
        """The composition's name ('robot' without one)."""
        return self.robot.composition.name if self.robot.composition else "robot"

    @property
    def dt(self) -> float:
        """Normalised time step of a segment's samples."""
        return self.task.dt

    @property
    def seed(self) -> int:
        return self.task.seed

    @property
    def planner(self) -> PlannerSettings:
        return self.task.planner

    @property
    def T_world_base(self) -> np.ndarray:
        """4x4 pose of the base in the world."""
        return self.task.T_world_base

    @property
    def segments(self) -> int:
        """Number of segments (goals less one)."""
        return len(self.goals) - 1

    @property
    def start(self) -> Goal:
        return self.goals[0]

    @property
    def goal(self) -> Goal:
        """The last goal."""
        return self.goals[-1]

    @property
    def loads(self) -> tuple[Load, ...]:
        """The load carried on each segment, in order."""
        return self.phases[1:-1]

    @property
    def load(self) -> Load:
        """The load of the first segment (the only one of a two-goal task)."""
        return self.loads[0]

    def segment_label(self, segment: int) -> str:
        """E.g. 'segment 2 (goal 2 -> goal 3 (place))'; '' for a one-segment task."""
        if self.segments == 1:
            return ""
        a, b = self.goals[segment], self.goals[segment + 1]
        return f"segment {segment + 1} ({a.label} -> {b.label})"

    # ---------------------------------------------------------------- loads

    def goal_loads(self, goal: int) -> tuple[Load, ...]:
        """The distinct loads held at a goal: before its payload change and after it."""
        before, after = self.phases[goal], self.phases[goal + 1]
        return (before,) if before.key == after.key else (before, after)

    def holds_at(self, goal: int, q: np.ndarray) -> bool:
        """The joints hold every load of the goal at q (eq. 5)."""
        return all(holds_payload(self.robot, load, q) for load in self.goal_loads(goal))

    def certifier(self, segment: int = 0) -> TorqueCertifier:
        """The torque certifier of a segment's load."""
        return TorqueCertifier.of(self.robot, self.loads[segment])

    def check_path(
        self, path: JointPath, dt: float | None = None, segment: int = 0
    ) -> tuple[bool, str, float]:
        """:func:`synth.physics.torques.check_path` under the segment's load (dt: the task's)."""
        return check_path(self.robot, self.loads[segment], path, self.dt if dt is None else dt)

    def fails_at_coarse(self, path: JointPath, dt: float | None = None, segment: int = 0) -> bool:
        """:func:`synth.physics.torques.fails_at_coarse` under the segment's load: True only
        when :meth:`check_path` fails."""
        return fails_at_coarse(self.robot, self.loads[segment], path, self.dt if dt is None else dt)

    def segment_at(self, path: JointPath, stops: list[int] | None, times: np.ndarray) -> np.ndarray:
        """The segment (goal k to goal k + 1) of each time of a path through the goals
        (``stops``: the indices of its goal waypoints; None: every waypoint is a goal, or a
        one-segment task)."""
        if self.segments == 1:
            return np.zeros(len(times), dtype=int)
        goal_times = path.breaks[np.arange(len(path.waypoints)) if stops is None else stops]
        inner = goal_times[1:-1]
        return np.searchsorted(inner, times, side="right").astype(int)

    # ---------------------------------------------------------------- obstacles

    @cached_property
    def collisions(self) -> CollisionModel:
        """The robot's collision model for the obstacles (built when first asked for)."""
        return CollisionModel(self.robot, list(self.obstacles))

    def with_collisions(self, model: CollisionModel) -> Problem:
        """The same problem with another collision model (its obstacles become the problem's)."""
        problem = replace(self, obstacles=tuple(model.obstacles))
        problem.__dict__["collisions"] = model  # the cached property's slot
        return problem

    def tcp_world(self, Q: np.ndarray) -> np.ndarray:
        """TCP positions of configurations Q (m, nq) in the world frame [m], shape (m, 3).

        Pinocchio's TCP position at each configuration (:meth:`Robot.tcp_position`'s calls),
        then ``R p + t`` with (R, t) the base's world pose; when R is the identity, ``p + t``:
        the same numbers (each product is exact, p_i or a zero, and so is their sum; a zero's
        sign can differ, and adding t, unless it is -0.0, gives the same +0.0)."""
        robot = self.robot
        model, data, frame = robot.model, robot.data, robot.tcp_frame
        forward, place = pin.forwardKinematics, pin.updateFramePlacement
        Q = np.asarray(Q, dtype=float).reshape(-1, robot.nq)
        P = np.empty((len(Q), 3))
        for k, q in enumerate(Q):
            forward(model, data, q)
            P[k] = place(model, data, frame).translation
        T = self.T_world_base
        R, t = T[:3, :3], T[:3, 3]
        if np.array_equal(R, np.eye(3)) and not np.any((t == 0.0) & np.signbit(t)):
            return P + t
        return np.array([R @ p + t for p in P]).reshape(-1, 3)

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Base-frame points (k, 3) in the world frame [m]."""
        T = self.T_world_base
        return points @ T[:3, :3].T + T[:3, 3] if len(points) else points


def task_goals(task: Task) -> tuple[Goal, ...]:
    """The task's goals in the base frame (what a problem holds; no robot needed)."""
    labels = goal_labels(task)
    return tuple(
        Goal(k, labels[k], task.target(w), task.ik_settings(w), w)
        for k, w in enumerate(task.waypoints)
    )


def goal_labels(task: Task) -> tuple[str, ...]:
    """How reasons name the task's goals: ``start``/``goal`` for two, else ``goal k (name)``."""
    waypoints = task.waypoints
    if len(waypoints) == 2 and not any(w.name for w in waypoints):
        return ("start", "goal")
    return tuple(
        f"goal {k + 1}" + (f" ({w.name})" if w.name else "") for k, w in enumerate(waypoints)
    )
