"""Stage 4, path: a cubic joint-space path from start to goal within limits and torques.

The torques are certified between samples, not only at them
(:class:`synth.physics.torques.TorqueCertifier`, :func:`synth.physics.torques.check_path`).
"""

from __future__ import annotations

import functools

import numpy as np

from synth.funnel.stage import Candidate, Context, PerCandidateStage, Verdict
from synth.model.task import Task
from synth.physics.ik import distinct, seed_rng
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.solutions import search_solutions, solution_pairs

SEARCH_COUNT = 8
"""Further solutions holding the payload searched per target when every kept pair fails."""
SEARCH_PAIRS = 32
"""Most new solution pairs (closest first) tried after that search."""


def more_solutions(problem: Problem, candidate: Candidate) -> list[tuple[np.ndarray, ...]]:
    """Up to SEARCH_COUNT further solutions at every goal that hold its loads, from a search
    of each goal's solution set (random seeds and null-space walks,
    :func:`synth.physics.solutions.search_solutions`) seeded by the composition's own generator."""
    rng = seed_rng(problem.seed, f"{candidate.name}:path sets")
    found = []
    for goal, kept in zip(problem.goals, candidate.solutions, strict=True):
        search = search_solutions(
            problem.robot,
            goal.target,
            goal.settings,
            rng,
            SEARCH_COUNT + len(kept),
            starts=kept,
            accept=functools.partial(problem.holds_at, goal.index),
            seeds=2 * SEARCH_COUNT,
            rounds=1,
        )
        found.append(tuple(q for q in search.accepted if distinct(list(kept), q)))
    return found


class PathStage(PerCandidateStage):
    """Tries solution pairs, closest first, until one cubic path holds limits and torques;
    when every pair of the kept solutions fails, searches more solutions of both targets and
    tries the new pairs."""

    name = "path"
    title = "obstacle-free path"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        problem = context.problem(candidate.composition, task)
        pairs = solution_pairs(candidate.q_start, candidate.q_goal)
        first_reason = ""
        for q_s, q_g in pairs:
            path = JointPath.cubic(q_s, q_g)
            ok, reason, peak = problem.check_path(path)
            if ok:
                return Verdict(
                    True, "", candidate.but(path=path, data={"path_peak_ratio": round(peak, 6)})
                )
            first_reason = first_reason or reason
        new_start, new_goal = more_solutions(problem, candidate)
        starts, goals = candidate.q_start + new_start, candidate.q_goal + new_goal
        tried = set((a.tobytes(), b.tobytes()) for a, b in pairs)
        extra = [
            (a, b)
            for a, b in solution_pairs(starts, goals)
            if (a.tobytes(), b.tobytes()) not in tried
        ][:SEARCH_PAIRS]
        for q_s, q_g in extra:
            path = JointPath.cubic(q_s, q_g)
            ok, _, peak = problem.check_path(path)
            if ok:
                data = {
                    "path_peak_ratio": round(peak, 6),
                    "path_searched": [len(new_start), len(new_goal)],
                }
                return Verdict(
                    True, "", candidate.but(q_start=starts, q_goal=goals, path=path, data=data)
                )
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
