"""Resuming a run: killed at a random moment (SIGKILL) or interrupted, then continued, it
equals an uninterrupted run; a store made for another task is refused; the folder's lock."""

from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.exceptions import ResultsError
from synth.funnel.synthesis import synthesize
from synth.io.folder import ResultsFolder
from synth.io.results import DATABASE, read_summary
from synth.model.library import load_library
from tests.utils import SMALL_TASK, small_task, without_seconds

PROPOSED = {'method = "both"': 'method = "proposed"'}
BLOCK = 64


def verdicts(folder: Path) -> list[tuple]:
    """Every composition's verdict and findings (timings removed), in index order."""
    rows = sqlite3.connect(folder / DATABASE).execute(
        "SELECT idx, name, stage, passed, reason, data FROM compositions ORDER BY idx"
    )
    return [(*row[:5], without_seconds(json.loads(row[5]))) for row in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, in this process."""
    out = tmp_path_factory.mktemp("reference")
    synthesize(small_task(**PROPOSED), load_library(), workers=1, out=out, block_size=BLOCK)
    return out


RUN = """
import sys
from synth.funnel.synthesis import synthesize
from synth.model.library import load_library
from synth.model.task import Task
task = Task.load(sys.argv[1])
synthesize(task, load_library(), workers=2, out=sys.argv[2], block_size={block})
"""


def test_killed_at_a_random_moment_and_resumed_equals_the_uninterrupted_run(tmp_path, reference):
    text = SMALL_TASK.replace('method = "both"', 'method = "proposed"')
    task_file = tmp_path / "small.toml"
    task_file.write_text(text)
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-c", RUN.format(block=BLOCK), str(task_file), str(out)],
        cwd=Path(__file__).parents[1],
    )
    db = out / DATABASE
    threshold = random.Random().randint(1, 500)  # kill once this many are decided (of 516)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and process.poll() is None:
        try:
            count = sqlite3.connect(db).execute("SELECT count(*) FROM compositions").fetchone()
            if count[0] >= threshold:
                break
        except sqlite3.Error:
            pass
        time.sleep(0.01)
    os.kill(process.pid, signal.SIGKILL)
    assert process.wait() == -signal.SIGKILL, "the run ended before it was killed"
    decided = sqlite3.connect(db).execute("SELECT count(*) FROM compositions").fetchone()[0]
    print(f"killed at {decided} decided compositions (threshold {threshold})")
    result = CliRunner().invoke(app, ["run", str(task_file), "--resume", str(out), "-q", "-w", "1"])
    assert result.exit_code == 0, result.output
    assert verdicts(out) == verdicts(reference)  # none lost, none decided twice, the same
    assert read_summary(out)["survivors"] == read_summary(reference)["survivors"]
    left = sqlite3.connect(db).execute("SELECT count(*) FROM pending").fetchone()[0]
    assert left == 0


def test_interrupted_with_two_workers_and_resumed_equals_the_uninterrupted_run(tmp_path, reference):
    calls = 0

    def progress(stage: str, done: int, total: int) -> None:
        nonlocal calls
        calls += 1
        if stage == "path" and done > 0:
            raise KeyboardInterrupt

    task = small_task(**PROPOSED)
    first = synthesize(
        task, load_library(), workers=2, out=tmp_path, progress=progress, block_size=BLOCK
    )
    assert first.interrupted and [s.name for s in first.stages][-1] == "static"
    part = len(verdicts(tmp_path))
    resumed = synthesize(task, load_library(), workers=2, out=tmp_path, resume=True)
    assert not resumed.interrupted and part < resumed.total == len(resumed.records)
    assert verdicts(tmp_path) == verdicts(reference)
    assert [(s.name, s.entered, s.remaining) for s in resumed.stages] == [
        (s["name"], s["entered"], s["remaining"]) for s in read_summary(reference)["stages"]
    ]


def test_resuming_a_finished_run_redoes_nothing(tmp_path, reference):
    task = small_task(**PROPOSED)
    synthesize(task, load_library(), workers=1, out=tmp_path, block_size=BLOCK)
    before = verdicts(tmp_path)
    again = synthesize(task, load_library(), workers=1, out=tmp_path, resume=True)
    assert (
        verdicts(tmp_path) == before and again.survivor_names == read_summary(tmp_path)["survivors"]
    )


def test_a_store_made_for_another_task_is_one_line(tmp_path, reference):
    task_file = tmp_path / "other.toml"
    task_file.write_text(SMALL_TASK.replace("seed = 3", "seed = 4"))
    result = CliRunner().invoke(
        app, ["run", str(task_file), "--resume", str(reference), "-q", "--planner", "proposed"]
    )
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "made for another task ('small'" in lines[0], result.output
    with pytest.raises(ResultsError, match="another library"):
        from tests.utils import small_library

        synthesize(
            small_task(**PROPOSED),
            small_library(tmp_path / "lib"),
            out=reference,
            resume=True,
        )


def test_resume_of_nothing_is_one_line(tmp_path):
    result = CliRunner().invoke(app, ["run", "--resume", str(tmp_path / "none"), "-q"])
    assert result.exit_code == 1 and len(result.output.strip().splitlines()) == 1
    assert "nothing to resume" in result.output and not (tmp_path / "none").exists()


def test_a_second_run_on_the_same_folder_is_refused_in_one_line(tmp_path, reference):
    task_file = tmp_path / "small.toml"
    task_file.write_text(SMALL_TASK)
    for option, folder in (("--out", tmp_path / "busy"), ("--resume", reference)):
        holder = ResultsFolder(folder).open(keep_store=option == "--resume")  # a run's lock
        try:
            result = CliRunner().invoke(
                app, ["run", str(task_file), "-q", "--planner", "proposed", option, str(folder)]
            )
        finally:
            holder.release()
        assert result.exit_code == 1, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and "another synth run (pid" in lines[0], result.output
    assert verdicts(reference)  # the refused run changed nothing
