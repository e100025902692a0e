"""Start and goal sets for the sampling planners: the kept IK solutions and more.

The kinematics stage keeps a few IK solutions per target (8 by default) and the static stage
keeps those that hold the payload; at an obstacle they may all collide, or be cut off from each
other by a joint limit, while other solutions of the same target are free. So each target's
set is the kept solutions plus ``goal_samples`` further ones, and only the valid ones (within
limits, collision-free, holding the payload) are given to the planner. The set remembers how
many configurations were tried and why the others failed, for the composition's reason.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.collision import CollisionModel
from synth.ik import IKSettings, Target, distinct, draw_seeds, solve
from synth.planning.edges import EdgeChecker, describe_state, failure_kind
from synth.robot import Robot
from synth.task import Task


@dataclass(frozen=True)
class ConfigurationSet:
    """The valid configurations of one target and what became of the others.

    Attributes:
        label: ``start`` or ``goal``.
        valid: Valid configurations (nq,), the kept ones first.
        tried: Distinct IK solutions looked at (kept + sampled).
        kept: How many of them came from the earlier stages.
        failures: Why the invalid ones fail, counted by kind (e.g. 'link hits O2').
        example: One invalid configuration's reason, with numbers.
    """

    label: str
    valid: tuple[np.ndarray, ...]
    tried: int
    kept: int
    failures: dict[str, int]
    example: str

    def describe(self) -> str:
        """E.g. '3 of 40 goal configurations valid (8 kept, 32 sampled; 37 collide: ...)'."""
        text = (
            f"{len(self.valid)} of {self.tried} {self.label} configurations valid "
            f"({self.kept} kept, {self.tried - self.kept} sampled"
        )
        if self.failures:
            kinds = ", ".join(f"{k} {n}" for k, n in sorted(self.failures.items()))
            text += f"; invalid: {kinds}; e.g. {self.example}"
        return text + ")"


def sample_more(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    rng: np.random.Generator,
    count: int,
    *,
    starts: Sequence[np.ndarray] = (),
) -> list[np.ndarray]:
    """Up to ``count`` further distinct IK solutions of one target, from random seeds."""
    seeds = draw_seeds(robot.lower, robot.upper, 2 * count + 1, rng)[1:]
    found = solve(robot, target, settings, seeds=seeds, max_solutions=count + len(starts))
    return [q for q in found if distinct(list(starts), q)][:count]


def configuration_set(
    checker: EdgeChecker,
    task: Task,
    label: str,
    kept: Sequence[np.ndarray],
    rng: np.random.Generator,
) -> ConfigurationSet:
    """The valid configurations at the task's start or goal (see the module docstring)."""
    robot, collisions = checker.robot, checker.collisions
    waypoint = task.start if label == "start" else task.goal
    extra = sample_more(
        robot,
        task.target(waypoint),
        task.ik_settings(waypoint),
        rng,
        task.planner.goal_samples,
        starts=kept,
    )
    return classify(checker, collisions, task, label, list(kept), extra)


def classify(
    checker: EdgeChecker,
    collisions: CollisionModel,
    task: Task,
    label: str,
    kept: list[np.ndarray],
    extra: list[np.ndarray],
) -> ConfigurationSet:
    """Split kept + extra configurations into valid ones and counted failures."""
    valid: list[np.ndarray] = []
    failures: Counter[str] = Counter()
    example = ""
    for q in kept + extra:
        if checker.state_ok(q):
            valid.append(q)
            continue
        why = describe_state(checker.robot, collisions, task, q)
        failures[failure_kind(why)] += 1
        example = example or why
    return ConfigurationSet(
        label, tuple(valid), len(kept) + len(extra), len(kept), dict(failures), example
    )
