"""Per-stage CPU time of the funnel in one process, on every block or a sample of blocks.

The stages run block by block as the executor runs them (blocks of ``BLOCK_SIZE`` consecutive
compositions for the batched stages, the stages' own chunks for the others), in this process,
and each stage's CPU time (``time.process_time``) is summed: on a shared machine that is
steadier than wall time. The verdicts (stage, passed, reason) go to a JSON file, so that two
versions of synth can be compared on the same sample::

    python scripts/bench_stages.py task.toml --out /tmp/after.json --stride 4
    python scripts/bench_stages.py task.toml --out /tmp/after.json --profile /tmp/prof.txt
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from synth.funnel.executor import BLOCK_SIZE
from synth.funnel.stage import Candidate, Context, Verdict
from synth.funnel.synthesis import funnel_stages
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.task import Task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", type=Path, help="task file (TOML)")
    parser.add_argument("--out", type=Path, help="write the verdicts and times here (JSON)")
    parser.add_argument("--stride", type=int, default=1, help="every stride-th block")
    parser.add_argument("--offset", type=int, default=0, help="the first block")
    parser.add_argument("--planner", default="proposed", help="the obstacle planner setting")
    parser.add_argument("--stages", type=int, default=5, help="run the first N stages")
    parser.add_argument("--profile", type=Path, help="write a pyinstrument profile here")
    args = parser.parse_args()
    task = Task.load(args.task)
    task = replace(task, planner=replace(task.planner, method=args.planner))
    enumeration = Enumeration(load_library(None), task.min_dof, task.max_dof)
    stages = funnel_stages(task)[: args.stages]
    context = Context()
    seconds, entered = [0.0] * len(stages), [0] * len(stages)
    verdicts: dict[int, tuple[str, str, bool, str]] = {}
    profiler = None
    if args.profile:
        from pyinstrument import Profiler

        profiler = Profiler()
        profiler.start()
    blocks = -(-len(enumeration) // BLOCK_SIZE)
    for block in range(args.offset, blocks, args.stride):
        first = block * BLOCK_SIZE + 1
        last = min(len(enumeration), first + BLOCK_SIZE - 1)
        candidates = [Candidate(c) for c in enumeration.run(first, last)]
        for s, stage in enumerate(stages):
            if not candidates:
                break
            entered[s] += len(candidates)
            chunk = len(candidates) if stage.batched else stage.chunk
            out: list[Verdict] = []
            start = time.process_time()
            for i in range(0, len(candidates), chunk):
                out += stage.evaluate(candidates[i : i + chunk], task, context)
            seconds[s] += time.process_time() - start
            for v in out:
                if not v.passed:
                    index = v.candidate.composition.index
                    verdicts[index] = (v.candidate.name, stage.name, False, v.reason)
            context.forget([v.candidate.name for v in out if not v.passed])
            candidates = [v.candidate for v in out if v.passed]
        for c in candidates:
            verdicts[c.composition.index] = (c.name, stages[-1].name, True, "")
    if profiler is not None and args.profile:
        profiler.stop()
        args.profile.write_text(profiler.output_text(unicode=False, color=False))
    print(f"{'stage':12s} {'in':>7s} {'cpu [s]':>8s} {'per s':>8s}")
    for s, stage in enumerate(stages):
        rate = entered[s] / seconds[s] if seconds[s] > 0 else float("inf")
        print(f"{stage.name:12s} {entered[s]:7d} {seconds[s]:8.2f} {rate:8.0f}")
    print(f"{'total':12s} {'':7s} {sum(seconds):8.2f}")
    if args.out:
        data = {"seconds": seconds, "entered": entered, "verdicts": verdicts}
        args.out.write_text(json.dumps(data), encoding="utf-8")


if __name__ == "__main__":
    main()
