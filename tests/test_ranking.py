"""Rankings of results folders: summary.json, the terms table of the store, ``synth rank``."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from synth.cli import app
from synth.funnel.synthesis import SynthesisResult
from synth.io.ranking_store import rank_store, read_terms
from synth.io.results import Record, RecordStore
from synth.model.costs import Objective, rank
from tests.utils import SMALL_TASK

runner = CliRunner()


def test_summary_lists_the_survivors_best_first(ranked_run: SynthesisResult) -> None:
    assert ranked_run.out is not None
    summary = json.loads((ranked_run.out / "summary.json").read_text())
    assert summary["objective"]["text"] == "modules, then path_length, then index"
    ranking = summary["ranking"]
    assert sorted(r["name"] for r in ranking) == sorted(ranked_run.survivor_names)
    keys = [(r["modules"], r["path_length"], r["index"]) for r in ranking]
    assert keys == sorted(keys) and len(set(keys)) == len(keys)
    assert set(ranking[0]) >= {"name", "index", "price", "energy", "clearance"}


def test_the_store_holds_every_survivors_terms(ranked_run: SynthesisResult) -> None:
    assert ranked_run.out is not None
    stored = read_terms(ranked_run.out)
    assert stored.index.tolist() == [r.index for r in ranked_run.survivors]
    for row, record in enumerate(ranked_run.survivors):
        assert stored.names[row] == record.name
        assert stored.terms(row) == record.data["terms"]


def test_rank_re_ranks_a_results_folder(ranked_run: SynthesisResult) -> None:
    folder = str(ranked_run.out)
    result = runner.invoke(app, ["rank", folder, "--by", "clearance", "--by", "price"])
    assert result.exit_code == 0, result.output
    expected = ranked_run.ranked(Objective.by("clearance", "price"))
    lines = result.output.splitlines()
    assert lines[0] == "10 survivor(s) by -clearance, then price, then index:"
    assert [line.split()[2] for line in lines[3:]] == [r.name for r in expected]
    limited = runner.invoke(app, ["rank", folder, "--limit", "3"])
    assert limited.exit_code == 0
    names = [line.split()[2] for line in limited.output.splitlines()[3:]]
    assert names == [r.name for r in ranked_run.ranked(limit=3)]
    bad = runner.invoke(app, ["rank", folder, "--by", "speed"])
    assert bad.exit_code == 1
    assert bad.output.startswith("error: --by: unknown cost term 'speed'; valid terms: price")
    assert bad.output.count("\n") == 1


def test_ranking_a_large_store(tmp_path) -> None:
    store = RecordStore(tmp_path / "s.sqlite")
    records = [
        Record(
            k,
            f"c{k}",
            6,
            "obstacles",
            True,
            "",
            {"terms": {"price": float(k % 97), "mass": k % 13}},
        )
        for k in range(1, 3_001)
    ]
    store.write(records)
    store.close()
    stored = read_terms(tmp_path / "s.sqlite")
    ranked = rank(stored, Objective.by("price", "mass"), limit=5)
    expected = sorted(records, key=lambda r: (r.index % 97, r.index % 13, r.index))[:5]
    assert [r.index for r in ranked] == [r.index for r in expected]
    for objective in (Objective.by("price", "mass"), Objective.by("mass")):
        whole = rank(stored, objective)
        assert rank_store(tmp_path / "s.sqlite", objective, 7) == whole[:7]
        assert rank_store(tmp_path / "s.sqlite", objective) == whole
    assert stored.terms(0)["energy"] is None and stored.terms(0)["price"] == 1.0


def test_run_best_prints_the_proof(tmp_path) -> None:
    task = tmp_path / "task.toml"
    task.write_text(
        SMALL_TASK.replace('method = "both"', 'method = "proposed"')
        + '\n[objective]\norder = ["price"]\n'
    )
    out = tmp_path / "best"
    result = runner.invoke(
        app, ["run", str(task), "--best", "1", "--out", str(out), "-w", "1", "-q"]
    )
    assert result.exit_code == 0, result.output
    assert "best 1: proven optimal;" in result.output
    assert "compositions decided (" in result.output and "top 1 by price" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["search"]["proven"] and summary["search"]["k"] == 1
    assert len(summary["ranking"]) == summary["search"]["found"]
