"""A result's records are read from its store on demand, not held in memory."""

from __future__ import annotations

import gc
import sqlite3
import tracemalloc

import pytest

from synth.funnel.synthesis import synthesize
from synth.io.record_view import StoredRecords
from synth.io.results import DATABASE, read_records
from synth.model.library import load_library
from tests.utils import small_task


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    task = small_task(**{'method = "both"': 'method = "proposed"'})
    out = tmp_path_factory.mktemp("view")
    return synthesize(task, load_library(), workers=1, out=out, block_size=128)


def test_the_records_are_the_stores(result):
    records = result.records
    assert isinstance(records, StoredRecords)
    stored = list(read_records(result.out))
    assert len(records) == len(stored) == result.total
    assert list(records) == [r.index for r in stored]
    assert records[stored[7].index] == stored[7] and result.record(stored[7].name) == stored[7]
    with pytest.raises(KeyError):
        records[result.total + 1]
    with pytest.raises(KeyError):
        result.record("B-J9-EE9")
    survivors = result.survivors
    assert len(survivors) == records.count(passed=True) == sum(r.passed for r in stored) > 0
    assert (
        list(survivors) == [r for r in stored if r.passed] and survivors[-1] == list(survivors)[-1]
    )
    obstacles = list(result.planner_records())
    assert obstacles and all(r.stage == "obstacles" for r in obstacles)
    assert len(obstacles) == sum(r.stage == "obstacles" for r in stored)


def test_a_change_in_the_store_shows_in_the_result(result):
    """Nothing is cached: a record changed on disk reads back changed."""
    first = next(iter(result.records.values()))
    connection = sqlite3.connect(result.out / DATABASE)
    connection.execute("UPDATE compositions SET reason = 'edited' WHERE idx = ?", (first.index,))
    connection.commit()
    try:
        assert result.records[first.index].reason == "edited"
    finally:
        connection.execute(
            "UPDATE compositions SET reason = ? WHERE idx = ?", (first.reason, first.index)
        )
        connection.commit()


def test_iterating_every_record_holds_one_at_a_time(result):
    gc.collect()
    tracemalloc.start()
    try:
        for _ in result.records.values():
            pass
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    everything = [r for r in result.records.values()]
    tracemalloc.start()
    try:
        kept = [r for r in result.records.values()]
        _, whole = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(kept) == len(everything) == result.total
    assert peak < whole / 5, (peak, whole)  # streaming holds far less than all records
