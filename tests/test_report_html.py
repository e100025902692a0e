"""The HTML report: self-contained, Table II, the funnel, the survivors, the embedded scene."""

from __future__ import annotations

import json
import re
import shutil
from html.parser import HTMLParser

import numpy as np
from typer.testing import CliRunner

from synth.cli import app
from synth.io.report_html import report_html
from synth.io.results import read_summary, read_survivor
from synth.io.scene import RobotScene


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.rows: dict[str, list[list[str]]] = {}
        self._table: str | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "table":
            self._table = dict(attrs).get("id") or ""
            self.rows[self._table] = []
        elif tag == "tr" and self._table is not None:
            self.rows[self._table].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._table is not None:
            self.rows[self._table][-1].append("".join(self._cell))
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(text: str) -> _Collect:
    parser = _Collect()
    parser.feed(text)
    return parser


def _scene(text: str) -> dict:
    match = re.search(r'<script id="scene-data" type="application/json">(.*?)</script>', text, re.S)
    assert match
    return json.loads(match.group(1))


def test_report_is_self_contained_with_tables(small_results):
    text = report_html(small_results)
    page = _parse(text)
    for tag, attrs in page.tags:  # nothing is loaded from anywhere
        assert tag not in ("link", "iframe", "img"), tag
        assert "src" not in attrs or tag != "script", attrs
    assert "http://" not in text.replace("http://www.w3.org/2000/svg", "")
    assert "https://" not in text
    summary = read_summary(small_results)
    table = page.rows["table-ii"]
    assert table[1][:2] == ["compositions (eq. 2)", str(summary["total"])]
    assert [row[1] for row in table[2:]] == [str(s["remaining"]) for s in summary["stages"]]
    survivors = page.rows["survivors"]
    order = (
        [r["name"] for r in summary["ranking"]] if summary.get("ranking") else summary["survivors"]
    )
    assert sorted(order) == sorted(summary["survivors"])
    assert [row[1] for row in survivors[1:]] == order
    assert text.count("<rect") >= len(summary["stages"]) + 1  # a bar per count


def test_embedded_scene_matches_the_scene_module(small_results):
    text = report_html(small_results, best=3)
    data = _scene(text)
    summary = read_summary(small_results)
    order = (
        [r["name"] for r in summary["ranking"]] if summary.get("ranking") else summary["survivors"]
    )
    assert [r["name"] for r in data["robots"]] == order[:3]
    robot = data["robots"][0]
    scene = RobotScene(small_results, robot["name"], summary=summary)
    document = read_survivor(small_results, robot["name"])
    motion = scene.motion(document["obstacles"]["waypoints"], "obstacles")
    segments = np.asarray(robot["segments"]).reshape(motion.segments.shape)
    assert np.abs(segments - motion.segments).max() <= 0.5e-4 + 1e-12  # rounded to 0.1 mm
    assert len(robot["times"]) == len(motion.times) and len(robot["bodies"]) == len(scene.bodies)
    assert np.allclose(robot["clearance"], motion.clearance, atol=0.6e-4)
    both = [r for r in data["robots"] if r["others"]]
    assert all(list(r["others"]) == ["TS-RRT"] for r in both)


def test_ranked_survivors_come_in_ranking_order(small_results, tmp_path):
    folder = tmp_path / "ranked"
    shutil.copytree(small_results, folder)
    summary = json.loads((folder / "summary.json").read_text())
    order = list(reversed(summary["survivors"]))
    summary["ranking"] = [{"name": n, "rank": i + 1, "mass": 10.0 + i} for i, n in enumerate(order)]
    (folder / "summary.json").write_text(json.dumps(summary))
    text = report_html(folder, best=2)
    rows = _parse(text).rows["survivors"]
    assert rows[0][0] == "rank" and "mass" in rows[0]
    assert [row[1] for row in rows[1:]] == order
    assert [r["name"] for r in _scene(text)["robots"]] == order[:2]
    assert "ranked" in text


def test_report_command(small_results, tmp_path):
    out = tmp_path / "r.html"
    result = CliRunner().invoke(app, ["report", str(small_results), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert f"wrote {out}" in result.output and out.read_text().startswith("<!DOCTYPE html>")


def test_report_and_view_of_a_missing_folder_are_one_line(tmp_path):
    for command in ("report", "view"):
        result = CliRunner().invoke(app, [command, str(tmp_path / "nothing")])
        assert result.exit_code == 1
        assert result.output.startswith("error: ") and result.output.count("\n") == 1
