"""Stage 4, path: a cubic joint-space path from start to goal within limits and torques.

The torques are certified between samples, not only at them
(:class:`synth.physics.torques.TorqueCertifier`, :func:`synth.physics.torques.check_path`).
"""

from __future__ import annotations

import numpy as np

from synth.funnel.stage import Candidate, Context, PerCandidateStage, Verdict
from synth.model.task import Task
from synth.physics.ik import distinct, seed_rng
from synth.physics.path import JointPath
from synth.physics.robot import Robot
from synth.physics.solutions import search_solutions, solution_pairs
from synth.physics.torques import check_path, holds_payload

SEARCH_COUNT = 8
"""Further solutions holding the payload searched per target when every kept pair fails."""
SEARCH_PAIRS = 32
"""Most new solution pairs (closest first) tried after that search."""


def more_solutions(
    robot: Robot, task: Task, candidate: Candidate
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Up to SEARCH_COUNT further solutions at the start and at the goal that hold the payload,
    from a search of each target's solution set (random seeds and null-space walks,
    :func:`synth.physics.solutions.search_solutions`) seeded by the composition's own generator."""
    rng = seed_rng(task.seed, f"{candidate.name}:path sets")
    found = []
    for waypoint, kept in ((task.start, candidate.q_start), (task.goal, candidate.q_goal)):
        search = search_solutions(
            robot,
            task.target(waypoint),
            task.ik_settings(waypoint),
            rng,
            SEARCH_COUNT + len(kept),
            starts=kept,
            accept=lambda q: holds_payload(robot, task, q),
            seeds=2 * SEARCH_COUNT,
            rounds=1,
        )
        found.append(tuple(q for q in search.accepted if distinct(list(kept), q)))
    return found[0], found[1]


class PathStage(PerCandidateStage):
    """Tries solution pairs, closest first, until one cubic path holds limits and torques;
    when every pair of the kept solutions fails, searches more solutions of both targets and
    tries the new pairs."""

    name = "path"
    title = "obstacle-free path"

    def evaluate_one(self, candidate: Candidate, task: Task, context: Context) -> Verdict:
        robot = context.robot(candidate.composition)
        pairs = solution_pairs(candidate.q_start, candidate.q_goal)
        first_reason = ""
        for q_s, q_g in pairs:
            path = JointPath.cubic(q_s, q_g)
            ok, reason, peak = check_path(robot, task, path, task.dt)
            if ok:
                return Verdict(
                    True, "", candidate.but(path=path, data={"path_peak_ratio": round(peak, 6)})
                )
            first_reason = first_reason or reason
        new_start, new_goal = more_solutions(robot, task, candidate)
        starts, goals = candidate.q_start + new_start, candidate.q_goal + new_goal
        tried = set((a.tobytes(), b.tobytes()) for a, b in pairs)
        extra = [
            (a, b)
            for a, b in solution_pairs(starts, goals)
            if (a.tobytes(), b.tobytes()) not in tried
        ][:SEARCH_PAIRS]
        for q_s, q_g in extra:
            path = JointPath.cubic(q_s, q_g)
            ok, _, peak = check_path(robot, task, path, task.dt)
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
