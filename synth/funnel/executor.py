"""Executors: hand the funnel's units of work to workers, in this process or on others.

Units are fixed by the data, not by the workers: a batched stage (reach, kinematics) gets the
candidates of one block of 1024 consecutive enumeration indices, a per-candidate stage fixed
chunks of consecutive candidates (:func:`units_of`). Every batch a stage vectorises over is
then the same for any number or kind of workers, and so is every verdict.

* :class:`InProcessExecutor` evaluates units in this process (``--workers 1``);
* :class:`ProcessExecutor` on local processes, through ``concurrent.futures``'
  ``ProcessPoolExecutor`` (an initializer builds each process's :class:`Worker`);
* ``synth.funnel.cluster.DaskExecutor`` on a Dask cluster (the ``dask`` extra).

Each keeps a bounded number of units in flight (:data:`IN_FLIGHT` per worker) and yields
every finished one in turn; on Ctrl-C the units that finished are yielded before the
interrupt goes on, and a worker that dies is one :class:`~synth.exceptions.WorkerError`
after the finished units, so no finished work is lost. The parent writes outcomes to the
store as they come (:mod:`synth.funnel.synthesis`); workers keep only a bounded cache of
Pinocchio models.
"""

from __future__ import annotations

import ctypes
import io
import multiprocessing
import os
import pickle
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from synth.exceptions import WorkerError
from synth.funnel.cost_terms import survivor_terms
from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.io.results import Record
from synth.model.composition import Enumeration
from synth.model.library import ModuleLibrary
from synth.model.task import Task
from synth.physics.path import JointPath

BLOCK_SIZE = 1024
IN_FLIGHT = 2
"""Units in flight per worker: one evaluated, one waiting, so no worker idles."""
MODELS = 32
"""Pinocchio models a worker keeps (the most recently used; with its collision model a
6-DOF robot takes about 1.2 MB)."""
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass(frozen=True)
class Portable:
    """A candidate between stages, without its modules (rebuilt from the index by workers)."""

    index: int
    q_start: tuple[np.ndarray, ...] = ()
    q_goal: tuple[np.ndarray, ...] = ()
    waypoints: np.ndarray | None = None
    data: dict[str, Any] = field(default_factory=dict)
    q_via: tuple[tuple[np.ndarray, ...], ...] = ()

    @classmethod
    def of(cls, candidate: Candidate) -> Portable:
        path = candidate.path.waypoints if candidate.path is not None else None
        c = candidate
        return cls(c.composition.index, c.q_start, c.q_goal, path, c.data, c.q_via)

    def encode(self) -> bytes:
        """Exact bytes of the candidate for the store (numpy arrays bit for bit)."""
        fields: tuple[Any, ...] = (self.index, self.q_start, self.q_goal, self.waypoints, self.data)
        if self.q_via:  # goal sequences only: a two-goal candidate's bytes stay as they were
            fields += (self.q_via,)
        return pickle.dumps(fields, protocol=5)

    @classmethod
    def decode(cls, blob: bytes) -> Portable:
        """The candidate of :meth:`encode`; only numpy arrays and builtins are rebuilt."""
        fields = _ArraysOnly(io.BytesIO(blob)).load()
        return cls(*fields)


class _ArraysOnly(pickle.Unpickler):
    """An unpickler that refuses every class but numpy's arrays, dtypes and scalars."""

    ALLOWED = frozenset(
        (module, name)
        for prefix in ("numpy._core", "numpy.core")
        for module, name in (
            (f"{prefix}.numeric", "_frombuffer"),
            (f"{prefix}.multiarray", "_reconstruct"),
            (f"{prefix}.multiarray", "scalar"),
        )
    ) | {("numpy", "dtype"), ("numpy", "ndarray")}

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in self.ALLOWED:
            raise pickle.UnpicklingError(f"{module}.{name} is not part of a candidate")
        return super().find_class(module, name)


@dataclass(frozen=True)
class Unit:
    """Work for one worker: a stage over a block (first stage) or over some candidates.

    Attributes:
        stage: Stage position.
        block: The block of the first stage's indices (``block * B + 1`` to ``(block + 1) *
            B``) when ``candidates`` is empty; else the unit's number within the stage.
        candidates: The candidates to evaluate (empty: every composition of the block).
    """

    stage: int
    block: int
    candidates: tuple[Portable, ...] = ()


@dataclass(frozen=True)
class Outcome:
    """What one stage did to one unit.

    Attributes:
        stage: Stage position.
        entered: Candidates that entered.
        records: Records of the rejected candidates (for a baseline stage: its verdict on each
            candidate, passed or not), and of the passed ones when no filtering stage follows.
        passed: The candidates that go on.
    """

    stage: int
    entered: int
    records: list[Record] = field(default_factory=list)
    passed: list[Portable] = field(default_factory=list)


def record_of(verdict: Verdict, stage: str, passed: bool) -> Record:
    """The record of a verdict (``data`` holds the IK solutions and the path when known)."""
    c = verdict.candidate
    data: dict[str, Any] = dict(c.data)
    if c.q_start:
        data["q_start"] = [q.tolist() for q in c.q_start]
    if c.q_goal:
        data["q_goal"] = [q.tolist() for q in c.q_goal]
    if c.q_via:
        data["q_via"] = [[q.tolist() for q in kept] for kept in c.q_via]
    if c.path is not None:
        data["path_waypoints"] = c.path.waypoints.tolist()
    return Record(
        c.composition.index, c.name, c.composition.dof, stage, passed, verdict.reason, data
    )


def units_of(
    stage: Stage, position: int, candidates: Sequence[Portable], block_size: int
) -> list[Unit]:
    """The fixed units of a stage over candidates in index order: one per block of the
    enumeration for a batched stage, chunks of ``stage.chunk`` consecutive ones otherwise."""
    if stage.batched:
        by_block: dict[int, list[Portable]] = {}
        for p in candidates:
            by_block.setdefault((p.index - 1) // block_size, []).append(p)
        return [Unit(position, b, tuple(members)) for b, members in sorted(by_block.items())]
    return [
        Unit(position, i // stage.chunk, tuple(candidates[i : i + stage.chunk]))
        for i in range(0, len(candidates), stage.chunk)
    ]


class Worker:
    """Evaluates units; keeps the Pinocchio models of the candidates it saw last."""

    def __init__(
        self,
        task: Task,
        library: ModuleLibrary,
        stages: Sequence[Stage],
        block_size: int = BLOCK_SIZE,
    ):
        self.task = task
        self.stages = list(stages)
        self.enumeration = Enumeration(library, task.min_dof, task.max_dof)
        self.block_size = block_size
        self.context = Context()

    def _candidates(self, unit: Unit) -> list[Candidate]:
        if unit.stage == 0 and not unit.candidates:
            first = unit.block * self.block_size + 1
            last = min(len(self.enumeration), first + self.block_size - 1)
            return [Candidate(self.enumeration.at(k)) for k in range(first, last + 1)]
        return [
            Candidate(
                self.enumeration.at(p.index),
                p.q_start,
                p.q_goal,
                None if p.waypoints is None else JointPath(p.waypoints),
                p.data,
                p.q_via,
            )
            for p in unit.candidates
        ]

    def handle(self, unit: Unit) -> Outcome:
        stage = self.stages[unit.stage]
        candidates = self._candidates(unit)
        verdicts = stage.evaluate(candidates, self.task, self.context)
        outcome = Outcome(unit.stage, len(candidates))
        if stage.baseline:
            outcome.records.extend(record_of(v, stage.name, v.passed) for v in verdicts)
            return outcome
        final = all(s.baseline for s in self.stages[unit.stage + 1 :])
        for v in verdicts:
            if v.passed:
                outcome.passed.append(Portable.of(v.candidate))
                if final:
                    outcome.records.append(record_of(self._with_terms(v), stage.name, True))
            else:
                outcome.records.append(record_of(v, stage.name, False))
        self.context.forget([r.name for r in outcome.records if not r.passed])
        self.context.keep(MODELS)
        trim_heap()
        return outcome

    def _with_terms(self, verdict: Verdict) -> Verdict:
        """A survivor's verdict with its cost terms under ``data["terms"]``."""
        c = verdict.candidate
        problem = self.context.problem(c.composition, self.task)
        terms = survivor_terms(problem, c.path, c.data)
        return Verdict(verdict.passed, verdict.reason, c.but(data={"terms": terms}))


def trim_heap() -> None:
    """Hand the heap's free pages back to the kernel (glibc's ``malloc_trim``; elsewhere
    nothing). Without it a worker's resident memory creeps up unit after unit although what
    it holds is bounded: the freed models and arrays leave the heap fragmented (measured on
    the 7-DOF obstacles stage: +0.6 MB a candidate without, flat with). A trim walks the
    heap (tens of ms for a few hundred MB), so it runs at most every :data:`TRIM_SECONDS`."""
    global _trimmed
    now = time.monotonic()
    if _LIBC is not None and now - _trimmed >= TRIM_SECONDS:
        _LIBC.malloc_trim(0)
        _trimmed = time.monotonic()


def _libc() -> Any:
    try:
        libc = ctypes.CDLL(None)
        libc.malloc_trim  # noqa: B018 - glibc only
    except (OSError, AttributeError):
        return None
    return libc


_LIBC = _libc()
TRIM_SECONDS = 2.0
_trimmed = 0.0


def block_count(enumeration_size: int, block_size: int = BLOCK_SIZE) -> int:
    return -(-enumeration_size // block_size)


class Executor(ABC):
    """Evaluates units somewhere; :meth:`map` yields each with its outcome as it finishes.

    Attributes:
        workers: Units evaluated at once.
        kind: What evaluates them, for reports (``in-process``, ``local processes``, ``dask``).
    """

    workers = 1
    kind = "in-process"

    @abstractmethod
    def map(self, units: Iterable[Unit]) -> Iterator[tuple[Unit, Outcome]]:
        """(unit, outcome) for every unit, as they finish; units are taken lazily."""

    def close(self, *, wait: bool = True) -> None:  # noqa: B027 - nothing to release here
        """Release the workers; without ``wait`` (Ctrl-C, a failure) stop them at once."""


class InProcessExecutor(Executor):
    """Evaluates every unit in this process (``--workers 1``)."""

    def __init__(
        self,
        task: Task,
        library: ModuleLibrary,
        stages: Sequence[Stage],
        block_size: int = BLOCK_SIZE,
    ):
        self.worker = Worker(task, library, stages, block_size)

    def map(self, units: Iterable[Unit]) -> Iterator[tuple[Unit, Outcome]]:
        for unit in units:
            yield unit, self.worker.handle(unit)


def in_flight(
    units: Iterable[Unit],
    submit: Callable[[Unit], Any],
    first_done: Callable[[list[Any]], Iterable[Any]],
    limit: int,
    lost: Callable[[BaseException], BaseException | None],
) -> Iterator[tuple[Unit, Outcome]]:
    """Keep ``limit`` units submitted; yield each finished one in submission order of its
    batch. A failure of the executor itself (``lost`` maps it to an error, None for a
    unit's own exception) and Ctrl-C both yield the finished units first.

    Args:
        submit: Starts a unit, returns its future (``concurrent.futures`` or Dask).
        first_done: Waits for at least one of the futures, returns the finished ones.
    """
    running: dict[Any, Unit] = {}
    order: dict[Any, int] = {}
    pending = iter(units)
    count = 0
    try:
        while True:
            while len(running) < limit:
                unit = next(pending, None)
                if unit is None:
                    break
                try:
                    future = submit(unit)
                except Exception as broken:  # the executor broke before this unit started
                    yield from _finished(running)
                    raise lost(broken) or broken from None
                running[future], order[future] = unit, count
                count += 1
            if not running:
                return
            failure = None
            for future in sorted(first_done(list(running)), key=order.__getitem__):
                unit = running.pop(future)
                order.pop(future)
                error = future.exception()
                if error is None:
                    yield unit, future.result()
                elif failure is None:
                    failure = error
            if failure is not None:
                yield from _finished(running)
                raise lost(failure) or failure
    except KeyboardInterrupt:
        yield from _finished(running)
        raise


def _finished(running: dict[Any, Unit]) -> Iterator[tuple[Unit, Outcome]]:
    """The units among ``running`` that finished without an error."""
    for future, unit in list(running.items()):
        if future.done() and not future.cancelled() and future.exception() is None:
            running.pop(future)
            yield unit, future.result()


def die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies (Linux ``PR_SET_PDEATHSIG``).

    Without it, a worker whose parent is killed (SIGKILL) keeps running: forked workers hold
    the ends of the pool's queues, so none sees end-of-file. Elsewhere a watchdog thread
    polls the parent's pid instead.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError):
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


_worker: Worker | None = None


def _start_worker(
    parent: int, task: Task, library: ModuleLibrary, stages: Sequence[Stage], block_size: int
) -> None:
    """The pool's initializer: one Worker per process; Ctrl-C is the parent's to handle."""
    global _worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)
    _worker = Worker(task, library, stages, block_size)


def _handle(unit: Unit) -> Outcome:
    assert _worker is not None, "the pool's initializer did not run"
    return _worker.handle(unit)


class ProcessExecutor(Executor):
    """Evaluates units on W local processes (``concurrent.futures.ProcessPoolExecutor``,
    forked where the platform can)."""

    kind = "local processes"

    def __init__(
        self,
        task: Task,
        library: ModuleLibrary,
        stages: Sequence[Stage],
        workers: int,
        block_size: int = BLOCK_SIZE,
    ):
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self.workers = workers
        self.pool = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_start_worker,
            initargs=(os.getpid(), task, library, list(stages), block_size),
        )

    def map(self, units: Iterable[Unit]) -> Iterator[tuple[Unit, Outcome]]:
        def first_done(futures: list[Future[Outcome]]) -> set[Future[Outcome]]:
            return wait_futures(futures, return_when=FIRST_COMPLETED).done

        return in_flight(
            units,
            lambda unit: self.pool.submit(_handle, unit),
            first_done,
            IN_FLIGHT * self.workers,
            _lost_process,
        )

    def close(self, *, wait: bool = True) -> None:
        """Shut the pool down; without ``wait`` (Ctrl-C, a failure) stop the processes."""
        if wait:
            self.pool.shutdown(wait=True)
            return
        processes = list(getattr(self.pool, "_processes", {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5)


def _lost_process(error: BaseException) -> BaseException | None:
    if isinstance(error, BrokenProcessPool):
        return WorkerError(
            "a worker process died (killed, or out of memory); the finished work is kept"
        )
    return None


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
