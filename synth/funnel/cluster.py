"""The funnel's units on a Dask cluster (``pip install 'synth[dask]'``).

``DaskExecutor`` submits units to a ``distributed`` scheduler: an existing one
(``synth run --scheduler tcp://HOST:8786``, workers started with ``dask worker``) or a
``LocalCluster`` it starts (``synth run --dask-local N``). The task, library and stages are
scattered to every worker once; each worker thread builds its own
:class:`~synth.funnel.executor.Worker` from them on its first unit (the per-worker
initializer) and keeps it, with its cache of Pinocchio models, for the run. The units are the
same fixed blocks and chunks as on local processes, so the verdicts are too.

Workers need the same synth (and its dependencies) installed; one thread per worker process
is best (the stages hold the GIL): ``dask worker ADDRESS --nworkers N --nthreads 1``.
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from synth.exceptions import MissingExtraError, SchedulerError, WorkerError
from synth.funnel.executor import IN_FLIGHT, Executor, Outcome, Unit, Worker, in_flight
from synth.funnel.stage import Stage
from synth.model.library import ModuleLibrary
from synth.model.task import Task

CONNECT_SECONDS = 10
"""How long to wait for a scheduler to answer, and for a first worker to join [s]."""


def load_distributed(option: str) -> Any:
    """The ``distributed`` module, or one line naming what to install."""
    try:
        import distributed
    except ImportError:
        raise MissingExtraError(
            f"{option} needs Dask: pip install 'synth[dask]' (dask and distributed)"
        ) from None
    return distributed


@dataclass(frozen=True)
class Setup:
    """What every worker needs to evaluate units (scattered once to each)."""

    token: str
    task: Task
    library: ModuleLibrary
    stages: tuple[Stage, ...]
    block_size: int


_workers: dict[tuple[str, int], Worker] = {}
_lock = threading.Lock()


def handle(unit: Unit, setup: Setup) -> Outcome:
    """Evaluate a unit on a Dask worker, with this thread's Worker for the run."""
    key = (setup.token, threading.get_ident())
    with _lock:
        worker = _workers.get(key)
        if worker is None:
            for old in [k for k in _workers if k[0] != setup.token]:
                del _workers[old]  # an earlier run's
            worker = _workers[key] = Worker(
                setup.task, setup.library, setup.stages, setup.block_size
            )
    return worker.handle(unit)


class DaskExecutor(Executor):
    """Evaluates units on a Dask cluster (an existing scheduler, or a LocalCluster)."""

    kind = "dask"

    def __init__(
        self,
        task: Task,
        library: ModuleLibrary,
        stages: Sequence[Stage],
        block_size: int,
        *,
        address: str | None = None,
        local_workers: int | None = None,
    ):
        option = "--scheduler" if address is not None else "--dask-local"
        self.distributed = load_distributed(option)
        self.cluster: Any = None
        if address is None:
            self.cluster = self.distributed.LocalCluster(
                n_workers=local_workers or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        self.client = self._connect(address)
        try:
            self.client.wait_for_workers(1, timeout=CONNECT_SECONDS)
        except (TimeoutError, OSError) as e:
            self.close(wait=False)
            raise SchedulerError(
                f"{option} {address}: the scheduler has no workers after {CONNECT_SECONDS} s; "
                "start some with: dask worker ADDRESS --nthreads 1"
            ) from e
        self.workers = max(1, sum(self.client.nthreads().values()))
        setup = Setup(uuid.uuid4().hex, task, library, tuple(stages), block_size)
        self.setup = self.client.scatter(setup, broadcast=True, hash=False)

    def _connect(self, address: str | None) -> Any:
        target = self.cluster if address is None else address
        try:
            return self.distributed.Client(target, timeout=f"{CONNECT_SECONDS}s")
        except Exception as e:  # OSError, TimeoutError, ValueError, whatever the comm raises
            if self.cluster is not None:
                self.cluster.close()
            why = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise SchedulerError(
                f"--scheduler {address}: cannot reach a Dask scheduler ({why}); give its "
                "address as tcp://HOST:8786 (see 'dask scheduler')"
            ) from None

    def map(self, units: Iterable[Unit]) -> Iterator[tuple[Unit, Outcome]]:
        distributed = self.distributed

        def submit(unit: Unit) -> Any:
            return self.client.submit(handle, unit, self.setup, pure=False)

        def first_done(futures: list[Any]) -> Any:
            return distributed.wait(futures, return_when="FIRST_COMPLETED").done

        def lost(error: BaseException) -> BaseException | None:
            if isinstance(error, distributed.KilledWorker):
                return WorkerError(
                    f"Dask lost the workers of a unit ({error}); the finished work is kept"
                )
            return None

        return in_flight(units, submit, first_done, IN_FLIGHT * self.workers, lost)

    def close(self, *, wait: bool = True) -> None:
        """Close the client (and the LocalCluster this executor started)."""
        client, self.client = getattr(self, "client", None), None
        if client is not None:
            client.close()
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
