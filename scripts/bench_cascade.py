"""CPU time of the obstacles stage's cascade in one process, on a sample of a run's candidates.

Reads a results folder of ``synth run`` (the candidates that entered the obstacles stage, as
they entered it), takes every ``--stride``-th of them from ``--offset``, and runs the cascade
on each in this process. Prints the CPU time (``time.process_time``: steadier than wall time
on a shared machine) of the whole stage, of the proposed planner, of the start and goal set
searches and of RRTConnect's planning (the rest is the fine re-check and the records), split
between the compositions the cascade solves and those it does not, and writes the verdicts
(with each planner's evaluations and set sizes) to a JSON file so that two versions can be
compared on the same sample (``path``: a hash of the final path's waypoints)::

    python scripts/bench_cascade.py results/ --stride 10 --out /tmp/after.json
    python scripts/bench_cascade.py results/ --stride 10 --profile /tmp/prof.txt
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from synth.funnel import obstacles
from synth.funnel.obstacles import ObstaclesStage
from synth.funnel.stage import Candidate, Context
from synth.io.results import Record, read_records
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.task import Task
from synth.physics.path import JointPath
from synth.physics.problem import Problem
from synth.physics.solutions import solution_pairs
from synth.physics.torques import check_path

STEP_KEYS = ("planner", "ok", "evaluations", "planning_evaluations", "rounds", "starts", "goals")
"""What the verdicts file keeps of each planner's step (to compare two versions' work)."""


def entered(enumeration: Enumeration, context: Context, task: Task, record: Record) -> Candidate:
    """The candidate as it entered the obstacles stage. A rejection's record keeps the path
    stage's path; a survivor's keeps its final path, so its obstacle-free path is found again
    as the path stage finds it: the first solution pair, closest first, whose cubic holds
    the torques (the model is built here, outside the timing)."""
    d = record.data
    q_start = tuple(np.asarray(q, dtype=float) for q in d["q_start"])
    q_goal = tuple(np.asarray(q, dtype=float) for q in d["q_goal"])
    composition = enumeration.at(record.index)
    robot = context.robot(composition)
    path = JointPath(np.asarray(d["path_waypoints"], dtype=float))
    if record.passed:
        path = next(
            cubic
            for cubic in (JointPath.cubic(a, b) for a, b in solution_pairs(q_start, q_goal))
            if check_path(robot, Problem.of(robot, task).load, cubic, task.dt)[0]
        )
    return Candidate(composition, q_start, q_goal, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="results folder of 'synth run'")
    parser.add_argument("--stride", type=int, default=10)
    parser.add_argument("--offset", type=int, default=0)
    parser.add_argument("--out", type=Path, help="write the verdicts and times here (JSON)")
    parser.add_argument("--profile", type=Path, help="write a pyinstrument profile here")
    args = parser.parse_args()
    task = Task.default()
    enumeration = Enumeration(load_library(), task.min_dof, task.max_dof)
    records = sorted(read_records(args.results, stage="obstacles"), key=lambda r: r.index)
    sample = records[args.offset :: args.stride]
    spent: dict[str, float] = defaultdict(float)  # CPU seconds by part, of this process

    def timed(part: str, function: Any) -> Any:
        def run(*a: Any, **k: Any) -> Any:
            t = time.process_time()
            try:
                return function(*a, **k)
            finally:
                spent[part] += time.process_time() - t

        return run

    obstacles.configuration_set = timed("sets", obstacles.configuration_set)
    ObstaclesStage._paper = timed("proposed", ObstaclesStage._paper)  # type: ignore[method-assign]
    obstacles.plan_between = timed("rrtconnect planning", obstacles.plan_between)
    profiler = None
    if args.profile:
        from pyinstrument import Profiler

        profiler = Profiler()
        profiler.start()
    context = Context()
    cpu: dict[str, float] = defaultdict(float)
    out = {}
    for record in sample:
        candidate = entered(enumeration, context, task, record)
        before, t = dict(spent), time.process_time()
        verdict = ObstaclesStage("cascade").evaluate([candidate], task, context)[0]
        total = time.process_time() - t
        outcome = "solved" if verdict.passed else "unsolved"
        cpu[f"all, {outcome}"] += total
        for part, seconds in spent.items():
            cpu[f"{part}, {outcome}"] += seconds - before.get(part, 0.0)
        sets = spent["sets"] - before.get("sets", 0.0)
        entry = verdict.candidate.data["obstacles"]
        out[record.name] = {
            "passed": verdict.passed,
            "solved_by": entry["solved_by"],
            "cpu": round(total, 4),
            "sets_cpu": round(sets, 4),
            "reason": verdict.reason,
            "path": hashlib.sha256(repr(entry.get("waypoints")).encode()).hexdigest()[:16],
            "steps": [{k: s.get(k) for k in STEP_KEYS} for s in entry["steps"]],
        }
        by = out[record.name]["solved_by"]
        print(f"{record.name}: {outcome} by {by} {total:.2f} s", flush=True)
    if profiler is not None:
        profiler.stop()
        args.profile.write_text(profiler.output_text(unicode=False, color=False))
    solved = sum(v["passed"] for v in out.values())
    print(f"{len(out)} candidates (every {args.stride}th from {args.offset}), {solved} solved")
    for key in sorted(cpu):
        print(f"  {key}: {cpu[key]:.2f} s")
    if args.out:
        args.out.write_text(json.dumps({"cpu": cpu, "verdicts": out}, indent=1))


if __name__ == "__main__":
    main()
