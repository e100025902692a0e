"""Reach and kinematics stages in one process on a kit's task and on the paper's, in blocks of
1024 as the executor hands them out: compositions per second (wall and CPU), and the ratio of
the two in the same process (the ratio holds under a shared machine's load)."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import synth.model.task as task_module
from synth.funnel.kinematics import KinematicsStage
from synth.funnel.reach import ReachStage
from synth.funnel.stage import Candidate, Context
from synth.model.composition import Enumeration
from synth.model.library import load_library, shipped_libraries_root
from synth.model.task import Task

BLOCK = 1024


def measure(task: Task, library_path: str | None, blocks: int) -> tuple[int, float, float, int]:
    """(compositions, wall [s], CPU [s], passed) of reach + kinematics on ``blocks`` blocks."""
    library = load_library(library_path)
    enumeration = Enumeration(library, task.min_dof, task.max_dof)
    rng = np.random.default_rng(0)
    firsts = rng.choice(np.arange(1, len(enumeration) + 1, BLOCK), size=blocks, replace=False)
    reach, kinematics = ReachStage(), KinematicsStage()
    total = passed = 0
    wall, cpu = time.perf_counter(), time.process_time()
    for first in sorted(int(f) for f in firsts):
        last = min(first + BLOCK - 1, len(enumeration))
        candidates = [Candidate(enumeration.at(k)) for k in range(first, last + 1)]
        context = Context()
        kept = [v.candidate for v in reach.evaluate(candidates, task, context) if v.passed]
        passed += sum(v.passed for v in kinematics.evaluate(kept, task, context))
        total += len(candidates)
    return total, time.perf_counter() - wall, time.process_time() - cpu, passed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--blocks", type=int, default=4, help="blocks of 1024 per task")
    args = parser.parse_args()
    kit_task = Task.load(Path(task_module.__file__).parent / "data" / "improv_task.toml")
    runs = {
        "improv": (kit_task, str(shipped_libraries_root() / "improv")),
        "paper": (Task.default(), None),
    }
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("task     compositions   wall [s]   CPU [s]   per s (wall)   per s (CPU)   passed")
    for name, (task, path) in runs.items():
        n, wall, cpu, passed = measure(task, path, args.blocks)
        print(
            f"{name:<8} {n:>12} {wall:>10.2f} {cpu:>9.2f} {n / wall:>14.0f} {n / cpu:>13.0f}"
            f" {passed:>8}"
        )


if __name__ == "__main__":
    main()
