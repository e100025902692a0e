"""Benchmark the seed paper's task (its Table II): per-stage times, rates, and baselines.

Runs the built-in task over every composition with all cores, then again in one process
(the parallel speed-up), and prints the Table II analogue beside the paper's times
(MATLAB, i7-4712 2.3 GHz), compositions per second per stage, the core count, the
obstacles stage's cascade (its wall time, each planner's seconds summed over compositions,
and the seconds spent on compositions no planner solves), and the proposed planner against
TS-RRT on the same compositions in the same run.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

from synth.funnel.executor import default_workers
from synth.funnel.synthesis import SynthesisResult, synthesize
from synth.io.report import (
    PAPER_TABLE_II,
    planner_comparison,
    planner_table,
    planner_tally,
    table_ii,
)
from synth.model.library import load_library
from synth.model.task import Task


def rates(result: SynthesisResult) -> str:
    lines = ["stage            entered    stage [s]   compositions/s"]
    for s in result.stages:
        rate = s.entered / s.stage_seconds if s.stage_seconds > 0 else float("inf")
        lines.append(f"{s.name:<15} {s.entered:>8} {s.stage_seconds:>12.2f} {rate:>16.0f}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument(
        "--serial", action="store_true", help="also run up to the obstacle-free path in one process"
    )
    parser.add_argument("--planner", default="both", choices=["proposed", "rrt", "cascade", "both"])
    args = parser.parse_args()
    task = Task.default()
    task = replace(task, planner=replace(task.planner, method=args.planner))
    library = load_library()
    workers = args.workers or default_workers()
    print(f"machine: {os.cpu_count()} cores; workers: {workers}")
    started = time.perf_counter()
    result = synthesize(task, library, workers=workers)
    wall = time.perf_counter() - started
    tally = planner_tally(result.planner_records())
    print(table_ii(result.stages, result.total, paper=True, planners=tally))
    print()
    print(rates(result))
    if tally:
        print()
        print(planner_table(tally))
    comparison = planner_comparison(result)
    if comparison:
        print()
        print(comparison)
    paths = {s.name: s for s in result.stages}
    print()
    if "path" in paths:
        funnel = paths["path"].seconds
        print(
            f"funnel to the obstacle-free path: {funnel:.2f} s wall "
            f"({result.total / funnel:.0f} compositions/s; the paper: 809 s, "
            f"{809 / funnel:.0f}x)"
        )
    if "obstacles" in paths:
        what = "cascade" if tally else "proposed planner"
        print(
            f"obstacle stage, {what}: {paths['obstacles'].stage_seconds:.2f} s wall "
            f"(the paper's proposed planner: {983 - 809} s); the run to its end: "
            f"{paths['obstacles'].seconds:.2f} s wall"
        )
    if tally:
        unsolved = sum(t["unsolved_seconds"] for t in tally["planners"].values())
        spent = sum(t["seconds"] for t in tally["planners"].values())
        print(
            f"cascade: {spent:.2f} s in the planners (summed over compositions and workers), "
            f"{unsolved:.2f} s of it on the {paths['obstacles'].entered - tally['cascade']} "
            "compositions no planner solves"
        )
    if "obstacles:rrt" in paths:
        rrt = paths["obstacles:rrt"].stage_seconds
        print(
            f"obstacle stage, TS-RRT: {rrt:.2f} s (the paper: {8584 - 809} s); TS-RRT / "
            f"proposed: {rrt / paths['obstacles'].stage_seconds:.1f}x (the paper: "
            f"{(8584 - 809) / (983 - 809):.1f}x)"
        )
    print(f"whole run: {wall:.2f} s wall")
    if args.serial:
        serial_task = replace(task, planner=replace(task.planner, method="proposed"))
        stages = [s for s in ("reach", "kinematics", "static", "path")]
        one = synthesize(serial_task, library, workers=1)
        at = {s.name: s.seconds for s in one.stages}
        print(
            f"one process, to the obstacle-free path: {at['path']:.2f} s; parallel speed-up "
            f"{at['path'] / paths['path'].seconds:.2f}x on {workers} workers "
            f"(stages {', '.join(stages)})"
        )
    assert [n for n, *_ in PAPER_TABLE_II][:4] == ["reach", "kinematics", "static", "path"]


if __name__ == "__main__":
    main()
