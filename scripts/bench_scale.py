"""Benchmark the funnel's scale: the paper's task at max DOF 6, 7 and 8, time and memory.

Each DOF runs in a fresh process (so its peak memory is its own) with the task's planner set
to ``--planner`` (default ``proposed``, the issue's setting) and writes a results folder, as
``synth run`` does. Printed per stage: compositions in, compositions/s, seconds; per run:
wall time, peak resident memory of the parent (``ru_maxrss``), of the largest worker, and of
the whole process tree (proportional set sizes, sampled every 0.2 s, so pages shared by
forked workers are counted once), the core count and the executor.

8 DOF (671,844 compositions) runs on a seeded sample of the first stage's blocks by default
(``--sample 8=0.25``: a quarter of the blocks; every block is a fixed run of 1024 consecutive
indices, so the sampled compositions are decided exactly as in the whole run); any DOF can be
sampled (``--sample 7=0.1``) or run whole (``--sample 8=1``). ``--time-limit`` stops any run
after that many seconds (the stages that finished are reported, the run marked interrupted).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

PAGE = os.sysconf("SC_PAGE_SIZE")


def _tree(root: int) -> list[int]:
    """The pids of ``root`` and its descendants (from /proc)."""
    parents: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii") as f:
                stat = f.read()
        except OSError:
            continue
        ppid = int(stat[stat.rfind(")") + 2 :].split()[1])
        parents.setdefault(ppid, []).append(int(entry))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo.extend(parents.get(pid, []))
    return out


def _pss(pid: int) -> int:
    """Proportional set size of a process [B] (0 when it is gone)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup", encoding="ascii") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


class TreeMemory:
    """Samples the summed PSS of this process and its descendants in a thread."""

    def __init__(self, interval: float = 0.2):
        self.interval = interval
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> TreeMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, sum(_pss(p) for p in _tree(os.getpid())))
            self._stop.wait(self.interval)


def sample_blocks(task: Any, library: Any, fraction: float, seed: int) -> list[int]:
    """A seeded sample of the first stage's blocks (block b: indices b * B + 1 to (b + 1) * B)."""
    import numpy as np

    from synth.funnel.executor import BLOCK_SIZE, block_count
    from synth.model.composition import Enumeration

    blocks = block_count(Enumeration(library, task.min_dof, task.max_dof).size, BLOCK_SIZE)
    chosen = np.random.default_rng(seed).choice(blocks, round(fraction * blocks), replace=False)
    return sorted(int(b) for b in chosen)


def run_one(args: argparse.Namespace) -> dict[str, Any]:
    """One DOF in this process; the measurements as JSON-ready data."""
    from synth.funnel.executor import default_workers
    from synth.funnel.synthesis import synthesize
    from synth.model.library import load_library
    from synth.model.task import Task

    dof = args.one
    task = Task.default()
    task = replace(task, max_dof=dof, planner=replace(task.planner, method=args.planner))
    library = load_library()
    workers = args.workers or default_workers()
    deadline = time.perf_counter() + args.time_limit if args.time_limit else None

    def progress(stage: str, done: int, entering: int) -> None:
        if deadline is not None and time.perf_counter() > deadline:
            raise KeyboardInterrupt

    options: dict[str, Any] = {}
    sample = dict(args.sample).get(dof, 1.0)
    if sample < 1.0:
        options["blocks"] = sample_blocks(task, library, sample, args.seed)
    out = Path(tempfile.mkdtemp(prefix=f"bench_scale_{dof}_"))
    started = time.perf_counter()
    with TreeMemory() as memory:
        result = synthesize(task, library, workers=workers, out=out, progress=progress, **options)
    wall = time.perf_counter() - started
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    return {
        "dof": dof,
        "total": result.total,
        "sample": sample,
        "decided": result.stages[0].entered if result.stages else 0,
        "stages": [
            {"name": s.name, "entered": s.entered, "seconds": s.stage_seconds}
            for s in result.stages
        ],
        "survivors": result.stages[-1].remaining if result.stages else 0,
        "wall": wall,
        "interrupted": result.interrupted,
        "rss_parent": own,
        "rss_worker": children,
        "pss_tree": memory.peak,
        "workers": result.workers,
        "executor": getattr(result, "executor", "local processes" if workers > 1 else "in-process"),
        "cores": os.cpu_count(),
        "out": str(out),
    }


def table(run: dict[str, Any]) -> str:
    sampled = f", sample {run['sample']:.0%} of blocks" if run["sample"] < 1 else ""
    lines = [
        f"DOF {run['dof']}: N = {run['total']}{sampled}, {run['decided']} decided, "
        f"{run['survivors']} survivors, {run['wall']:.1f} s wall"
        + (" (stopped by --time-limit)" if run["interrupted"] else ""),
        f"  {'stage':<14} {'in':>8} {'compositions/s':>15} {'seconds':>9}",
    ]
    for s in run["stages"]:
        rate = s["entered"] / s["seconds"] if s["seconds"] > 0 else float("inf")
        lines.append(f"  {s['name']:<14} {s['entered']:>8} {rate:>15.0f} {s['seconds']:>9.2f}")
    lines.append(
        f"  peak RSS: parent {run['rss_parent'] / 2**20:.0f} MB, largest worker "
        f"{run['rss_worker'] / 2**20:.0f} MB; process tree (PSS) {run['pss_tree'] / 2**20:.0f} MB"
    )
    lines.append(
        f"  {run['cores']} cores, executor: {run['executor']}, {run['workers']} worker(s); "
        f"results in {run['out']}"
    )
    return "\n".join(lines)


def _dof_fraction(text: str) -> tuple[int, float]:
    dof, _, fraction = text.partition("=")
    try:
        pair = int(dof), float(fraction)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give DOF=FRACTION, e.g. 8=0.25") from None
    if not 0 < pair[1] <= 1:
        raise argparse.ArgumentTypeError(f"{text!r}: the fraction must be in (0, 1]")
    return pair


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dof", type=int, nargs="+", default=[6, 7, 8], help="max DOF values")
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument(
        "--planner", default="proposed", choices=["proposed", "rrt", "cascade", "both"]
    )
    parser.add_argument(
        "--sample",
        type=_dof_fraction,
        nargs="*",
        default=[(8, 0.25)],
        help="DOF=FRACTION: the fraction of blocks run at that DOF (default 8=0.25)",
    )
    parser.add_argument("--seed", type=int, default=8, help="seed of the block sample")
    parser.add_argument("--time-limit", type=float, default=None, help="seconds per run")
    parser.add_argument("--json", type=Path, default=None, help="also write the runs here")
    parser.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args)))
        return
    runs = []
    for dof in args.dof:
        command = [sys.executable, __file__, "--one", str(dof), "--planner", args.planner]
        command += ["--sample", *(f"{d}={f}" for d, f in args.sample), "--seed", str(args.seed)]
        if args.workers:
            command += ["--workers", str(args.workers)]
        if args.time_limit:
            command += ["--time-limit", str(args.time_limit)]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            raise SystemExit(f"DOF {dof}: the run failed (exit code {done.returncode})")
        run = json.loads(done.stdout.strip().splitlines()[-1])
        runs.append(run)
        print(table(run), flush=True)
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
