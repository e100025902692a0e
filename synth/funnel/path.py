"""Stage 4, path: a cubic joint-space path from start to goal within limits and torques.

The torques are certified between samples, not only at them
(:class:`synth.physics.torques.TorqueCertifier`, :func:`synth.physics.torques.check_path`).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.model.task import Task
from synth.physics.ik import distinct, seed_rng
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.solutions import SearchItem, search_solutions_many, solution_pairs

SEARCH_COUNT = 8
"""Further solutions holding the payload searched per target when every kept pair fails."""
SEARCH_PAIRS = 32
"""Most new solution pairs (closest first) tried after that search."""


def more_solutions(problem: Problem, candidate: Candidate) -> list[tuple[np.ndarray, ...]]:
    """Up to SEARCH_COUNT further solutions at every goal that hold its loads, from a search
    of each goal's solution set (random seeds and null-space walks,
    :func:`synth.physics.solutions.search_solutions`) seeded by the composition's own generator."""
    (found,) = more_solutions_many([(problem, candidate)])
    return found


def more_solutions_many(
    items: Sequence[tuple[Problem, Candidate]],
) -> list[list[tuple[np.ndarray, ...]]]:
    """:func:`more_solutions` of several candidates of one task: each goal's searches in
    lockstep (:func:`synth.physics.solutions.search_solutions_many`: the same solutions as
    one by one, each from its composition's generator), the goals in order."""
    if not items:
        return []
    rngs = [seed_rng(problem.seed, f"{c.name}:path sets") for problem, c in items]
    found: list[list[tuple[np.ndarray, ...]]] = [[] for _ in items]
    for goal in items[0][0].goals:  # the task's: the same for every candidate
        searches = search_solutions_many(
            [
                SearchItem(
                    problem.robot,
                    rng,
                    SEARCH_COUNT + len(c.solutions[goal.index]),
                    c.solutions[goal.index],
                    functools.partial(problem.holds_at, goal.index),
                )
                for (problem, c), rng in zip(items, rngs, strict=True)
            ],
            goal.target,
            goal.settings,
            seeds=2 * SEARCH_COUNT,
            rounds=1,
        )
        for sets, (_, c), search in zip(found, items, searches, strict=True):
            kept = list(c.solutions[goal.index])
            sets.append(tuple(q for q in search.accepted if distinct(kept, q)))
    return found


def _peak_if_holds(problem: Problem, path: JointPath) -> tuple[float | None, str | None]:
    """(the peak torque ratio of a one-segment path whose limits and torques hold, None when
    it fails; the whole check's reason, None when it did not run). A path whose coarse
    samples already exceed a limit is not checked further (:meth:`Problem.fails_at_coarse`):
    where it fails is only reported for the first pair, by its whole check."""
    if problem.fails_at_coarse(path):
        return None, None
    ok, reason, peak = problem.check_path(path)
    return (peak if ok else None), reason


SEQUENCE_CHECKS = 256
"""Most segment checks of the layered search through a goal sequence, per try (kept solutions,
then with the searched ones)."""


@dataclass
class _Layers:
    """The layered search of a goal sequence: one solution per goal such that every segment's
    cubic path holds limits and torques (depth first, the closest next solution first, each
    segment check and each dead end remembered)."""

    problem: Problem
    checks: dict[tuple[int, bytes, bytes], tuple[bool, str, float]] = field(default_factory=dict)
    dead: set[tuple[int, bytes]] = field(default_factory=set)
    first: dict[int, str] = field(default_factory=dict)  # the first failure of each segment
    budget: int = 0

    def check(self, k: int, a: np.ndarray, b: np.ndarray) -> tuple[bool, str, float]:
        key = (k, a.tobytes(), b.tobytes())
        if key not in self.checks:
            self.budget -= 1
            self.checks[key] = self.problem.check_path(JointPath.cubic(a, b), segment=k)
            if not self.checks[key][0]:
                self.first.setdefault(k, self.checks[key][1])
        return self.checks[key]

    def through(self, sets: Sequence[Sequence[np.ndarray]]) -> list[np.ndarray] | None:
        """One solution per goal, or None (no chain found within the budget)."""
        self.budget = SEQUENCE_CHECKS
        self.dead = set()  # the sets may have grown since the last try
        for a, b in solution_pairs(tuple(sets[0]), tuple(sets[1])):
            if self.budget <= 0:
                return None
            if self.check(0, a, b)[0]:
                rest = self._from(1, b, sets)
                if rest is not None:
                    return [a, *rest]
        return None

    def _from(self, k: int, q: np.ndarray, sets: Sequence[Sequence[np.ndarray]]) -> list | None:
        if k == len(sets) - 1:
            return [q]
        if (k, q.tobytes()) in self.dead:
            return None
        for b in sorted(sets[k + 1], key=lambda b: float(np.max(np.abs(b - q)))):
            if self.budget <= 0:
                return None
            if self.check(k, q, b)[0]:
                rest = self._from(k + 1, b, sets)
                if rest is not None:
                    return [q, *rest]
        if self.budget > 0:
            self.dead.add((k, q.tobytes()))
        return None

    def peak(self, chosen: list[np.ndarray]) -> float:
        return max(
            self.checks[(k, a.tobytes(), b.tobytes())][2]
            for k, (a, b) in enumerate(itertools.pairwise(chosen))
        )


@dataclass(frozen=True)
class _Failed:
    """A candidate whose kept solution pairs all fail: the pairs, closest first, and the first
    one's reason from its whole check (None when it failed at its coarse samples)."""

    pairs: list[tuple[np.ndarray, np.ndarray]]
    first_reason: str | None


class PathStage(Stage):
    """Tries solution pairs, closest first, until one cubic path holds limits and torques;
    when every pair of the kept solutions fails, searches more solutions of both targets and
    tries the new pairs (the searches of a chunk's candidates in lockstep)."""

    name = "path"
    title = "obstacle-free path"
    chunk = 64
    imports = ("synth.physics.kernels",)  # the batched FK's compiled walk

    def evaluate(
        self, candidates: Sequence[Candidate], task: Task, context: Context
    ) -> list[Verdict]:
        # Without the modules' weight only wrenches at the TCP load the joints: no masses.
        masses = task.module_gravity
        problems = [context.problem(c.composition, task, masses=masses) for c in candidates]
        verdicts: dict[int, Verdict] = {}
        failed: dict[int, _Failed] = {}
        for i, (problem, c) in enumerate(zip(problems, candidates, strict=True)):
            if problem.segments > 1:
                verdicts[i] = self._sequence(problem, c)
                continue
            outcome = self._kept(problem, c)
            if isinstance(outcome, Verdict):
                verdicts[i] = outcome
            else:
                failed[i] = outcome
        found = more_solutions_many([(problems[i], candidates[i]) for i in failed])
        for (i, outcome), (new_start, new_goal) in zip(failed.items(), found, strict=True):
            verdicts[i] = self._searched(problems[i], candidates[i], outcome, new_start, new_goal)
        return [verdicts[i] for i in range(len(candidates))]

    @staticmethod
    def _kept(problem: Problem, candidate: Candidate) -> Verdict | _Failed:
        """The first pair of kept solutions whose path holds, or what the search needs."""
        pairs = solution_pairs(candidate.q_start, candidate.q_goal)
        first_reason: str | None = None  # the first pair's, from its whole check
        for k, (q_s, q_g) in enumerate(pairs):
            path = JointPath.cubic(q_s, q_g)
            peak, reason = _peak_if_holds(problem, path)
            if k == 0:
                first_reason = reason
            if peak is not None:
                return Verdict(
                    True, "", candidate.but(path=path, data={"path_peak_ratio": round(peak, 6)})
                )
        return _Failed(pairs, first_reason)

    @staticmethod
    def _searched(
        problem: Problem,
        candidate: Candidate,
        failed: _Failed,
        new_start: tuple[np.ndarray, ...],
        new_goal: tuple[np.ndarray, ...],
    ) -> Verdict:
        """The verdict from the closest new pairs of the searched solutions."""
        pairs = failed.pairs
        starts, goals = candidate.q_start + new_start, candidate.q_goal + new_goal
        tried = set((a.tobytes(), b.tobytes()) for a, b in pairs)
        extra = [
            (a, b)
            for a, b in solution_pairs(starts, goals)
            if (a.tobytes(), b.tobytes()) not in tried
        ][:SEARCH_PAIRS]
        for q_s, q_g in extra:
            path = JointPath.cubic(q_s, q_g)
            peak, _ = _peak_if_holds(problem, path)
            if peak is not None:
                data = {
                    "path_peak_ratio": round(peak, 6),
                    "path_searched": [len(new_start), len(new_goal)],
                }
                return Verdict(
                    True, "", candidate.but(q_start=starts, q_goal=goals, path=path, data=data)
                )
        first_reason = failed.first_reason
        if first_reason is None:  # every pair failed; the first at its coarse samples
            first_reason = problem.check_path(JointPath.cubic(*pairs[0]))[1] if pairs else ""
        tried_text = (
            "the only solution pair"
            if len(pairs) == 1
            else f"the closest of {len(pairs)} solution pairs; every pair fails"
        )
        searched = (
            f"; the closest {len(extra)} new pairs of {len(new_start)} start and "
            f"{len(new_goal)} goal solutions found by a search, holding the payload, fail too"
        )
        return Verdict(False, f"path: {first_reason} ({tried_text}{searched})", candidate)

    @staticmethod
    def _sequence(problem: Problem, candidate: Candidate) -> Verdict:
        """Through a goal sequence: the layered search over the kept solutions, then over the
        kept and searched ones; one path with a break at every goal."""
        layers = _Layers(problem)
        chosen = layers.through(candidate.solutions)
        data: dict[str, object] = {}
        sets = candidate.solutions
        if chosen is None:
            found = more_solutions(problem, candidate)
            sets = tuple(tuple(k) + tuple(f) for k, f in zip(sets, found, strict=True))
            chosen = layers.through(sets)
            data["path_searched"] = [len(f) for f in found]
        if chosen is not None:
            data["path_peak_ratio"] = round(layers.peak(chosen), 6)
            path = JointPath(np.array(chosen))
            return Verdict(True, "", candidate.with_solutions(sets, path=path, data=data))
        k = max(layers.first) if layers.first else 0
        where = problem.segment_label(k)
        reason = layers.first.get(k, "no segment checked")
        searched = data.get("path_searched")
        return Verdict(
            False,
            f"path: {where}: {reason} (no solution per goal whose consecutive cubic paths all "
            f"hold, after {len(layers.checks)} segment checks over the kept solutions and "
            f"{sum(searched) if isinstance(searched, list) else 0} more found by a search)",
            candidate,
        )
