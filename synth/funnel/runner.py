"""The funnel over the store: each stage's units read from it, each outcome written to it.

Nothing of a run is held in memory beyond the units in flight: the first stage's units are
the blocks of the enumeration that the store does not list as decided; a later stage's are
its pending candidates, read a page at a time and cut into fixed units (a block of the
enumeration for a batched stage, ``stage.chunk`` consecutive candidates otherwise, counted
over every candidate that entered the stage, decided or not). The units are therefore the
same whether the stage runs in one go or is resumed, on any number of workers, and so is
every verdict. Each outcome is one transaction (:meth:`synth.io.journal.RunStore.commit_unit`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence

from synth.exceptions import ResultsError
from synth.funnel.executor import Executor, Outcome, Portable, Unit
from synth.funnel.stage import Stage
from synth.io.journal import RunStore, StageTally
from synth.io.results import Record, StageSummary

Progress = Callable[[str, int, int], None]


def run_stages(
    store: RunStore,
    stages: Sequence[Stage],
    executor: Executor,
    *,
    total: int,
    blocks: Sequence[int],
    block_size: int,
    progress: Progress | None = None,
) -> None:
    """Decide every pending unit of every stage, in order (stages end at a barrier).

    Args:
        total: N, the number of compositions.
        blocks: The first stage's blocks to decide (all of them for a whole run).
    """
    for position, stage in enumerate(stages):
        tally = store.tally(position)
        if tally is not None and tally.finished:
            continue
        if tally is None:
            entered = (
                sum(_block_size(b, total, block_size) for b in blocks)
                if position == 0
                else store.pending_count(position)
            )
            tally = store.start_stage(position, stage.name, entered)
        _run_stage(store, stages, position, executor, tally, total, blocks, block_size, progress)


def _run_stage(
    store: RunStore,
    stages: Sequence[Stage],
    position: int,
    executor: Executor,
    tally: StageTally,
    total: int,
    blocks: Sequence[int],
    block_size: int,
    progress: Progress | None,
) -> None:
    stage = stages[position]
    baselines, following = _targets(stages, position)
    if position == 0:
        decided = store.decided_blocks()
        undecided = [b for b in blocks if b not in decided]
        done = tally.entered - sum(_block_size(b, total, block_size) for b in undecided)
        units: Iterator[Unit] = (Unit(0, b) for b in undecided)
    else:
        done = store.pending_count(position, done=True)
        units = _pending_units(store, stage, position, block_size)
    if progress:
        progress(stage.name, done, tally.entered)
    last = time.perf_counter()
    try:
        for unit, outcome in executor.map(units):
            now = time.perf_counter()
            _commit(store, stage, unit, outcome, baselines, following, now - last)
            last = now
            done += outcome.entered
            if progress:
                progress(stage.name, done, tally.entered)
    except BaseException:
        store.add_seconds(position, time.perf_counter() - last)
        raise
    store.finish_stage(position, time.perf_counter() - last)


def _commit(
    store: RunStore,
    stage: Stage,
    unit: Unit,
    outcome: Outcome,
    baselines: Sequence[int],
    following: int | None,
    seconds: float,
) -> None:
    forward = [(b, p.index, p.encode()) for b in baselines for p in unit.candidates]
    if following is not None:
        forward += [(following, p.index, p.encode()) for p in outcome.passed]
    inputs = [p.index for p in unit.candidates]
    if stage.baseline:
        stored = store.records_at(inputs)
        changed = [with_baseline(stored[r.index], r) for r in outcome.records]
        new: list[Record] = []
        passed = sum(r.passed for r in outcome.records)
    else:
        changed, new, passed = [], outcome.records, len(outcome.passed)
    store.commit_unit(
        unit.stage,
        block=unit.block if unit.stage == 0 and not unit.candidates else None,
        inputs=inputs,
        new=new,
        changed=changed,
        forward=forward,
        passed=passed,
        seconds=seconds,
    )


def _targets(stages: Sequence[Stage], position: int) -> tuple[list[int], int | None]:
    """Where a stage's candidates go: the baseline stages right after it get those that
    entered it, the next filtering stage those it passed (none after a baseline)."""
    if stages[position].baseline:
        return [], None
    baselines: list[int] = []
    for later in range(position + 1, len(stages)):
        if not stages[later].baseline:
            return baselines, later
        baselines.append(later)
    return baselines, None


def _pending_units(store: RunStore, stage: Stage, position: int, block_size: int) -> Iterator[Unit]:
    """The undecided units of a stage (see the module docstring)."""
    rows: list[tuple[int, bool, bytes]] = []
    key = -1
    for number, (index, done, blob) in enumerate(store.pending(position)):
        k = (index - 1) // block_size if stage.batched else number // stage.chunk
        if rows and k != key:
            yield from _unit(store, position, key, rows)
            rows = []
        key = k
        rows.append((index, done, blob))
    if rows:
        yield from _unit(store, position, key, rows)


def _unit(
    store: RunStore, position: int, key: int, rows: list[tuple[int, bool, bytes]]
) -> Iterator[Unit]:
    flags = {done for _, done, _ in rows}
    if flags == {True}:
        return
    if len(flags) > 1:
        raise ResultsError(
            f"{store.path}: stage {position}, unit {key} is partly decided; the store is damaged"
        )
    yield Unit(position, key, tuple(Portable.decode(blob) for _, _, blob in rows))


def _block_size(block: int, total: int, block_size: int) -> int:
    return min(total, (block + 1) * block_size) - block * block_size


def summaries(store: RunStore, stages: Sequence[Stage]) -> list[StageSummary]:
    """The Table II rows of the finished stages, in order (cumulative times as the paper's:
    a baseline stage's is the funnel's up to the stage it is beside, plus its own)."""
    out = []
    cumulative = before = 0.0
    for position, stage in enumerate(stages):
        tally = store.tally(position)
        if tally is None or not tally.finished:
            break
        if stage.baseline:
            at = before + tally.seconds
        else:
            before, cumulative = cumulative, cumulative + tally.seconds
            at = cumulative
        out.append(StageSummary(stage.name, tally.passed, at, tally.seconds, tally.entered))
    return out


def with_baseline(record: Record, verdict: Record) -> Record:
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
