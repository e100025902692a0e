"""Results folders: the marker, the lock, cleaning only synth's files, damaged stores, meta."""

from __future__ import annotations

import json
import sqlite3

import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.exceptions import ResultsError
from synth.funnel.synthesis import synthesize, task_dict
from synth.io.folder import LOCK, MARKER, ResultsFolder, library_hash, sha256_file, task_hash
from synth.io.results import read_file_hashes, read_meta, read_records, read_summary
from tests.utils import small_library, small_task

runner = CliRunner()
TINY = {'method = "both"': 'method = "proposed"'}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small library and task, and a results folder of theirs."""
    root = tmp_path_factory.mktemp("tiny")
    library = small_library(root / "lib", ("B", "J1", "J2", "L1", "L3", "EE1"))
    task = small_task(**TINY)
    out = root / "results"
    result = synthesize(task, library, workers=1, out=out, block_size=64)
    assert result.survivors
    return task, library, out


def _one_error_line(result) -> str:
    lines = [line for line in result.output.splitlines() if line]
    assert result.exit_code == 1 and len(lines) == 1 and lines[0].startswith("error: "), (
        result.output
    )
    assert "Traceback" not in result.output
    return lines[0]


def test_a_folder_of_ones_own_is_refused_and_untouched(tmp_path, tiny, monkeypatch):
    task, library, _ = tiny
    mine = tmp_path / "mine"
    (mine / "survivors").mkdir(parents=True)
    own = {mine / "compositions.sqlite": "my data", mine / "survivors" / "B-J1-EE1.json": "{}"}
    for path, text in own.items():
        path.write_text(text)
    with pytest.raises(ResultsError, match="not made by synth"):
        synthesize(task, library, workers=1, out=mine)
    monkeypatch.chdir(mine)  # --out '' and --out . are the current folder
    for out in ("", "."):
        line = _one_error_line(runner.invoke(app, ["run", "--out", out, "-q", "-w", "1"]))
        assert "not made by synth" in line or "--out ''" in line
    assert all(path.read_text() == text for path, text in own.items())
    assert not (mine / MARKER).exists()


@pytest.mark.parametrize("target", ["file", "/dev/null"])
def test_a_file_or_a_device_is_refused(tmp_path, target):
    path = tmp_path / "a.txt" if target == "file" else target
    if target == "file":
        path.write_text("keep")
    line = _one_error_line(runner.invoke(app, ["run", "--out", str(path), "-q"]))
    assert "not a folder" in line and str(path) in line
    if target == "file":
        assert path.read_text() == "keep"


def test_rerun_keeps_other_files_and_removes_the_stale_summary_first(tmp_path, tiny):
    task, library, _ = tiny
    out = tmp_path / "r"
    synthesize(task, library, workers=1, out=out, block_size=64)
    (out / "notes.txt").write_text("mine")
    (out / "survivors" / "README").write_text("mine too")
    with ResultsFolder(out):  # what a run does before it starts
        assert not (out / "summary.json").exists()
        assert not (out / "compositions.sqlite").exists()
        assert not list((out / "survivors").glob("*.urdf"))
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "survivors" / "README").read_text() == "mine too"
    assert (out / MARKER).is_file()


def test_a_folder_of_an_earlier_synth_without_the_marker_is_reused(tmp_path, tiny):
    old = tmp_path / "old"
    (old / "survivors").mkdir(parents=True)
    (old / "summary.json").write_text("{}")
    (old / "compositions.sqlite").write_text("")
    (old / "survivors" / "B-J1-L1-EE1.urdf").write_text("")
    with ResultsFolder(old):
        assert (old / MARKER).is_file() and not (old / "summary.json").exists()
    (old / "survivors" / "notes.txt").write_text("mine")
    (old / MARKER).unlink()
    with pytest.raises(ResultsError, match="not made by synth"):
        ResultsFolder(old).open()


def test_a_survivors_link_out_of_the_folder_is_refused(tmp_path):
    out, elsewhere = tmp_path / "r", tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "B-J1-L1-EE1.urdf").write_text("mine")
    with ResultsFolder(out):
        pass
    (out / "survivors").symlink_to(elsewhere)
    with pytest.raises(ResultsError, match="survivors: is not a folder of this results folder"):
        ResultsFolder(out).open()
    assert (elsewhere / "B-J1-L1-EE1.urdf").read_text() == "mine"


def test_a_second_run_on_the_same_folder_is_refused(tmp_path, tiny):
    task, library, _ = tiny
    out = tmp_path / "busy"
    with ResultsFolder(out):
        with pytest.raises(ResultsError, match="another synth run"):
            synthesize(task, library, workers=1, out=out)
        with pytest.raises(ResultsError, match="another synth run"):
            ResultsFolder(out).open()
    with ResultsFolder(out):  # released
        assert (out / LOCK).is_file()


def test_the_store_holds_meta_and_file_hashes(tiny):
    task, library, out = tiny
    meta = read_meta(out)
    assert meta["task_sha256"] == task_hash(task_dict(task)) == task_hash(meta["task"])
    assert meta["library_sha256"] == library_hash(m.path for m in library)
    assert meta["format"] == 1 and meta["synth"]
    hashes = read_file_hashes(out)
    summary = read_summary(out)
    expected = {"summary.json"} | {
        f"survivors/{n}.{ext}" for n in summary["survivors"] for ext in ("urdf", "json")
    }
    assert set(hashes) == expected
    assert all(sha256_file(out / p) == h for p, h in hashes.items())


@pytest.mark.parametrize(
    ("damage", "phrase"),
    [
        ("truncate", "compositions.sqlite: not a synth store (database disk image is malformed)"),
        ("garbage", "compositions.sqlite: not a synth store (file is not a database)"),
        ("other-db", "compositions.sqlite: not a synth store (no compositions"),
        ("no-meta", "compositions.sqlite: has no meta and files tables"),
        ("summary-list", "summary.json: not a synth summary (a JSON object expected, got list)"),
        ("summary-key", "summary.json: task.dt: missing"),
        ("summary-type", "summary.json: survivors: must be list"),
        ("summary-bytes", "summary.json: not UTF-8"),
    ],
)
def test_damaged_stores_and_summaries_are_one_line(tmp_path, tiny, damage, phrase):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny[2], out)
    db, summary_path = out / "compositions.sqlite", out / "summary.json"
    summary = json.loads(summary_path.read_text())
    if damage == "truncate":
        db.write_bytes(db.read_bytes()[:1000])
    elif damage == "garbage":
        db.write_bytes(b"not sqlite " * 200)
    elif damage == "other-db":
        db.unlink()
        sqlite3.connect(db).execute("CREATE TABLE t (x)").connection.commit()
    elif damage == "no-meta":
        connection = sqlite3.connect(db)
        connection.executescript("DROP TABLE meta; DROP TABLE files;")
        connection.close()
    elif damage == "summary-list":
        summary_path.write_text("[]")
    elif damage == "summary-key":
        del summary["task"]["dt"]
        summary_path.write_text(json.dumps(summary))
    elif damage == "summary-type":
        summary["survivors"] = "all"
        summary_path.write_text(json.dumps(summary))
    else:
        summary_path.write_bytes(b"\xff\xfe{}")
    name = json.loads(json.dumps(summary)).get("survivors", ["B"])
    name = name[0] if isinstance(name, list) and name else "B-J1-L1-EE1"
    if damage == "no-meta":  # a store of an earlier synth: explain reads it, check cannot
        assert runner.invoke(app, ["explain", str(out), name]).exit_code == 0
    commands = [["check", str(out)]]
    if damage != "no-meta":
        commands.append(["explain", str(out), name])
    for command in commands:
        line = _one_error_line(runner.invoke(app, command))
        assert phrase in line, line
    if damage in ("truncate", "garbage", "other-db"):
        with pytest.raises(ResultsError, match="not a synth store"):
            list(read_records(out))
