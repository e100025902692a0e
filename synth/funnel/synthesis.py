"""synthesize(): the funnel over every composition, its result, and the results folder."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from synth._version import __version__
from synth.exceptions import ResultsError, WorkerError
from synth.funnel import KinematicsStage, PathStage, ReachStage, Stage, StaticStage
from synth.funnel.executor import (
    BLOCK_SIZE,
    Executor,
    InProcessExecutor,
    ProcessExecutor,
    block_count,
    default_workers,
)
from synth.funnel.obstacles import ObstaclesStage
from synth.funnel.runner import run_stages, summaries
from synth.io.folder import ResultsFolder, atomic_write, library_hash, sha256_bytes, task_hash
from synth.io.journal import RunStore
from synth.io.record_view import StoredRecords, lazy_or_filtered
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
        records: Every composition's record that a finished stage decided, by index: read
            lazily from the run's store (:class:`~synth.io.record_view.StoredRecords`), or, for
            a best-K search, the decided ones in memory.
        workers: Units evaluated at once (worker processes, or a cluster's threads).
        interrupted: True when the run stopped early (Ctrl-C); finished work is kept.
        out: The results folder, when one was written.
        search: What a best-K search (``best=K``) decided, or None for the whole funnel.
        executor: Where the units ran: ``in-process``, ``local processes`` or ``dask``.
    """

    task: Task
    library: ModuleLibrary
    total: int
    stages: tuple[StageSummary, ...]
    records: Mapping[int, Record]
    workers: int
    interrupted: bool = False
    out: Path | None = None
    search: SearchReport | None = None
    executor: str = "in-process"

    @property
    def survivors(self) -> Sequence[Record]:
        """Records of the compositions that passed every filtering stage, by index (read on
        demand from the store)."""
        if isinstance(self.records, StoredRecords):
            return self.records.survivors()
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
        if isinstance(self.records, StoredRecords):
            found = self.records.named(name)
            if found is None:
                raise KeyError(name)
            return found
        for r in self.records.values():
            if r.name == name:
                return r
        raise KeyError(name)

    def planner_records(self) -> Iterator[Record]:
        """The records of the compositions the obstacles stages decided."""
        return lazy_or_filtered(self.records, "obstacles")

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
            "planners": planner_tally(self.planner_records()),
            "survivors": self.survivor_names,
            "objective": self.task.objective.as_dict(),
            "ranking": [r.as_dict() for r in self.ranked()],
            "search": self.search.as_dict() if self.search else None,
            "workers": self.workers,
            "executor": self.executor,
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
    resume: bool = False,
    scheduler: str | None = None,
    dask_local: int | None = None,
    blocks: Sequence[int] | None = None,
) -> SynthesisResult:
    """Run every composition of ``library`` through the funnel for ``task``.

    Records go to the run's store as the stages decide them (a temporary one without
    ``out``); the result reads them from there.

    Args:
        task: The task (the seed paper's when None).
        library: The module library (the shipped ``paper`` library when None).
        workers: Local worker processes (all cores when None; 1 runs in this process).
        out: A folder to write the results to (created; existing results are replaced).
        progress: Called as units finish: progress(stage, done, entering).
        stages: The stages to run (``funnel_stages(task)`` when None).
        block_size: Compositions per block of work (a resumed run keeps its own).
        best: Find the ``best`` compositions by the task's objective, provably, deciding
            compositions in ascending order of its module terms (:mod:`synth.funnel.best`),
            instead of deciding every composition.
        resume: Continue the interrupted run in ``out`` (the same task and library, checked
            by their content hashes): decided compositions are kept, the rest decided.
        scheduler: The address of a Dask scheduler to run the units on (``tcp://HOST:8786``;
            the ``dask`` extra).
        dask_local: Start a Dask ``LocalCluster`` of this many worker processes instead.
        blocks: Decide only these blocks of the enumeration (block b holds the indices
            ``b * block_size + 1`` to ``(b + 1) * block_size``), e.g. a seeded sample.

    Returns:
        The result; on Ctrl-C, the result of the stages that finished, marked interrupted.
    """
    task = task or Task.default()
    library = library or load_library()
    stages = list(stages) if stages is not None else funnel_stages(task)
    total = Enumeration(library, task.min_dof, task.max_dof).size  # len() overflows
    check_resources(task, library, total)
    if resume and out is None:
        raise ResultsError("--resume: give the results folder of the run to continue")
    if resume and best is not None:
        raise ResultsError("--resume continues a run of the whole funnel; --best is not resumable")
    meta = _meta(task, library, stages, block_size, blocks, best)
    if resume:  # checked before any worker starts or any file changes
        meta["plan"] = _resumable(Path(str(out)), meta)
    block_size, chosen = meta["plan"]["block_size"], meta["plan"]["blocks"]
    workers = max(1, min(workers or default_workers(), block_count(total, block_size)))
    executor = _executor(task, library, stages, workers, block_size, scheduler, dask_local)
    try:
        guard = ResultsFolder(out).open(keep_store=resume) if out is not None else None
    except BaseException:
        executor.close(wait=False)
        raise
    try:
        if guard is not None:
            folder: Path | None = guard.path
            store_folder, keep = guard.path, None
        else:
            folder, temporary = None, tempfile.TemporaryDirectory(prefix="synth-")
            store_folder, keep = Path(temporary.name), temporary
        store = RunStore(store_folder / DATABASE)
        if not resume:
            store.write_meta(meta)
        if best is not None:
            from synth.funnel.best import synthesize_best

            return synthesize_best(
                task, library, stages, executor, folder, store, best, block_size, progress
            )
        everything = list(range(block_count(total, block_size))) if chosen is None else chosen
        return _run_funnel(
            task, library, stages, total, executor, store, everything, block_size, progress, keep
        )
    finally:
        if guard is not None:
            guard.release()


def _run_funnel(
    task: Task,
    library: ModuleLibrary,
    stages: list[Stage],
    total: int,
    executor: Executor,
    store: RunStore,
    blocks: list[int],
    block_size: int,
    progress: Progress | None,
    keep: object,
) -> SynthesisResult:
    """Every stage over the store, then the result (read from the store) and its folder."""
    folder = None if keep is not None else store.path.parent
    interrupted = False
    try:
        run_stages(
            store,
            stages,
            executor,
            total=total,
            blocks=blocks,
            block_size=block_size,
            progress=progress,
        )
    except KeyboardInterrupt:
        interrupted = True
        executor.close(wait=False)
    except WorkerError as e:
        executor.close(wait=False)
        store.close()
        where = f"; continue with: synth run --resume {folder}" if folder else ""
        raise WorkerError(f"{e}{where}") from e
    except BaseException:
        executor.close(wait=False)
        store.close()
        raise
    executor.close()
    result = SynthesisResult(
        task,
        library,
        total,
        tuple(summaries(store, stages)),
        StoredRecords(store.path.parent, keep),
        executor.workers,
        interrupted,
        folder,
        executor=executor.kind,
    )
    return finish_results(result, folder, store)


def _executor(
    task: Task,
    library: ModuleLibrary,
    stages: Sequence[Stage],
    workers: int,
    block_size: int,
    scheduler: str | None,
    dask_local: int | None,
) -> Executor:
    """Where the units run: a Dask cluster when asked, else local processes or this one."""
    if scheduler is not None or dask_local is not None:
        from synth.funnel.cluster import DaskExecutor

        return DaskExecutor(
            task, library, stages, block_size, address=scheduler, local_workers=dask_local
        )
    if workers == 1:
        return InProcessExecutor(task, library, stages, block_size)
    return ProcessExecutor(task, library, stages, workers, block_size)


def finish_results(
    result: SynthesisResult, folder: Path | None, store: RecordStore | None
) -> SynthesisResult:
    """Write the results folder of a finished (or interrupted) run and close its store."""
    if store is None:
        return result
    try:
        if folder:
            write_results(result, folder, store)
    finally:
        if isinstance(result.records, StoredRecords):
            result.records.close()  # reopened on demand; the writer's close checkpoints
        store.close()
    return result


def _meta(
    task: Task,
    library: ModuleLibrary,
    stages: Sequence[Stage],
    block_size: int,
    blocks: Sequence[int] | None,
    best: int | None,
) -> dict[str, Any]:
    """The run facts for the store's ``meta`` table: versions, task, library, hashes, and
    the plan (block size, blocks, stages, best-K) that a resumed run must keep."""
    data = task_dict(task)
    return {
        "synth": __version__,
        "format": FORMAT,
        "task": data,
        "task_sha256": task_hash(data),
        "library_path": str(library.path),
        "library_modules": list(library.modules),
        "library_sha256": library_hash(m.path for m in library),
        "plan": {
            "block_size": block_size,
            "blocks": None if blocks is None else sorted({int(b) for b in blocks}),
            "stages": [s.name for s in stages],
            "best": best,
        },
    }


def content_hash(task_data: Any) -> str:
    """The sha256 of a task's content: its JSON form without the file it was read from."""
    if not isinstance(task_data, dict):
        return "none"
    return task_hash({k: v for k, v in task_data.items() if k != "source"})


def _resumable(folder: Path, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The plan of the run in ``folder``, checked to be made for this task, library and
    stages; one ResultsError line otherwise."""
    from synth.io.folder import MARKER
    from synth.io.results import read_meta

    if not (folder / MARKER).is_file() or not (folder / DATABASE).is_file():
        raise ResultsError(
            f"{folder}: nothing to resume (no results folder of synth with a {DATABASE}); "
            "start the run without --resume"
        )
    stored = read_meta(folder)
    plan = stored.get("plan")
    if not isinstance(plan, dict) or plan.get("best") is not None:
        raise ResultsError(f"{folder}: not a resumable run (a --best search or an older synth)")
    task = stored.get("task")
    theirs, ours = content_hash(task), content_hash(meta["task"])
    if theirs != ours:
        name = task.get("name") if isinstance(task, dict) else None
        raise ResultsError(
            f"{folder}: made for another task ({name!r}, content sha256 {theirs[:12]}...; "
            f"this task's is {ours[:12]}...): give the same task and --planner, or another --out"
        )
    if stored.get("library_sha256") != meta["library_sha256"]:
        raise ResultsError(
            f"{folder}: made for another library ({stored.get('library_path')}, sha256 "
            f"{str(stored.get('library_sha256'))[:12]}...; this library's is "
            f"{meta['library_sha256'][:12]}...): give the same --library, or another --out"
        )
    if plan.get("stages") != meta["plan"]["stages"]:
        raise ResultsError(
            f"{folder}: made for the stages {plan.get('stages')}, not {meta['plan']['stages']}"
        )
    return plan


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
    for record in result.survivors:  # one at a time: the survivors are read from the store
        composition = enumeration.at(record.index)
        document = survivor_document(record, result.task)
        _write_hashed(folder, store, survivors / f"{record.name}.urdf", assemble_urdf(composition))
        _write_hashed(
            folder, store, survivors / f"{record.name}.json", json.dumps(document, indent=1)
        )
    _write_hashed(folder, store, folder / SUMMARY, json.dumps(result.summary(), indent=2))


def _write_hashed(folder: Path, store: RecordStore, path: Path, text: str) -> None:
    """Record a file's sha256 in the store, then write it into place."""
    store.write_files({path.relative_to(folder).as_posix(): sha256_bytes(text.encode("utf-8"))})
    atomic_write(path, text)
