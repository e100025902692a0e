"""Start and goal sets for the sampling planners: the kept IK solutions and more.

The kinematics stage keeps a few IK solutions per target (8 by default) and the static stage
keeps those that hold the payload; at an obstacle they may all collide, or be cut off from each
other by a joint limit, while other solutions of the same target are free. So each target's
set is searched further, from the kept solutions, until :data:`POOL` times ``goal_samples``
valid ones (within limits, collision-free, holding the payload) are found or the search's
rounds end, and ``goal_samples`` of them, spread over the pool by farthest-point selection in
joint space, go to the planner: the first valid configurations a search finds cluster (around
its seeds, often on one side of an obstacle), a spread set covers the branches and the
self-motion manifold the search reached. The set remembers how many configurations were
tried and why the others failed, for the composition's reason.
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from synth.physics.problem import Goal
from synth.physics.solutions import search_solutions
from synth.planning.edges import EdgeChecker

POOL = 4
"""The search looks for up to POOL times ``goal_samples`` valid configurations to choose from."""
ESCALATE = 4
"""Where fewer than ``goal_samples`` are valid, a second search with ESCALATE times the seeds."""


@dataclass(frozen=True)
class ConfigurationSet:
    """The valid configurations of one target and what became of the others.

    Attributes:
        label: ``start`` or ``goal``.
        valid: The valid configurations handed to the planner (nq,), spread over ``pool``.
        pool: How many valid configurations the search found (``valid`` is chosen from them).
        tried: Distinct verified IK solutions looked at (the kept ones among them).
        kept: How many solutions the earlier stages kept (the search starts from them).
        failures: Why the invalid ones fail, counted by kind (e.g. 'link hits O2').
        example: One invalid configuration's reason, with numbers.
    """

    label: str
    valid: tuple[np.ndarray, ...]
    pool: int
    tried: int
    kept: int
    failures: dict[str, int]
    example: str

    def describe(self) -> str:
        """E.g. '40 of 130 goal configurations valid, 32 of them spread for the planner (from
        8 kept solutions and a search of the solution set; invalid: link hits O2 90; e.g. ...)'."""
        text = f"{self.pool} of {self.tried} {self.label} configurations valid"
        if len(self.valid) < self.pool:
            text += f", {len(self.valid)} of them spread for the planner"
        text += f" (from {self.kept} kept solutions and a search of the solution set"
        if self.failures:
            kinds = ", ".join(f"{k} {n}" for k, n in sorted(self.failures.items()))
            text += f"; invalid: {kinds}; e.g. {self.example}"
        return text + ")"


def configuration_set(
    checker: EdgeChecker,
    goal: Goal,
    kept: Sequence[np.ndarray],
    rng: np.random.Generator,
    label: str | None = None,
    also: Callable[[np.ndarray], bool] | None = None,
) -> ConfigurationSet:
    """The valid configurations at the task's start or goal: a search of the target's solution
    set (:func:`synth.physics.solutions.search_solutions`, from the kept solutions, random
    seeds and null-space walks) until POOL x ``goal_samples`` valid ones are found or its
    rounds end; ``goal_samples`` of them spread by :func:`spread`. Where fewer than
    ``goal_samples`` are valid (the solutions found collide or are overloaded), a second
    search with ESCALATE times the seeds adds its distinct solutions (``label``: how the set is
    named in reasons, the goal's label by default; validity: ``checker``'s segment, and
    ``also`` when given)."""
    settings = checker.problem.planner
    want = max(1, settings.goal_samples)
    search = functools.partial(
        search_solutions,
        checker.robot,
        goal.target,
        goal.settings,
        rng,
        POOL * want,
        starts=kept,
        accept=checker.state_ok if also is None else lambda q: checker.state_ok(q) and also(q),
    )
    found = search(seeds=settings.goal_samples)
    accepted, rejected = list(found.accepted), list(found.rejected)
    if len(accepted) < want:
        more = search(seeds=ESCALATE * settings.goal_samples)
        accepted = _merge(accepted, more.accepted)
        rejected = _merge(rejected, more.rejected)
    failures: Counter[str] = Counter()
    example = ""
    for q in rejected:
        kind, why = checker.failure(q)
        failures[kind] += 1
        example = example or why
    return ConfigurationSet(
        goal.label if label is None else label,
        spread(accepted, want),
        len(accepted),
        len(accepted) + len(rejected),
        len(kept),
        dict(failures),
        example,
    )


def fixed_set(checker: EdgeChecker, label: str, q: np.ndarray) -> ConfigurationSet:
    """The set of one given configuration (a later segment starts where the last one ended)."""
    if checker.state_ok(q):
        return ConfigurationSet(label, (q,), 1, 1, 1, {}, "")
    kind, why = checker.failure(q)
    return ConfigurationSet(label, (), 0, 1, 1, {kind: 1}, why)


def spread(configurations: Sequence[np.ndarray], count: int) -> tuple[np.ndarray, ...]:
    """``count`` of the configurations, spread by farthest-point selection (Euclidean distance
    in joint space [rad | m], the planner's metric): the first, then each time the one
    farthest from those chosen (ties to the earlier). All of them when there are at most
    ``count``; the chosen keep their original order."""
    if len(configurations) <= count:
        return tuple(configurations)
    Q = np.array(configurations)
    chosen = [0]
    nearest = np.linalg.norm(Q - Q[0], axis=1)
    while len(chosen) < count:
        k = int(np.argmax(nearest))
        chosen.append(k)
        nearest = np.minimum(nearest, np.linalg.norm(Q - Q[k], axis=1))
    return tuple(Q[k] for k in sorted(chosen))


def _merge(
    first: list[np.ndarray], more: Sequence[np.ndarray], separation: float = 1e-3
) -> list[np.ndarray]:
    """first, then those of ``more`` that differ from every one kept by more than
    ``separation`` in some joint [rad | m] (as the solution search's distinctness)."""
    out = list(first)
    for q in more:
        kept = np.array(out).reshape(len(out), len(q))
        if not len(out) or np.abs(kept - q).max(axis=1).min() > separation:
            out.append(q)
    return out
