"""Executors: hand the funnel's work to workers, in-process or on local processes.

The parent owns the candidates between stages, as small portable records (index, IK
solutions, path); workers evaluate units of work and keep only a cache of Pinocchio models.

* Batched stages (reach, kinematics) get fixed blocks of consecutive enumeration indices, so
  every batch a stage vectorises over is the same for any number of workers, which makes
  results identical for any ``--workers``.
* Per-candidate stages get small chunks, handed out as workers ask for them (a worker gets
  the candidates it evaluated before while it has any left, so its models are reused, and
  takes over another worker's otherwise): the heavy, uneven planners stay balanced.

Each stage ends at a barrier, so its wall time is measured on its own (the paper's Table II).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
import traceback
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from synth.funnel.cost_terms import survivor_terms
from synth.funnel.stage import Candidate, Context, Stage, Verdict
from synth.io.results import Record
from synth.model.composition import Enumeration
from synth.model.library import ModuleLibrary
from synth.model.task import Task
from synth.physics.path import JointPath

BLOCK_SIZE = 1024
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass(frozen=True)
class Portable:
    """A candidate between stages, without its modules (rebuilt from the index by workers)."""

    index: int
    q_start: tuple[np.ndarray, ...] = ()
    q_goal: tuple[np.ndarray, ...] = ()
    waypoints: np.ndarray | None = None
    data: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, candidate: Candidate) -> Portable:
        path = candidate.path.waypoints if candidate.path is not None else None
        return cls(
            candidate.composition.index, candidate.q_start, candidate.q_goal, path, candidate.data
        )


@dataclass(frozen=True)
class Unit:
    """Work for one worker: a stage over a block (first stage) or over some candidates."""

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
    if c.path is not None:
        data["path_waypoints"] = c.path.waypoints.tolist()
    return Record(
        c.composition.index, c.name, c.composition.dof, stage, passed, verdict.reason, data
    )


class Worker:
    """Evaluates units; keeps the Pinocchio models of the candidates it has seen."""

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
        return outcome

    def _with_terms(self, verdict: Verdict) -> Verdict:
        """A survivor's verdict with its cost terms under ``data["terms"]``."""
        c = verdict.candidate
        robot = self.context.robot(c.composition)
        terms = survivor_terms(robot, self.task, c.path, c.data)
        return Verdict(verdict.passed, verdict.reason, c.but(data={"terms": terms}))


def block_count(enumeration_size: int, block_size: int = BLOCK_SIZE) -> int:
    return -(-enumeration_size // block_size)


class Scheduler:
    """The units of one stage, handed out with worker affinity (see the module docstring)."""

    def __init__(
        self,
        stage: Stage,
        position: int,
        pool: Sequence[Portable],
        holders: dict[int, int],
        blocks: int,
        block_size: int,
        workers: int,
    ):
        self.queues: list[deque[Unit]] = [deque() for _ in range(workers)]
        if position == 0 and not pool:
            for b in range(blocks):
                self.queues[b % workers].append(Unit(0, b))
        elif stage.batched:
            by_block: dict[int, list[Portable]] = {}
            for p in pool:
                by_block.setdefault((p.index - 1) // block_size, []).append(p)
            for b, members in sorted(by_block.items()):
                owner = holders.get(members[0].index, b % workers)
                self.queues[owner].append(Unit(position, b, tuple(members)))
        else:
            mine: list[list[Portable]] = [[] for _ in range(workers)]
            for p in pool:
                mine[holders.get(p.index, p.index % workers)].append(p)
            for w, members in enumerate(mine):
                for i in range(0, len(members), stage.chunk):
                    self.queues[w].append(Unit(position, -1, tuple(members[i : i + stage.chunk])))

    def next_for(self, worker: int) -> Unit | None:
        if self.queues[worker]:
            return self.queues[worker].popleft()
        busiest = max(range(len(self.queues)), key=lambda w: len(self.queues[w]))
        return self.queues[busiest].pop() if self.queues[busiest] else None


class Executor(ABC):
    """Runs the stages one after the other; subclasses say where units are evaluated."""

    workers = 1

    @abstractmethod
    def run(self, position: int, scheduler: Scheduler) -> Iterator[tuple[int, Outcome]]:
        """(worker, outcome) for every unit of the stage, as they finish."""

    def close(self) -> None:  # noqa: B027 - nothing to release by default
        """Release the workers."""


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

    def run(self, position: int, scheduler: Scheduler) -> Iterator[tuple[int, Outcome]]:
        while (unit := scheduler.next_for(0)) is not None:
            yield 0, self.worker.handle(unit)


def die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies (Linux ``PR_SET_PDEATHSIG``).

    Without it, a worker whose parent is killed (SIGKILL) keeps running: the workers were
    forked from the same parent and hold each other's pipe ends, so none sees end-of-file.
    Elsewhere a watchdog thread polls the parent's pid instead.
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


def _worker_main(
    connection: multiprocessing.connection.Connection,
    parent: int,
    task: Task,
    library: ModuleLibrary,
    stages: Sequence[Stage],
    block_size: int,
) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    die_with_parent(parent)
    worker = Worker(task, library, stages, block_size)
    try:
        while True:
            unit = connection.recv()
            if unit is None:
                return
            connection.send(("outcome", worker.handle(unit)))
    except (EOFError, BrokenPipeError):  # the parent went away
        return
    except BaseException:  # report the bug to the parent rather than dying silently
        connection.send(("error", traceback.format_exc()))


class ProcessExecutor(Executor):
    """Evaluates units on W local processes (fork where available), two units in flight each."""

    IN_FLIGHT = 2

    def __init__(
        self,
        task: Task,
        library: ModuleLibrary,
        stages: Sequence[Stage],
        workers: int,
        block_size: int = BLOCK_SIZE,
    ):
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        context: Any = multiprocessing.get_context(method)
        self.workers = workers
        self.connections: list[multiprocessing.connection.Connection] = []
        self.processes: list[Any] = []
        for _ in range(workers):
            parent, child = context.Pipe()
            process = context.Process(
                target=_worker_main,
                daemon=True,
                args=(child, os.getpid(), task, library, stages, block_size),
            )
            process.start()
            child.close()
            self.connections.append(parent)
            self.processes.append(process)

    def run(self, position: int, scheduler: Scheduler) -> Iterator[tuple[int, Outcome]]:
        busy = [0] * self.workers
        for w in range(self.workers):
            for _ in range(self.IN_FLIGHT):
                unit = scheduler.next_for(w)
                if unit is not None:
                    self.connections[w].send(unit)
                    busy[w] += 1
        while any(busy):
            ready = multiprocessing.connection.wait(
                [c for w, c in enumerate(self.connections) if busy[w]]
            )
            for ready_one in ready:
                w = next(i for i, c in enumerate(self.connections) if c is ready_one)
                connection = self.connections[w]
                try:
                    kind, payload = connection.recv()
                except EOFError:
                    raise RuntimeError(
                        f"worker {w} died (exit code {self.processes[w].exitcode})"
                    ) from None
                if kind == "error":
                    raise RuntimeError(f"worker {w} failed:\n{payload}")
                busy[w] -= 1
                unit = scheduler.next_for(w)
                if unit is not None:
                    self.connections[w].send(unit)
                    busy[w] += 1
                yield w, payload

    def close(self) -> None:
        for connection, process in zip(self.connections, self.processes, strict=True):
            with contextlib.suppress(BrokenPipeError, OSError):
                connection.send(None)
            process.join(timeout=2)
            if process.is_alive():
                process.terminate()
                process.join(timeout=2)
            connection.close()


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
