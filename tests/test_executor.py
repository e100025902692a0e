"""Executors: exact candidates between stages, fixed units, a dying worker, Ctrl-C."""

from __future__ import annotations

import os
import pickle
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from synth.exceptions import WorkerError
from synth.funnel import ReachStage
from synth.funnel.executor import Portable, Unit, in_flight, units_of
from synth.funnel.synthesis import funnel_stages, synthesize
from synth.io.results import read_records
from synth.model.library import load_library
from tests.utils import small_task


def test_a_candidate_survives_the_store_bit_for_bit():
    rng = np.random.default_rng(1)
    p = Portable(
        7,
        (rng.normal(size=5), rng.normal(size=5)),
        (rng.normal(size=5),),
        rng.normal(size=(3, 5)),
        {"reach_length": 1.0 / 3.0, "inf": float("inf"), "nested": {"t": (1, 2)}},
    )
    q = Portable.decode(p.encode())
    assert q.index == 7 and q.data == p.data and q.data["nested"]["t"] == (1, 2)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(p.q_start, q.q_start, strict=True))
    assert q.waypoints is not None and q.waypoints.tobytes() == p.waypoints.tobytes()


def test_a_tampered_candidate_cannot_run_code():
    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    blob = pickle.dumps((1, (), (), None, {"x": Evil()}))
    with pytest.raises(pickle.UnpicklingError, match=r"(posix|os)\.system"):
        Portable.decode(blob)


def test_units_are_fixed_by_the_data():
    candidates = [Portable(k) for k in (1, 2, 5, 130, 131, 300)]
    batched = units_of(ReachStage(), 1, candidates, 128)
    assert [(u.block, [p.index for p in u.candidates]) for u in batched] == [
        (0, [1, 2, 5]),
        (1, [130, 131]),
        (2, [300]),
    ]
    static = funnel_stages(small_task())[2]
    chunks = units_of(static, 2, candidates, 128)
    assert [len(u.candidates) for u in chunks] == [6] and static.chunk == 64


class _Future:
    def __init__(self, value=None, error=None):
        self.value, self.error = value, error

    def done(self):
        return True

    def cancelled(self):
        return False

    def exception(self):
        return self.error

    def result(self):
        if self.error:
            raise self.error
        return self.value


def test_a_failure_yields_the_finished_units_first():
    units = [Unit(0, b) for b in range(5)]
    futures = {}

    def submit(unit):
        futures[unit.block] = _Future(
            value=unit.block, error=OSError() if unit.block == 2 else None
        )
        return futures[unit.block]

    seen = []
    with pytest.raises(WorkerError, match="lost"):
        for _, outcome in in_flight(units, submit, lambda fs: fs, 3, lambda e: WorkerError("lost")):
            seen.append(outcome)
    assert seen == [0, 1]  # the units submitted with the failed one and finished before it


class _KillingReach(ReachStage):
    """The reach stage, killing its worker process on block 2 (never in the parent), once the
    parent has stored an earlier block's records (else the pool may break before the parent
    reads a finished block's outcome, and nothing is kept: a race, not what is tested)."""

    def __init__(self, parent: int, store: Path):
        self.parent = parent
        self.store = store

    def evaluate(self, candidates, task, context):
        if os.getpid() != self.parent and any(
            129 <= c.composition.index <= 192 for c in candidates
        ):
            deadline = time.monotonic() + 60.0
            while not self._stored() and time.monotonic() < deadline:
                time.sleep(0.05)
            os.kill(os.getpid(), signal.SIGKILL)
        return super().evaluate(candidates, task, context)

    def _stored(self) -> bool:
        try:
            connection = sqlite3.connect(f"file:{self.store}?mode=ro", uri=True, timeout=1.0)
            try:
                return connection.execute("SELECT COUNT(*) FROM compositions").fetchone()[0] > 0
            finally:
                connection.close()
        except sqlite3.Error:
            return False


def test_a_dying_worker_is_one_error_the_finished_work_kept_and_resumable(tmp_path):
    task = small_task(**{'method = "both"': 'method = "proposed"'})
    stages = funnel_stages(task)
    killing = [_KillingReach(os.getpid(), tmp_path / "compositions.sqlite"), *stages[1:]]
    with pytest.raises(WorkerError, match=r"worker process died.*--resume"):
        synthesize(task, load_library(), workers=2, out=tmp_path, stages=killing, block_size=64)
    kept = list(read_records(tmp_path))
    assert kept and all(r.stage == "reach" for r in kept)
    assert not any(129 <= r.index <= 192 for r in kept)  # the killed block is not decided
    result = synthesize(task, load_library(), workers=1, out=tmp_path, resume=True)
    assert len(result.records) == result.total == 516 and not result.interrupted


def test_local_processes_import_the_stages_heavy_modules_before_forking():
    """The static stage's scipy is imported in the parent, so forked workers share it."""
    code = (
        "import sys\n"
        "from synth.funnel.executor import ProcessExecutor\n"
        "from synth.funnel.synthesis import funnel_stages\n"
        "from synth.model.library import load_library\n"
        "from synth.model.task import Task\n"
        "task = Task.default()\n"
        "assert 'scipy.optimize' not in sys.modules\n"
        "e = ProcessExecutor(task, load_library(None), funnel_stages(task), 2)\n"
        "e.close()\n"
        "print('scipy.optimize' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
