"""Start and goal sets for the sampling planners: the kept IK solutions and more.

The kinematics stage keeps a few IK solutions per target (8 by default) and the static stage
keeps those that hold the payload; at an obstacle they may all collide, or be cut off from each
other by a joint limit, while other solutions of the same target are free. So each target's
set is searched further, from the kept solutions, until ``goal_samples`` valid ones (within
limits, collision-free, holding the payload) are found, and only those go to the planner.
The set remembers how many configurations were tried and why the others failed, for the
composition's reason.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.task import Task
from synth.physics.solutions import search_solutions
from synth.planning.edges import EdgeChecker, describe_state, failure_kind


@dataclass(frozen=True)
class ConfigurationSet:
    """The valid configurations of one target and what became of the others.

    Attributes:
        label: ``start`` or ``goal``.
        valid: Valid configurations (nq,), the kept ones first.
        tried: Distinct verified IK solutions looked at (the kept ones among them).
        kept: How many solutions the earlier stages kept (the search starts from them).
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
            f"(from {self.kept} kept solutions and a search of the solution set"
        )
        if self.failures:
            kinds = ", ".join(f"{k} {n}" for k, n in sorted(self.failures.items()))
            text += f"; invalid: {kinds}; e.g. {self.example}"
        return text + ")"


def configuration_set(
    checker: EdgeChecker,
    task: Task,
    label: str,
    kept: Sequence[np.ndarray],
    rng: np.random.Generator,
) -> ConfigurationSet:
    """The valid configurations at the task's start or goal: a search of the target's solution
    set (:func:`synth.physics.solutions.search_solutions`, from the kept solutions, random seeds and
    null-space walks) until ``goal_samples`` valid ones are found or its rounds end."""
    waypoint = task.start if label == "start" else task.goal
    found = search_solutions(
        checker.robot,
        task.target(waypoint),
        task.ik_settings(waypoint),
        rng,
        max(1, task.planner.goal_samples),
        starts=kept,
        accept=checker.state_ok,
        seeds=task.planner.goal_samples,
    )
    failures: Counter[str] = Counter()
    example = ""
    for q in found.rejected:
        why = describe_state(checker.robot, checker.collisions, task, q)
        failures[failure_kind(why)] += 1
        example = example or why
    return ConfigurationSet(
        label,
        found.accepted,
        len(found.accepted) + len(found.rejected),
        len(kept),
        dict(failures),
        example,
    )
