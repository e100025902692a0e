"""Best-K search against the exhaustive funnel: time, compositions decided, same answer.

For each DOF limit (the paper's task at 6 DOF and, with ``[dof] max = 7``, at 7 DOF), the
exhaustive funnel runs once; then ``synthesize(..., best=K)`` for K in (1, 10) and the
objectives price and module count. Each best-K answer is checked against the top K of the
exhaustive run's ranking by the same objective (names in order). The planner is ``proposed``.
Prints a Markdown table; ``--json FILE`` also writes the rows.

    python scripts/bench_best.py --dofs 6 7 --workers 2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from synth.funnel.synthesis import synthesize
from synth.io.ranking_store import rank_store
from synth.io.results import Record, RecordStore
from synth.model.costs import TERMS, Objective
from synth.model.library import load_library
from synth.model.task import Task

OBJECTIVES = {"price": Objective.by("price"), "modules": Objective.by("modules")}


def paper_task(max_dof: int) -> Task:
    task = Task.default()
    return replace(task, max_dof=max_dof, planner=replace(task.planner, method="proposed"))


def bench(max_dof: int, ks: list[int], workers: int, scratch: Path) -> list[dict[str, Any]]:
    """The rows of one DOF limit: the exhaustive run, then every (objective, K)."""
    task, library = paper_task(max_dof), load_library()
    load = os.getloadavg()[0]
    started = time.perf_counter()
    full = synthesize(task, library, workers=workers, out=scratch / f"full{max_dof}")
    full_seconds = time.perf_counter() - started
    print(
        f"{max_dof} DOF: exhaustive {full.total} compositions, {len(full.survivors)} survivors, "
        f"{full_seconds:.1f} s (load {load:.1f})",
        file=sys.stderr,
    )
    rows = []
    for label, objective in OBJECTIVES.items():
        expected = [r.name for r in full.ranked(objective)]
        for k in ks:
            load = os.getloadavg()[0]
            started = time.perf_counter()
            result = synthesize(
                replace(task, objective=objective),
                library,
                workers=workers,
                out=scratch / f"best{max_dof}_{label}_{k}",
                best=k,
            )
            seconds = time.perf_counter() - started
            found = [r.name for r in result.ranked(objective, k)]
            assert result.search is not None
            rows.append(
                {
                    "max_dof": max_dof,
                    "total": full.total,
                    "objective": label,
                    "k": k,
                    "best_seconds": round(seconds, 2),
                    "decided": result.search.decided,
                    "needed": result.search.needed,
                    "proven": result.search.proven,
                    "exhaustive_seconds": round(full_seconds, 2),
                    "time_ratio": round(seconds / full_seconds, 4),
                    "best": found[0] if found else None,
                    "equal": found == expected[:k],
                    "load": round(load, 1),
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr)
    return rows


def bench_rank_store(n: int, scratch: Path) -> dict[str, float]:
    """Rank n synthetic survivors from a record store: read the terms table and sort, for
    the top 20 (what ``synth rank`` shows) and for all (``summary.json``); wall and CPU time
    (the CPU time of this process does not grow with the machine's load)."""
    rng = np.random.default_rng(0)
    store = RecordStore(scratch / "synthetic.sqlite")
    names = list(TERMS)
    for first in range(1, n + 1, 10_000):
        batch = []
        for k in range(first, min(n, first + 9_999) + 1):
            terms = dict(zip(names, rng.uniform(0, 10, len(names)).round(3).tolist(), strict=True))
            terms["price"] = float(rng.integers(15_000, 30_000) // 50 * 50)
            data = {"terms": terms, "path_waypoints": rng.uniform(-3, 3, (2, 6)).tolist()}
            batch.append(Record(k, f"c{k}", 6, "obstacles", True, "", data))
        store.write(batch)
    store.close()
    out: dict[str, float] = {"survivors": n}
    for label, limit in (("top20", 20), ("all", None)):
        wall, cpu = time.perf_counter(), time.process_time()
        ranked = rank_store(
            scratch / "synthetic.sqlite", Objective.by("price", "path_length"), limit
        )
        out[f"{label}_wall_seconds"] = round(time.perf_counter() - wall, 3)
        out[f"{label}_cpu_seconds"] = round(time.process_time() - cpu, 3)
        assert len(ranked) == (limit or n)
    return out


def table(rows: list[dict[str, Any]]) -> str:
    header = (
        "| DOF | N | objective | K | best-K [s] | decided | needed | exhaustive [s] | "
        "time ratio | best found | equal to exhaustive |"
    )
    lines = [header, "|" + "---|" * 11]
    for r in rows:
        lines.append(
            f"| {r['max_dof']} | {r['total']} | {r['objective']} | {r['k']} | "
            f"{r['best_seconds']:.2f} | {r['decided']} | {r['needed']} | "
            f"{r['exhaustive_seconds']:.1f} | {r['time_ratio']:.3f} | {r['best']} | "
            f"{'yes' if r['equal'] else 'NO'} |"
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dofs", type=int, nargs="*", default=[6, 7])
    parser.add_argument("--k", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument(
        "--rank-store", type=int, default=0, help="Also rank N synthetic survivors from a store."
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_best_") as scratch:
        if args.rank_store:
            print(json.dumps(bench_rank_store(args.rank_store, Path(scratch))))
        rows = [r for d in args.dofs for r in bench(d, args.k, args.workers, Path(scratch))]
    if rows:
        print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    return 0 if all(r["equal"] and r["proven"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
