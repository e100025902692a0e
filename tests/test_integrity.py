"""synth check detects tampering: each stored field changed gives exit 1 naming file and field."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.funnel.synthesis import synthesize
from synth.io.integrity import differences, verify_results
from tests.utils import small_library, small_task

runner = CliRunner()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("integrity")
    library = small_library(root / "lib", ("B", "J1", "J2", "L1", "L3", "EE1"))
    task = small_task(**{'method = "both"': 'method = "proposed"'})
    out = root / "results"
    assert synthesize(task, library, workers=1, out=out, block_size=64).survivors
    return out


def _edit_json(path, change):
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data, indent=1))


def _survivor(copy):
    return json.loads((copy / "summary.json").read_text())["survivors"][0]


def _shift_first(values, by=0.1):
    values[0] = values[0] + by


TAMPERINGS = {
    "q_goal": lambda d: _shift_first(d["q_goal"]),
    "q_start": lambda d: _shift_first(d["q_start"]),
    "path.q": lambda d: _shift_first(d["path"]["q"][len(d["path"]["q"]) // 2], 1e-3),
    "path.times": lambda d: d["path"]["times"].__setitem__(3, d["path"]["times"][3] + 1e-4),
    "path.waypoints": lambda d: _shift_first(d["path"]["waypoints"][-1], 0.05),
    "ik_solutions.start": lambda d: _shift_first(d["ik_solutions"]["start"][0], 0.1),
    "ik_solutions.goal": lambda d: d["ik_solutions"]["goal"].append(d["ik_solutions"]["goal"][0]),
}


@pytest.mark.parametrize("field", sorted(TAMPERINGS))
def test_a_tampered_sample_is_named(folder, tmp_path, field):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    name = _survivor(copy)
    _edit_json(copy / "survivors" / f"{name}.json", TAMPERINGS[field])
    result = runner.invoke(app, ["check", str(copy)])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert re.search(rf"survivors/{re.escape(name)}\.json: {re.escape(field)}\b", result.output), (
        result.output
    )


@pytest.mark.parametrize(
    ("tamper", "phrase"),
    [
        ("effort", "<limit effort>: 80000.0 differs from the library's 80"),
        ("lower", "<limit lower>"),
        ("payload", "summary.json: task.force[2]: differs from the task in compositions.sqlite"),
        ("check_factor", "summary.json: task.planner.check_factor: differs"),
        ("dropped", "summary.json: survivors: differs from compositions.sqlite"),
        ("urdf-hash", ".urdf: sha256 differs"),
        ("deleted", ".json: missing (the run wrote it)"),
    ],
)
def test_tampered_files_are_named(folder, tmp_path, tamper, phrase):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    name = _survivor(copy)
    urdf = copy / "survivors" / f"{name}.urdf"
    if tamper == "effort":
        urdf.write_text(urdf.read_text().replace('effort="80"', 'effort="80000"'))
    elif tamper == "lower":
        urdf.write_text(urdf.read_text().replace('lower="-3.14159', 'lower="-9.14159'))
    elif tamper == "urdf-hash":
        urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")
    elif tamper == "deleted":
        (copy / "survivors" / f"{name}.json").unlink()
    else:

        def change(summary):
            if tamper == "payload":
                summary["task"]["force"] = [0.0, 0.0, 0.0]
            elif tamper == "check_factor":
                summary["task"]["planner"]["check_factor"] = 0
            else:
                summary["survivors"].remove(name)

        _edit_json(copy / "summary.json", change)
    result = runner.invoke(app, ["check", str(copy)])
    assert result.exit_code == 1 and "Traceback" not in result.output, result.output
    assert phrase in result.output, result.output


def test_an_untouched_folder_has_no_differences(folder):
    assert verify_results(folder) == []


def test_differences_names_nested_fields():
    a = {"x": [1.0, {"y": 2}], "z": True}
    assert differences(a, {"x": [1.0, {"y": 2}], "z": True}) == []
    assert differences(a, {"x": [1.0, {"y": 3}], "z": True}) == ["x[1].y"]
    assert differences(a, {"x": [1.0], "z": 1}) == ["x", "z"]
