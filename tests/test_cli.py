"""The command line, through typer's CliRunner: output, files, and one-line errors."""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from typer.testing import CliRunner

from synth.cli import app
from synth.io.results import read_summary
from tests.utils import SMALL_TASK, small_library, yourdfpy_tcp

runner = CliRunner()


def _run(*args: str):
    return runner.invoke(app, list(args))


def test_count_prints_18660():
    result = _run("count")
    assert result.exit_code == 0
    assert result.output.splitlines()[-1].split() == ["total", "18660"]
    assert "6             15552" in result.output


def test_modules_table():
    result = _run("modules")
    assert result.exit_code == 0
    for name in ("B", "J1", "J2", "L1", "L2", "L3", "EE1", "EE2"):
        assert f"\n{name} " in result.output
    assert "80 N m" in result.output and "[0, 0.2] m" in result.output


def test_list_with_offset():
    result = _run("list", "--limit", "2", "--offset", "17")
    assert result.exit_code == 0
    assert result.output.splitlines() == ["18\t3\tB-J1-L1-J1-L3-EE2", "19\t3\tB-J1-L1-J2-L1-EE1"]


def test_export_loads_in_pinocchio_and_yourdfpy_with_matching_fk(tmp_path):
    target = tmp_path / "r.urdf"
    result = _run("export", "B-J1-L1-J1-L3-EE2", "-o", str(target))
    assert result.exit_code == 0, result.output
    text = target.read_text()
    model = pin.buildModelFromXML(text)
    data = model.createData()
    robot = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False)
    q = np.array([0.4, -1.1, 0.05])
    pin.framesForwardKinematics(model, data, q)
    names = [model.names[j] for j in range(1, model.njoints)]
    assert names == robot.actuated_joint_names
    assert np.allclose(data.oMf[model.getFrameId("tcp")].homogeneous, yourdfpy_tcp(text, names, q))


def test_export_many_into_a_folder(tmp_path):
    result = _run("export", "--dir", str(tmp_path), "--indices", "1:12", "B-J2-L3-J1-L1-EE1")
    assert result.exit_code == 0, result.output
    assert len(list(tmp_path.glob("*.urdf"))) == 13


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (("export", "B-J1-L9-EE1", "-o", "x.urdf"), "unknown module 'L9'"),
        (("export", "--indices", "one:two", "--dir", "d"), "--indices 'one:two'"),
        (("count", "--library", "/nonexistent/folder"), "not a folder"),
        (("run", "/nonexistent/task.toml"), "the task file cannot be read"),
        (("run", "--planner", "astar", "--out", "x"), "unknown planner 'astar'"),
    ],
)
def test_errors_are_one_line_and_exit_1(tmp_path, args, phrase):
    result = runner.invoke(app, list(args), catch_exceptions=False)
    assert result.exit_code == 1
    lines = [line for line in result.output.splitlines() if line]
    assert len(lines) == 1 and lines[0].startswith("error: ") and phrase in lines[0], result.output


def test_malformed_module_file_is_one_line(tmp_path):
    folder = tmp_path / "lib"
    small_library(folder, ("B", "J1", "L1", "EE1"))
    (folder / "J1.xml").write_text(
        (folder / "J1.xml").read_text().replace('effort="80"', 'effort="-1"')
    )
    result = runner.invoke(app, ["modules", "--library", str(folder)], catch_exceptions=False)
    assert result.exit_code == 1
    assert result.output.count("\n") == 1
    assert (
        "J1.xml:" in result.output and "<limit>" in result.output and "must be > 0" in result.output
    )


def test_usage_errors_name_the_option():
    result = runner.invoke(app, ["list", "--limit", "many"])
    assert result.exit_code == 2
    assert "--limit" in result.output


def test_task_write_and_check(tmp_path):
    path = tmp_path / "t.toml"
    assert _run("task", "--write", str(path)).exit_code == 0
    result = _run("task", str(path))
    assert result.exit_code == 0 and "start [1.5, 1.5, 2.0]" in result.output


def test_task_list_and_write_a_built_in_task_by_name(tmp_path):
    from synth.model.task import Task

    listed = _run("task", "--list")
    assert listed.exit_code == 0 and "paper" in listed.output and "pick-place" in listed.output
    path = tmp_path / "pp.toml"
    assert _run("task", "--write", str(path), "--name", "pick-place").exit_code == 0
    assert Task.load(path) == Task.built_in("pick-place")
    assert Task.built_in("pick-place").floor is not None
    wrong = _run("task", "--name", "pick")
    assert wrong.exit_code == 1 and "valid: paper, pick-place" in wrong.output


def test_run_a_built_in_task_by_name(tmp_path):
    library = tmp_path / "lib"
    small_library(library, ("B", "J1", "L3", "EE1"))
    out = tmp_path / "results"
    args = ("run", "--task", "pick-place", "--library", str(library), "--out", str(out))
    result = _run(*args, "--planner", "proposed", "--workers", "1", "--quiet")
    assert result.exit_code == 0, result.output
    summary = read_summary(out)
    assert summary["task"]["name"] == "pick-place" and summary["task"]["floor"] == {"height": 0.0}
    assert "generation: kinematics" in result.output
    both = _run("run", str(tmp_path / "x.toml"), "--task", "paper", "--out", str(out))
    assert both.exit_code == 1 and "not both" in both.output


def test_run_end_to_end_on_a_small_library(tmp_path):
    task = tmp_path / "task.toml"
    task.write_text(SMALL_TASK.replace("rrt_max_nodes = 150", "rrt_max_nodes = 60"))
    library = tmp_path / "lib"
    small_library(library, ("B", "J1", "J2", "L1", "L3", "EE1", "EE2"))
    out = tmp_path / "results"
    result = runner.invoke(
        app,
        [
            "run",
            str(task),
            "--library",
            str(library),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.output
    assert "generation: length" in result.output and "with obstacles: TS-RRT" in result.output
    assert "with obstacles: cascade (proposed planner, OMPL RRTConnect)" in result.output
    assert "with obstacles: solved by any" in result.output
    assert "obstacles stage planner" in result.output  # the per-planner table
    summary = read_summary(out)
    assert summary["planners"]["order"] == ["proposed", "rrtconnect"]
    assert summary["library"]["name"] == "lib"
    assert f"{len(summary['survivors'])} survivor(s)" in result.output
    top = [r["name"] for r in summary["ranking"][:5]]
    assert f"top {len(top)} by modules, then path_length, then index:" in result.output
    assert [line.split()[2] for line in result.output.splitlines() if line[:2] == "1 "] == top[:1]
    assert summary["survivors"], "the small task should leave survivors"
    name = summary["survivors"][0]

    explained = _run("explain", str(out), name)
    assert explained.exit_code == 0 and "passed every stage" in explained.output
    assert "obstacles: cascade of " in explained.output and "1. proposed (" in explained.output
    rejected = next(iter(summary["stages"]))  # reach rejects a few
    assert rejected["name"] == "reach"
    short = _run("explain", str(out), "B-J1-L1-EE1")
    assert short.exit_code == 0 and "rejected at stage reach" in short.output

    checked = _run("check", str(out))
    assert checked.exit_code == 0, checked.output
    assert "pass the re-check" in checked.output

    figure = tmp_path / "fig.png"
    plotted = _run("plot", str(out), name, "-o", str(figure))
    assert plotted.exit_code == 0, plotted.output
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000
    funnel = tmp_path / "funnel.png"
    assert _run("plot", str(out), "-o", str(funnel)).exit_code == 0
    assert funnel.stat().st_size > 5_000
    missing = runner.invoke(app, ["plot", str(out), "B-J1-L1-EE1", "-o", str(figure)])
    assert missing.exit_code == 1 and "is not a survivor" in missing.output
