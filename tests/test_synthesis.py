"""synthesize(): the funnel end to end on a small task, workers, the results folder."""

from __future__ import annotations

import json
import sqlite3

import pytest

from synth.funnel.synthesis import synthesize
from synth.io.results import read_records, read_summary
from synth.model.library import load_library
from tests.utils import small_task, without_seconds


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    library, task = load_library(), small_task()
    one = synthesize(task, library, workers=1, out=tmp_path_factory.mktemp("one"), block_size=128)
    two = synthesize(task, library, workers=2, out=tmp_path_factory.mktemp("two"), block_size=128)
    return one, two


def test_counts_never_increase_and_every_stage_rejects_or_passes(runs):
    result, _ = runs
    names = [s.name for s in result.stages]
    assert names == ["reach", "kinematics", "static", "path", "obstacles", "obstacles:rrt"]
    counts = [result.total] + [s.remaining for s in result.stages if s.name != "obstacles:rrt"]
    assert counts == sorted(counts, reverse=True)
    assert result.total == 516 and len(result.records) == result.total
    rrt = result.stages[-1]
    assert rrt.entered == result.stages[-2].entered  # the same compositions as the planner


def test_identical_with_one_and_two_workers(runs):
    one, two = runs
    assert one.workers == 1 and two.workers == 2
    assert [(s.name, s.remaining) for s in one.stages] == [
        (s.name, s.remaining) for s in two.stages
    ]
    for index, record in one.records.items():
        other = two.records[index]
        assert (record.stage, record.passed, record.reason) == (
            other.stage,
            other.passed,
            other.reason,
        )
        a = {k: v for k, v in record.data.items() if not isinstance(v, dict)}
        b = {k: v for k, v in other.data.items() if not isinstance(v, dict)}
        assert a == b
        for stage in ("obstacles", "obstacles:rrt"):
            if stage in record.data:
                assert without_seconds(record.data[stage]) == without_seconds(other.data[stage])


def test_every_rejection_has_a_reason_naming_its_stage(runs):
    result, _ = runs
    for record in result.records.values():
        if record.passed:
            assert record.reason == "" and record.stage == "obstacles"
        else:
            assert record.reason.startswith(record.stage.split(":")[0]), record


def test_results_folder(runs):
    result, _ = runs
    folder = result.out
    summary = read_summary(folder)
    assert summary["total"] == 516 and summary["workers"] == 1
    assert [s["name"] for s in summary["stages"]][:5] == [
        "reach",
        "kinematics",
        "static",
        "path",
        "obstacles",
    ]
    assert all(isinstance(s["seconds"], float) and s["remaining"] >= 0 for s in summary["stages"])
    assert summary["survivors"] == result.survivor_names and summary["survivors"]
    assert summary["paper"] is None  # not the paper's task
    rows = (
        sqlite3.connect(folder / "compositions.sqlite")
        .execute("SELECT count(*), sum(passed) FROM compositions")
        .fetchone()
    )
    assert rows == (516, len(result.survivors))
    assert len(list(read_records(folder, stage="kinematics"))) == sum(
        1 for r in result.records.values() if r.stage == "kinematics"
    )
    for name in summary["survivors"]:
        assert (folder / "survivors" / f"{name}.urdf").read_text().startswith("<?xml")
        document = json.loads((folder / "survivors" / f"{name}.json").read_text())
        path = document["path"]
        assert (
            len(path["times"]) == len(path["q"])
            and path["times"][0] == 0
            and path["times"][-1] == 1
        )
        assert document["q_start"] == path["q"][0] and document["q_goal"] == path["q"][-1]


def test_interrupted_run_keeps_what_it_finished(tmp_path):
    def progress(stage: str, done: int, total: int) -> None:
        if stage == "static":
            raise KeyboardInterrupt

    result = synthesize(
        small_task(), load_library(), workers=1, out=tmp_path, progress=progress, block_size=128
    )
    assert result.interrupted
    assert [s.name for s in result.stages] == ["reach", "kinematics"]
    summary = read_summary(tmp_path)
    assert summary["interrupted"] is True and summary["stages"][-1]["name"] == "kinematics"
    kept = list(read_records(tmp_path))
    assert kept and all(r.stage in ("reach", "kinematics") for r in kept)
    assert len(kept) == result.total - result.stages[-1].remaining
