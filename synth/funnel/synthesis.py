"""synthesize(): the funnel over every composition, its result, and the results folder."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from synth._version import __version__
from synth.funnel import KinematicsStage, PathStage, ReachStage, Stage, StaticStage
from synth.funnel.executor import (
    BLOCK_SIZE,
    Executor,
    InProcessExecutor,
    Portable,
    ProcessExecutor,
    Scheduler,
    block_count,
    default_workers,
)
from synth.funnel.obstacles import ObstaclesStage
from synth.io.folder import ResultsFolder, atomic_write, library_hash, sha256_bytes, task_hash
from synth.io.report import paper_reference, planner_tally
from synth.io.results import (
    DATABASE,
    FORMAT,
    SUMMARY,
    SURVIVORS,
    Record,
    RecordStore,
    StageSummary,
    to_json,
)
from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.costs import Objective, Ranked, rank
from synth.model.library import ModuleLibrary, load_library
from synth.model.limits import check_resources
from synth.model.task import Task
from synth.physics.path import JointPath
from synth.planning.ompl import load_ompl

if TYPE_CHECKING:
    from synth.funnel.best import SearchReport

Progress = Callable[[str, int, int], None]
"""progress(stage name, compositions done, compositions entering the stage)."""


def funnel_stages(task: Task) -> list[Stage]:
    """The stages for a task, cheapest first; the obstacle planners as the task asks."""
    stages: list[Stage] = [ReachStage(), KinematicsStage(), StaticStage(), PathStage()]
    method = task.planner.method
    if method == "proposed":
        stages.append(ObstaclesStage("proposed"))
    if method in ("cascade", "both"):
        if set(task.planner.cascade) - {"proposed"}:
            load_ompl()  # one clear line when OMPL is missing, before any work
        stages.append(ObstaclesStage("cascade"))
    if method == "rrt":
        stages.append(ObstaclesStage("rrt"))
    if method == "both":
        stages.append(ObstaclesStage("rrt", baseline=True))
    return stages


@dataclass(frozen=True)
class SynthesisResult:
    """The outcome of a synthesis run.

    Attributes:
        task: The task.
        library: The module library.
        total: N, the number of compositions (eq. 2).
        stages: One summary per stage that finished, in order.
        records: Every composition's record that a finished stage decided, by index.
        workers: Worker processes used.
        interrupted: True when the run stopped early (Ctrl-C); finished work is kept.
        out: The results folder, when one was written.
        search: What a best-K search (``best=K``) decided, or None for the whole funnel.
    """

    task: Task
    library: ModuleLibrary
    total: int
    stages: tuple[StageSummary, ...]
    records: dict[int, Record]
    workers: int
    interrupted: bool = False
    out: Path | None = None
    search: SearchReport | None = None

    @property
    def survivors(self) -> tuple[Record, ...]:
        """Records of the compositions that passed every filtering stage, by index."""
        return tuple(r for _, r in sorted(self.records.items()) if r.passed)

    @property
    def survivor_names(self) -> list[str]:
        return [r.name for r in self.survivors]

    def ranked(self, objective: Objective | None = None, limit: int | None = None) -> list[Ranked]:
        """The survivors best first by ``objective`` (the task's when None), ties by index."""
        return rank(
            ((r.index, r.name, r.data.get("terms", {})) for r in self.survivors),
            objective or self.task.objective,
            limit,
        )

    def record(self, name: str) -> Record:
        """The record of a composition by name."""
        for r in self.records.values():
            if r.name == name:
                return r
        raise KeyError(name)

    def summary(self) -> dict[str, Any]:
        """The content of ``summary.json``."""
        return {
            "format": FORMAT,
            "synth": __version__,
            "task": task_dict(self.task),
            "library": {
                "name": self.library.name,
                "path": str(self.library.path),
                "modules": list(self.library.modules),
                "currency": self.library.currency,
            },
            "total": self.total,
            "stages": [
                {
                    "name": s.name,
                    "remaining": s.remaining,
                    "seconds": round(s.seconds, 4),
                    "stage_seconds": round(s.stage_seconds, 4),
                    "entered": s.entered,
                }
                for s in self.stages
            ],
            "planners": planner_tally(self.records.values()),
            "survivors": self.survivor_names,
            "objective": self.task.objective.as_dict(),
            "ranking": [r.as_dict() for r in self.ranked()],
            "search": self.search.as_dict() if self.search else None,
            "workers": self.workers,
            "cores": os.cpu_count(),
            "interrupted": self.interrupted,
            "paper": paper_reference() if self.task.is_default() and not self.search else None,
        }


def task_dict(task: Task) -> dict[str, Any]:
    """The task as JSON-ready data (its fields, world frame)."""
    data = to_json(asdict(task))
    assert isinstance(data, dict)
    return data


def synthesize(
    task: Task | None = None,
    library: ModuleLibrary | None = None,
    *,
    workers: int | None = None,
    out: Path | str | None = None,
    progress: Progress | None = None,
    stages: Sequence[Stage] | None = None,
    block_size: int = BLOCK_SIZE,
    best: int | None = None,
) -> SynthesisResult:
    """Run every composition of ``library`` through the funnel for ``task``.

    Args:
        task: The task (the seed paper's when None).
        library: The module library (the shipped ``paper`` library when None).
        workers: Local worker processes (all cores when None; 1 runs in this process).
        out: A folder to write the results to (created; existing results are replaced).
        progress: Called as blocks finish: progress(stage, done, entering).
        stages: The stages to run (``funnel_stages(task)`` when None).
        block_size: Compositions per block of work.
        best: Find the ``best`` compositions by the task's objective, provably, deciding
            compositions in ascending order of its module terms (:mod:`synth.funnel.best`), instead
            of deciding every composition.

    Returns:
        The result; on Ctrl-C, the result of the stages that finished, marked interrupted.
    """
    task = task or Task.default()
    library = library or load_library()
    stages = list(stages) if stages is not None else funnel_stages(task)
    total = Enumeration(library, task.min_dof, task.max_dof).size  # len() overflows
    check_resources(task, library, total)
    workers = max(1, min(workers or default_workers(), block_count(total, block_size)))
    guard = ResultsFolder(out).open() if out is not None else None
    folder = guard.path if guard is not None else None
    try:
        if best is not None:
            from synth.funnel.best import synthesize_best

            return synthesize_best(
                task, library, stages, workers, folder, best, block_size, progress
            )
        return _run_funnel(task, library, stages, total, workers, block_size, folder, progress)
    finally:
        if guard is not None:
            guard.release()


def _run_funnel(
    task: Task,
    library: ModuleLibrary,
    stages: list[Stage],
    total: int,
    workers: int,
    block_size: int,
    folder: Path | None,
    progress: Progress | None,
) -> SynthesisResult:
    blocks = block_count(total, block_size)
    store = _open_store(folder, task, library) if folder else None
    records: dict[int, Record] = {}
    summaries: list[StageSummary] = []
    interrupted = False
    executor: Executor = (
        InProcessExecutor(task, library, stages, block_size)
        if workers == 1
        else ProcessExecutor(task, library, stages, workers, block_size)
    )
    pool: list[Portable] = []  # the candidates alive after the last filtering stage
    entered: list[Portable] = []  # the candidates that entered it
    holders: dict[int, int] = {}  # which worker evaluated a candidate last
    try:
        cumulative, before = 0.0, 0.0
        for position, stage in enumerate(stages):
            source = entered if stage.baseline else pool
            count = total if position == 0 else len(source)
            scheduler = Scheduler(
                stage, position, source, holders, blocks, block_size, executor.workers
            )
            if progress:
                progress(stage.name, 0, count)
            started = time.perf_counter()
            done, passed = 0, []
            for w, outcome in executor.run(position, scheduler):
                done += outcome.entered
                if stage.baseline:
                    changed = [_with_baseline(records[r.index], r) for r in outcome.records]
                else:
                    changed = outcome.records
                    for p in outcome.passed:
                        holders[p.index] = w
                    passed.extend(outcome.passed)
                for r in changed:
                    records[r.index] = r
                if store:
                    store.write(changed)
                if progress:
                    progress(stage.name, done, count)
            seconds = time.perf_counter() - started
            if stage.baseline:  # beside the stage before it: the funnel up to there, plus its own
                remaining = sum(
                    bool(records[p.index].data.get(stage.name, {}).get("passed")) for p in source
                )
                at = before + seconds
            else:
                entered, pool = source, sorted(passed, key=lambda p: p.index)
                remaining = len(pool)
                before, cumulative = cumulative, cumulative + seconds
                at = cumulative
            summaries.append(StageSummary(stage.name, remaining, at, seconds, count))
    except KeyboardInterrupt:
        interrupted = True
    except BaseException:
        executor.close()
        if store:
            store.close()
        raise
    executor.close()
    result = SynthesisResult(
        task, library, total, tuple(summaries), records, workers, interrupted, folder
    )
    return finish_results(result, folder, store)


def finish_results(
    result: SynthesisResult, folder: Path | None, store: RecordStore | None
) -> SynthesisResult:
    """Write the results folder of a finished (or interrupted) run and close its store."""
    if folder and store:
        try:
            write_results(result, folder, store)
        finally:
            store.close()
    return result


def _with_baseline(record: Record, verdict: Record) -> Record:
    """A funnel record with a baseline stage's verdict added under data[stage]."""
    entry = {
        "passed": verdict.passed,
        "reason": verdict.reason,
        **verdict.data.get(verdict.stage, {}),
    }
    return Record(
        record.index,
        record.name,
        record.dof,
        record.stage,
        record.passed,
        record.reason,
        {**record.data, verdict.stage: entry},
    )


def _open_store(folder: Path, task: Task, library: ModuleLibrary) -> RecordStore:
    """A new store in a folder that ResultsFolder has checked, locked and cleaned."""
    store = RecordStore(folder / DATABASE)
    data = task_dict(task)
    store.write_meta(
        {
            "synth": __version__,
            "format": FORMAT,
            "task": data,
            "task_sha256": task_hash(data),
            "library_path": str(library.path),
            "library_modules": list(library.modules),
            "library_sha256": library_hash(m.path for m in library),
        }
    )
    return store


def survivor_document(record: Record, task: Task) -> dict[str, Any]:
    """The JSON of a survivor: IK solutions and the paths sampled at the task's dt."""
    data = dict(record.data)
    document: dict[str, Any] = {
        "name": record.name,
        "index": record.index,
        "dof": record.dof,
        "frame": "base",
        "T_world_base": task.T_world_base.tolist(),
    }
    waypoints = data.pop("path_waypoints", None)
    if waypoints is not None:
        path = JointPath(np.asarray(waypoints, dtype=float))
        times, Q = path.sample(task.dt)
        document["q_start"] = path.waypoints[0].tolist()
        document["q_goal"] = path.waypoints[-1].tolist()
        document["path"] = {
            "dt": task.dt,
            "waypoints": path.waypoints.tolist(),
            "times": times.tolist(),
            "q": Q.tolist(),
        }
    document["ik_solutions"] = {"start": data.pop("q_start", []), "goal": data.pop("q_goal", [])}
    document.update(to_json(data))
    return document


def write_results(result: SynthesisResult, folder: Path, store: RecordStore) -> None:
    """Write the survivors' URDF and JSON files, then ``summary.json`` last.

    The sha256 of each file goes into the store before the file is renamed into place, so
    ``synth check`` can tell a file synth wrote from one changed afterwards.
    """
    survivors = folder / SURVIVORS
    survivors.mkdir(exist_ok=True)
    enumeration = Enumeration(result.library, result.task.min_dof, result.task.max_dof)
    files: dict[str, str] = {}
    pending: list[tuple[Path, str]] = []
    for record in result.survivors:
        composition = enumeration.at(record.index)
        document = survivor_document(record, result.task)
        pending.append((survivors / f"{record.name}.urdf", assemble_urdf(composition)))
        pending.append((survivors / f"{record.name}.json", json.dumps(document, indent=1)))
    pending.append((folder / SUMMARY, json.dumps(result.summary(), indent=2)))
    for path, text in pending:
        files[path.relative_to(folder).as_posix()] = sha256_bytes(text.encode("utf-8"))
    store.write_files(files)
    for path, text in pending:
        atomic_write(path, text)
