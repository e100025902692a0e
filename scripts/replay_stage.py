"""Replay one stage of the paper's task on exactly the candidates a run gave it.

``capture`` runs the funnel (local workers, as ``synth run``) up to a stage and stops when
that stage starts, so the run's store keeps the candidates that entered it (its pending rows;
a finished stage's are deleted). ``replay`` then evaluates them in this process, cut into
the units the runner cuts them into, each unit as a worker handles it, and sums the stage's
CPU time (``time.process_time``); the outcome of every candidate (passed, reason, and a
hash of the bytes of the candidate it forwards, its wall times left out) goes to a JSON
file, so that two versions of synth can be compared on the same candidates::

    python scripts/replay_stage.py capture /tmp/in7 --dof 7 --stage path
    python scripts/replay_stage.py replay /tmp/in7 --stage path --out /tmp/after.json
    python scripts/replay_stage.py compare /tmp/before.json /tmp/after.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

from synth.funnel.executor import BLOCK_SIZE, Worker
from synth.funnel.runner import _pending_units
from synth.funnel.synthesis import DATABASE, funnel_stages, synthesize
from synth.io.journal import RunStore
from synth.model.library import load_library
from synth.model.task import Planner, Task


def paper_task(dof: int, planner: str) -> Task:
    """The paper's task up to ``dof`` joints with the given obstacle planner."""
    task = Task.default()
    return replace(task, max_dof=dof, planner=replace(task.planner, method=cast(Planner, planner)))


def capture(args: argparse.Namespace) -> None:
    task = paper_task(args.dof, args.planner)
    stages = funnel_stages(task)
    names = [s.name for s in stages]
    stages = stages[: names.index(args.stage) + 1]

    def progress(stage: str, done: int, entering: int) -> None:
        if stage == args.stage:
            raise KeyboardInterrupt

    result = synthesize(
        task,
        load_library(),
        workers=args.workers,
        out=args.folder,
        stages=stages,
        progress=progress,
    )
    print(json.dumps([(s.name, s.entered, round(s.stage_seconds, 2)) for s in result.stages]))


def replay(args: argparse.Namespace) -> dict[str, Any]:
    task = paper_task(args.dof, args.planner)
    stages = funnel_stages(task)
    position = [s.name for s in stages].index(args.stage)
    store = RunStore(args.folder / DATABASE)
    units = list(_pending_units(store, stages[position], position, BLOCK_SIZE))
    units = units[args.offset :: args.stride]
    worker = Worker(task, load_library(), stages)
    outcomes: dict[int, Any] = {}
    profiler = None
    if args.profile:
        from pyinstrument import Profiler

        profiler = Profiler(interval=0.0005)
    seconds = 0.0
    for unit in units:
        if profiler:
            profiler.start()
        started = time.process_time()
        outcome = worker.handle(unit)
        seconds += time.process_time() - started
        if profiler:
            profiler.stop()
        for record in outcome.records:
            outcomes[record.index] = [record.passed, record.reason]
        for p in outcome.passed:
            digest = hashlib.sha256(replace(p, data=_untimed(p.data)).encode()).hexdigest()
            outcomes[p.index] = [True, "", digest]
    entered = sum(len(u.candidates) for u in units)
    print(f"{args.stage}: {len(units)} units, {entered} candidates, {seconds:.2f} s CPU")
    if profiler:
        Path(args.profile).write_text(profiler.output_text(unicode=False, show_all=False))
    result = {"seconds": seconds, "entered": entered, "outcomes": outcomes}
    if args.out:
        args.out.write_text(json.dumps(result))
    return result


def _untimed(value: Any) -> Any:
    """A candidate's data without its wall times (every ``seconds`` entry, e.g. the
    obstacles stage's per planner): what two runs of the same code give bit for bit."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def compare(args: argparse.Namespace) -> None:
    a, b = (json.loads(Path(p).read_text()) for p in (args.before, args.after))
    keys = set(a["outcomes"]) | set(b["outcomes"])
    differ = [k for k in sorted(keys, key=int) if a["outcomes"].get(k) != b["outcomes"].get(k)]
    for k in differ[:20]:
        print(k, a["outcomes"].get(k), b["outcomes"].get(k))
    ratio = a["seconds"] / b["seconds"] if b["seconds"] else float("nan")
    print(
        f"{len(keys)} candidates, {len(differ)} differ; CPU {a['seconds']:.2f} s -> "
        f"{b['seconds']:.2f} s ({ratio:.2f}x)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("capture", "replay"):
        p = sub.add_parser(name)
        p.add_argument("folder", type=Path, help="the run's folder")
        p.add_argument("--dof", type=int, default=6)
        p.add_argument("--planner", default="proposed")
        p.add_argument("--stage", default="path")
    sub.choices["capture"].add_argument("--workers", type=int, default=2)
    r = sub.choices["replay"]
    r.add_argument("--out", type=Path, help="write the outcomes and the CPU time here (JSON)")
    r.add_argument("--stride", type=int, default=1, help="every stride-th unit")
    r.add_argument("--offset", type=int, default=0, help="the first unit")
    r.add_argument("--profile", type=Path, help="write a pyinstrument profile here")
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = parser.parse_args()
    {"capture": capture, "replay": replay, "compare": compare}[args.command](args)


if __name__ == "__main__":
    main()
