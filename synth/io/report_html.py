"""``synth report``: one self-contained HTML file of a results folder.

Table II, the funnel chart (inline SVG), the survivors (ranked when the run ranked them)
and a 3D scene of the best survivors with path playback. Nothing is fetched: no server, no
network, no CDN; the page opens from disk.

The 3D scene is a small WebGL renderer written for this page (``report.js``, inlined): the
robots are drawn as their collision model (capsules and spheres), whose poses are computed
here in Python for every sample of every path (:mod:`synth.io.scene`) and embedded as JSON, with
the TCP traces and the closest pair at each sample. viser can also write a scene as one
page (``get_scene_serializer().as_html()``: its 0.8 MB client with a recording inlined), but
that is a page of its own, played as timed messages, and tied to one viser client build; this
scene is part of the report's page, indexed by path sample, and follows the report's controls.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from synth.io.report import table_rows
from synth.io.results import Record, StageSummary, read_records, read_summary, read_survivor
from synth.io.scene import (
    Motion,
    RobotScene,
    World,
    is_ranked,
    planner_title,
    ranked_survivors,
    stored_paths,
)
from synth.model.shapes import Box, Shape, Sphere

BEST = 10
"""Survivors shown in the 3D scene."""
DECIMALS = 4
"""Rounding of embedded coordinates [m] (0.1 mm)."""


def write_report(folder: Path | str, output: Path | str, *, best: int = BEST) -> Path:
    """Write the HTML report of a results folder; returns the file written."""
    folder, output = Path(folder), Path(output)
    output.write_text(report_html(folder, best=best), encoding="utf-8")
    return output


def report_html(folder: Path | str, *, best: int = BEST) -> str:
    """The report's HTML text."""
    folder = Path(folder)
    summary = read_summary(folder)
    rows = ranked_survivors(summary)
    records = {r.name: r for r in read_records(folder, passed=True)}
    documents = {
        row["name"]: _document(folder, row["name"], records, full=i < best)
        for i, row in enumerate(rows)
    }
    scene_data = {
        "world": _world_json(World.of(summary)),
        "robots": [
            _robot_json(folder, summary, row, documents[row["name"]]) for row in rows[:best]
        ],
    }
    task = summary["task"]
    order = "ranked" if is_ranked(summary) else "in index order"
    title = f"synth: task {task.get('name', '')!r}"
    sections = [
        f"<h1>{html.escape(title)}</h1>",
        _overview(summary),
        "<h2>Table II</h2>",
        _table_ii(summary),
        "<h2>The funnel</h2>",
        funnel_svg(summary),
        f"<h2>3D scene: the best {len(scene_data['robots'])} survivors</h2>",
        _scene_controls() if scene_data["robots"] else "<p>The run has no survivors.</p>",
        f"<h2>Survivors ({len(rows)}, {order})</h2>",
        _survivors_table(rows, documents, best, ranked=is_ranked(summary)),
    ]
    payload = json.dumps(scene_data, separators=(",", ":")).replace("</", "<\\/")
    script = resources.files("synth.io").joinpath("report.js").read_text(encoding="utf-8")
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(title)}</title>",
            f"<style>{STYLE}</style></head><body>",
            *sections,
            f'<script id="scene-data" type="application/json">{payload}</script>',
            f"<script>{script}</script>",
            "</body></html>",
        ]
    )


# ------------------------------------------------------------------ 3D data


def _document(
    folder: Path, name: str, records: Mapping[str, Record], *, full: bool
) -> Mapping[str, Any]:
    """A survivor's JSON (for the 3D scene), or its record's data (enough for the table and
    much smaller: no sampled paths)."""
    if full or name not in records:
        return read_survivor(folder, name)
    record = records[name]
    return {"name": name, "index": record.index, "dof": record.dof, **record.data}


def _round(values: Any) -> list[float]:
    rounded: list[float] = np.round(np.asarray(values, float).ravel(), DECIMALS).tolist()
    return rounded


def _parts(shape: Shape) -> list[dict[str, Any]]:
    """An obstacle as the renderer's unit meshes, each with its model matrix (column-major):
    a sphere; a box; a cylinder (the open tube from z = 0 to 1) and two flat spheres as its
    caps; a capsule (the tube and two spheres)."""

    def part(mesh: str, R: np.ndarray, scale: Sequence[float], at: np.ndarray) -> dict[str, Any]:
        M = np.eye(4)
        M[:3, :3] = R * np.asarray(scale)[None, :]
        M[:3, 3] = at
        return {"mesh": mesh, "m": _round(M.T)}

    c, R = np.asarray(shape.center, dtype=float), shape.rotation
    if isinstance(shape, Sphere):
        return [part("sphere", R, [shape.radius] * 3, c)]
    if isinstance(shape, Box):
        return [part("box", R, shape.size, c)]
    r, half, z = shape.radius, shape.length / 2, R[:, 2]
    flat = 1e-3 if shape.shape == "cylinder" else r
    return [
        part("cylinder", R, [r, r, shape.length], c - half * z),
        part("sphere", R, [r, r, flat], c - half * z),
        part("sphere", R, [r, r, flat], c + half * z),
    ]


def _world_json(world: World) -> dict[str, Any]:
    lower, upper = world.extent()
    return {
        "obstacles": [
            {"name": o.name, "shape": o.shape, "parts": _parts(o)} for o in world.obstacles
        ],
        "floor": world.floor.height if world.floor is not None else None,
        "targets": [
            {
                "name": t.name,
                "position": _round(t.position),
                "rotation": _round(t.rotation) if t.rotation is not None else None,
            }
            for t in world.targets
        ],
        "base": _round(world.T_world_base[:3, 3]),
        "lower": _round(lower),
        "upper": _round(upper),
    }


def _robot_json(
    folder: Path, summary: Mapping[str, Any], row: Mapping[str, Any], document: Mapping[str, Any]
) -> dict[str, Any]:
    name = row["name"]
    scene = RobotScene(folder, name, summary=summary)
    paths = stored_paths(document)
    key = next(iter(paths))
    motion: Motion = scene.motion(paths[key], key)
    used = sorted({int(p) for p in motion.pair if p >= 0})
    return {
        "name": name,
        "rank": row.get("rank"),
        "planner": planner_title(key),
        "bodies": [
            {"label": b.label, "kind": b.kind, "shape": b.shape, "radius": b.radius}
            for b in scene.bodies
        ],
        "times": _round(motion.times),
        "segments": _round(motion.segments),
        "tcp": _round(motion.tcp),
        "clearance": [
            round(float(d), DECIMALS) if math.isfinite(d) else None for d in motion.clearance
        ],
        "closest": _round(motion.closest),
        "pair": [used.index(int(p)) if p >= 0 else -1 for p in motion.pair],
        "pairs": [list(scene.pair_label(p)) for p in used],
        "others": {
            planner_title(k): _round(scene.motion(w, k).tcp) for k, w in paths.items() if k != key
        },
    }


# ------------------------------------------------------------------ tables and chart


def _size(obstacle: Mapping[str, Any]) -> str:
    """E.g. 'r = 0.3 m' for a sphere, 'box 1.2 x 0.8 x 0.05 m'."""
    kind = obstacle.get("shape", "sphere")
    if kind == "sphere":
        return f"r = {obstacle['radius']:g} m"
    if kind == "box":
        return "box " + " x ".join(f"{v:g}" for v in obstacle["size"]) + " m"
    return f"{kind} r = {obstacle['radius']:g} m, length {obstacle['length']:g} m"


def _overview(summary: Mapping[str, Any]) -> str:
    task = summary["task"]
    obstacles = ", ".join(
        f"{html.escape(o.get('name') or 'obstacle')} ({_size(o)})"
        for o in task.get("obstacles", [])
    )
    if task.get("floor"):
        obstacles += f"{', ' if obstacles else ''}the floor at z = {task['floor']['height']:g} m"
    items = [
        f"library <b>{html.escape(summary['library']['name'])}</b>, "
        f"{summary['total']} compositions ({task['min_dof']} to {task['max_dof']} DOF)",
        f"start {task['start']['position']} m, "
        + "".join(f"then {w['position']} m, " for w in task.get("via", []))
        + f"goal {task['goal']['position']} m, "
        f"payload force {task['force']} N",
        f"obstacles: {obstacles or 'none'}",
        f"{len(summary.get('survivors', []))} survivor(s); {summary.get('workers', '?')} "
        f"worker(s) on {summary.get('cores', '?')} core(s), synth {summary.get('synth', '?')}"
        + ("; <b>the run was interrupted</b>" if summary.get("interrupted") else ""),
    ]
    return "<ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>"


def _stages(summary: Mapping[str, Any]) -> list[StageSummary]:
    return [
        StageSummary(s["name"], s["remaining"], s["seconds"], s["stage_seconds"], s["entered"])
        for s in summary["stages"]
    ]


def _table_ii(summary: Mapping[str, Any]) -> str:
    header, rows = table_rows(_stages(summary), summary["total"], paper=bool(summary.get("paper")))
    return html_table(header, rows, table_id="table-ii")


def html_table(header: Sequence[str], rows: Sequence[Sequence[Any]], *, table_id: str = "") -> str:
    """An HTML table; cells are escaped, numbers right-aligned."""

    def cell(tag: str, value: Any) -> str:
        text = "" if value is None else str(value)
        numeric = text.replace(".", "", 1).replace("-", "", 1).rstrip("x").isdigit()
        return f"<{tag}{' class=n' if numeric else ''}>{html.escape(text)}</{tag}>"

    head = "".join(cell("th", h) for h in header)
    body = "".join("<tr>" + "".join(cell("td", c) for c in row) + "</tr>" for row in rows)
    ident = f' id="{table_id}"' if table_id else ""
    return f"<table{ident}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def funnel_svg(summary: Mapping[str, Any], width: int = 720, height: int = 300) -> str:
    """The compositions left after each stage as a bar chart (log scale), with the paper's
    counts beside them for the paper's task, as inline SVG."""
    names = ["total", *(s["name"] for s in summary["stages"])]
    counts = [summary["total"], *(s["remaining"] for s in summary["stages"])]
    paper = summary.get("paper")
    reference: list[int | None] = []
    if paper:
        known = {s["name"]: s["remaining"] for s in paper["stages"]}
        reference = [paper["total"], *(known.get(n) for n in names[1:])]
    top = math.log10(max(max(counts), 1) * 1.5)
    left, bottom, plot_h = 50, 40, height - 70
    slot = (width - left - 10) / max(len(names), 1)
    bar = slot * (0.38 if paper else 0.7)

    def y(v: float) -> float:
        return bottom - 10 + plot_h - plot_h * (math.log10(max(v, 1)) / top if v > 0 else 0)

    parts = [
        f'<svg id="funnel" xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11">'
    ]
    for power in range(0, int(top) + 1):
        yy = y(10**power)
        parts.append(
            f'<line x1="{left}" x2="{width - 10}" y1="{yy:.1f}" y2="{yy:.1f}" stroke="#ddd"/>'
            f'<text x="{left - 4}" y="{yy + 4:.1f}" text-anchor="end">1e{power}</text>'
        )
    for i, name in enumerate(names):
        x0 = left + i * slot + (slot - (2 * bar if paper else bar)) / 2
        series: list[tuple[int | None, str]] = [(counts[i], "#1f77b4")]
        if paper:
            series.append((reference[i], "#ff7f0e"))
        for j, (value, color) in enumerate(series):
            if value is None:
                continue
            x = x0 + j * bar
            parts.append(
                f'<rect x="{x:.1f}" y="{y(value):.1f}" width="{bar:.1f}" '
                f'height="{y(0) - y(value):.1f}" fill="{color}"><title>{value}</title></rect>'
                f'<text x="{x + bar / 2:.1f}" y="{y(value) - 3:.1f}" text-anchor="middle">'
                f"{value}</text>"
            )
        parts.append(
            f'<text x="{left + (i + 0.5) * slot:.1f}" y="{height - 12}" text-anchor="middle">'
            f"{html.escape(name)}</text>"
        )
    legend = [("synth", "#1f77b4")] + ([("seed paper", "#ff7f0e")] if paper else [])
    for j, (label, color) in enumerate(legend):
        parts.append(
            f'<rect x="{width - 120}" y="{8 + 16 * j}" width="10" height="10" fill="{color}"/>'
            f'<text x="{width - 105}" y="{17 + 16 * j}">{label}</text>'
        )
    parts.append("</svg>")
    return "".join(parts)


def _survivors_table(
    rows: Sequence[Mapping[str, Any]],
    documents: Mapping[str, Mapping[str, Any]],
    best: int,
    *,
    ranked: bool,
) -> str:
    terms = [k for k in (rows[0] if rows else {}) if k not in ("name", "index", "rank")]
    header = [
        "rank" if ranked else "#",
        "composition",
        "DOF",
        "k",
        "TCP path [m]",
        "turning [rad]",
        "min clearance [m]",
        "planners",
        *terms,
        "in 3D",
    ]
    body = []
    for position, row in enumerate(rows):
        document = documents[row["name"]]
        planned = document.get("obstacles") or {}
        check = planned.get("fine_check") or {}
        planners = ", ".join(planner_title(k) for k in stored_paths(document))
        body.append(
            [
                row.get("rank", position + 1),
                row["name"],
                document.get("dof", ""),
                document.get("index", ""),
                _number(planned.get("path_length")),
                _number(planned.get("turning")),
                _number(check.get("min_clearance")),
                planners,
                *(_number(row.get(t)) for t in terms),
                "yes" if position < best else "",
            ]
        )
    return html_table(header, body, table_id="survivors")


def _number(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:.0f}"
    return str(value)


def _scene_controls() -> str:
    return (
        '<div id="viewer"><canvas id="scene" width="960" height="560"></canvas>'
        '<div id="controls"><label>survivor <select id="robot"></select></label> '
        '<button id="play" type="button">play</button> '
        '<input id="time" type="range" min="0" max="0" value="0" step="1"> '
        '<span id="clock"></span></div>'
        '<div id="status"></div>'
        '<p class="hint">Drag to turn, wheel to zoom. Capsules and spheres are the collision '
        "model; red line: the closest pair at this time; thin lines: the TCP traces (grey: "
        "other planners' paths).</p></div>"
    )


STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1000px; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border-bottom: 1px solid #ddd; padding: 0.25em 0.6em; text-align: left; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
#scene { border: 1px solid #ccc; background: #f4f5f7; width: 960px; height: 560px; }
#controls { margin: 0.4em 0; } #time { width: 420px; vertical-align: middle; }
#status { font-size: 0.9em; min-height: 1.2em; } .hint { color: #666; font-size: 0.85em; }
"""
