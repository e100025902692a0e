"""Start and goal sets for the sampling planners: the kept IK solutions and more.

The kinematics stage keeps a few IK solutions per target (8 by default) and the static stage
keeps those that hold the payload; at an obstacle they may all collide, or be cut off from each
other by a joint limit, while other solutions of the same target are free. So each target's
set is searched further, from the kept solutions, until :data:`POOL` times ``goal_samples``
valid ones (within limits, collision-free, holding the payload) are found or the search's
rounds end, and all of them go to the planner, in the order of farthest-point selection in
joint space: the first valid configurations a search finds cluster (around its seeds, often
on one side of an obstacle), the spread order covers the branches and the self-motion
manifold the search reached first (a narrow passage may be reachable from a few of them
only, so the planner gets the whole pool, not a spread subset). The set remembers how many
configurations were tried and why the others failed, for the composition's reason.
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.targets import IKSettings, Target
from synth.physics.chain import ChainBatch
from synth.physics.holding import null_walks
from synth.physics.ik import solve_batch, verify
from synth.physics.problem import Goal
from synth.physics.solutions import Distinct, chain_of, search_solutions
from synth.planning.edges import EdgeChecker

POOL = 4
"""The search looks for up to POOL times ``goal_samples`` valid configurations to choose from."""
ESCALATE = 4
"""Where fewer than ``goal_samples`` are valid, a second search with ESCALATE times the seeds."""


@dataclass(frozen=True)
class WalkBudget:
    """The walks towards rare valid configurations (where the searches found too few).

    Attributes:
        rounds: Walk rounds.
        elite: Configurations walked from in each round: the least violating ones
            (:meth:`~synth.planning.edges.EdgeChecker.violation`) that differ from each other
            by more than ``spread`` in some joint.
        walks: Walks per elite configuration and round.
        step: Range of a walk's length, its largest joint move [rad | m], log-uniform.
        spread: Elite configurations differ by more than this in some joint [rad | m].
    """

    rounds: int = 6
    elite: int = 8
    walks: int = 8
    step: tuple[float, float] = (0.01, 0.8)
    spread: float = 0.3


WALKS = WalkBudget()


@dataclass(frozen=True)
class ConfigurationSet:
    """The valid configurations of one target and what became of the others.

    Attributes:
        label: ``start`` or ``goal``.
        valid: The valid configurations handed to the planner (nq,), spread over ``pool``.
        pool: How many valid configurations the search found (``valid`` is chosen from them).
        tried: Distinct verified IK solutions looked at (the kept ones among them).
        kept: How many solutions the earlier stages kept (the search starts from them).
        walks: IK starts of the walks from the least violating configurations (0 when the
            searches found enough valid ones).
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
    walks: int = 0

    def describe(self) -> str:
        """E.g. '140 of 300 goal configurations valid, 128 of them spread for the planner (from
        8 kept solutions and a search of the solution set; invalid: link hits O2 90; e.g. ...)'."""
        text = f"{self.pool} of {self.tried} {self.label} configurations valid"
        if len(self.valid) < self.pool:
            text += f", {len(self.valid)} of them spread for the planner"
        text += f" (from {self.kept} kept solutions and a search of the solution set"
        if self.walks:
            text += f", {self.walks} walks from the least violating"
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
    rounds end; all of them, in :func:`spread`'s order. Where fewer than
    ``goal_samples`` are valid (the solutions found collide or are overloaded), a second
    search with ESCALATE times the seeds adds its distinct solutions, and where still too few
    are, :func:`walk_to_valid` walks from the least violating ones (``label``: how the set is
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
    walks = 0
    if len(accepted) < want and goal.target.rotation is None and checker.robot.nq > 3:
        found_v, found_r, walks = walk_to_valid(
            checker,
            goal.target,
            goal.settings,
            accepted + rejected,
            rng,
            want - len(accepted),
            WALKS,
        )
        if also is not None:  # the next segment's load too
            found_r += [q for q in found_v if not also(q)]
            found_v = [q for q in found_v if also(q)]
        accepted, rejected = accepted + found_v, rejected + found_r
    failures: Counter[str] = Counter()
    example = ""
    for q in rejected:
        if example:
            failures[checker.failure_kind(q)] += 1
            continue
        kind, example = checker.failure(q)
        failures[kind] += 1
    return ConfigurationSet(
        goal.label if label is None else label,
        spread(accepted, POOL * want),
        len(accepted),
        len(accepted) + len(rejected),
        len(kept),
        dict(failures),
        example,
        walks,
    )


def walk_to_valid(
    checker: EdgeChecker,
    target: Target,
    settings: IKSettings,
    known: Sequence[np.ndarray],
    rng: np.random.Generator,
    want: int,
    budget: WalkBudget = WALKS,
) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    """Walks along the self-motion manifold from the configurations closest to valid.

    Where valid configurations are rare (most of the solution set collides or is overloaded),
    random seeds rarely land on them, but the invalid solutions nearest to valid (a link
    grazing an obstacle, a joint 2 % over its limit) lie beside them. So, as the static
    stage's load-aware search (:mod:`synth.physics.holding`), each round takes the
    ``budget.elite`` least violating solutions found so far
    (:meth:`~synth.planning.edges.EdgeChecker.violation`: penetration depth and overload),
    0.3 rad apart so that several branches stay in the search, walks each ``budget.walks``
    random steps along the null space of its TCP Jacobian (log-uniform lengths: large steps
    explore, small ones refine) and projects the steps back onto the target with the batched
    IK; each projection that Pinocchio's FK confirms and that differs from every one seen is
    one more configuration of the set. Stops once ``want`` valid ones are found.

    Args:
        checker: State validity (and its violation) of the robot.
        target: A position target (base frame).
        settings: IK settings.
        known: Distinct solutions found so far (valid and invalid), (nq,) each.
        rng: The generator of every walk.
        want: Valid configurations wanted.
        budget: Rounds, elites, walks, step lengths.

    Returns:
        (new valid configurations, new invalid ones, IK starts run).
    """
    robot = checker.robot
    chain = chain_of(robot)
    pool = [(checker.violation(q), q) for q in known]
    seen = Distinct(robot.nq, 1e-3)  # the known and new ones, as the solution search's
    for q in known:
        seen.put(q)
    valid: list[np.ndarray] = []
    invalid: list[np.ndarray] = []
    starts = 0
    for _ in range(budget.rounds):
        elites = _elite(pool, budget.elite, budget.spread)
        if not elites:
            break
        origins = np.repeat(np.array(elites), budget.walks, axis=0).T  # (nq, M)
        batch = ChainBatch.stack([chain], origins.shape[1])
        moved = null_walks(batch, origins, [rng] * origins.shape[1], budget.step)
        q, _, ok = solve_batch(batch, target.position, moved, settings)
        starts += origins.shape[1]
        for m in np.flatnonzero(ok):
            qm = q[:, m].copy()
            if seen.seen(qm) or not verify(robot, target, qm, settings)[0]:
                continue
            seen.put(qm)
            score = checker.violation(qm)
            pool.append((score, qm))
            (valid if score == 0.0 else invalid).append(qm)
        if len(valid) >= want:
            break
    return valid, invalid, starts


def _elite(pool: list[tuple[float, np.ndarray]], count: int, separation: float) -> list[np.ndarray]:
    """The ``count`` least violating configurations of a pool (finite violation) that differ
    from each other by more than ``separation`` in some joint (sorts the pool, stably)."""
    pool.sort(key=lambda e: e[0])
    chosen: list[np.ndarray] = []
    for score, q in pool:
        if not np.isfinite(score):
            break
        if all(np.max(np.abs(q - c)) > separation for c in chosen):
            chosen.append(q)
            if len(chosen) == count:
                break
    return chosen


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
    if not more:
        return out
    kept = Distinct(len(more[0]), separation)
    for q in out:
        kept.put(q)
    out.extend(more[k] for k in kept.add_rows(np.array(more)))
    return out
