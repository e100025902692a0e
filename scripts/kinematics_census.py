"""Run the reach and kinematics stages of a built-in task over every composition and write
each composition's kinematics verdict (name, passed, reason) to a TSV, with the stage's time.

Used to compare two versions of the kinematics stage on the same task (which compositions
pass, which are lost or gained, how long the stage takes):

    python scripts/kinematics_census.py --task pick-place --out /tmp/after.tsv
    python scripts/kinematics_census.py --compare /tmp/before.tsv /tmp/after.tsv
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path


def census(task_name: str, out: Path, chunk: int) -> None:
    from synth.funnel import Candidate, Context, KinematicsStage, ReachStage
    from synth.model.composition import Enumeration
    from synth.model.library import load_library
    from synth.model.task import Task

    task = Task.built_in(task_name)
    enumeration = Enumeration(load_library(), task.min_dof, task.max_dof)
    candidates = [Candidate(c) for c in enumeration]
    context = Context()
    reached = [v.candidate for v in ReachStage().evaluate(candidates, task, context) if v.passed]
    started, cpu = time.perf_counter(), time.process_time()
    load = os.getloadavg()[0]
    verdicts = []
    for i in range(0, len(reached), chunk):
        verdicts += KinematicsStage().evaluate(reached[i : i + chunk], task, context)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    with out.open("w", newline="") as f:
        writer = csv.writer(f, delimiter="\t", lineterminator="\n")
        for v in verdicts:
            writer.writerow([v.candidate.name, int(v.passed), v.reason])
    passed = sum(v.passed for v in verdicts)
    print(
        f"{task_name}: {len(candidates)} compositions, {len(reached)} pass reach, {passed} pass "
        f"kinematics; kinematics {wall:.1f} s wall, {cpu:.1f} s CPU (one process, load "
        f"{load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end)"
    )


def _read(path: Path) -> dict[str, tuple[bool, str]]:
    with path.open() as f:
        return {row[0]: (row[1] == "1", row[2]) for row in csv.reader(f, delimiter="\t")}


def compare(before: Path, after: Path) -> None:
    old, new = _read(before), _read(after)
    lost = sorted(n for n in old if old[n][0] and not new.get(n, (False, ""))[0])
    gained = sorted(n for n in new if new[n][0] and not old.get(n, (False, ""))[0])
    passed = (sum(v[0] for v in old.values()), sum(v[0] for v in new.values()))
    print(f"before: {passed[0]} pass; after: {passed[1]}")
    print(f"lost: {len(lost)}; gained: {len(gained)}")
    for name in lost:
        print(f"  lost: {name}: {new.get(name, (False, 'missing'))[1]}")
    for name in gained:
        print(f"  gained: {name}: {old.get(name, (False, 'missing'))[1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="pick-place", help="a built-in task")
    parser.add_argument("--out", type=Path, help="the TSV to write")
    parser.add_argument("--chunk", type=int, default=1024, help="compositions per stage call")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args()
    if args.compare:
        compare(*args.compare)
    else:
        census(args.task, args.out, args.chunk)


if __name__ == "__main__":
    main()
