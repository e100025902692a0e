"""Reports: the Table II analogue of a run, beside the seed paper's figures."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from synth.io.results import Record, StageSummary

PLANNER_LABELS = {
    "proposed": "proposed planner",
    "rrtconnect": "OMPL RRTConnect",
    "bitstar": "OMPL BIT*",
    "rrt": "TS-RRT",
}

PAPER_TOTAL = 18660
PAPER_TABLE_II: tuple[tuple[str, str, int, float], ...] = (
    ("reach", "generation: length", 18576, 3.2),
    ("kinematics", "generation: kinematics", 247, 736.0),
    ("static", "generation: static", 152, 749.0),
    ("path", "obstacle-free path (kinematics, static)", 60, 809.0),
    ("obstacles", "with obstacles: proposed planner", 44, 983.0),
    ("obstacles:rrt", "with obstacles: TS-RRT", 28, 8584.0),
)
"""Table II of the seed paper (MATLAB R2015b, i7-4712 2.3 GHz, cumulative times). Its two
obstacle-free path rows (kinematics 152 / 751 s, static 60 / 809 s) are one stage here."""

TITLES = {name: title for name, title, _, _ in PAPER_TABLE_II}


def paper_reference() -> dict[str, Any]:
    """The paper's Table II as JSON-ready data."""
    return {
        "total": PAPER_TOTAL,
        "stages": [{"name": n, "remaining": r, "seconds": s} for n, _, r, s in PAPER_TABLE_II],
        "path_rows": [
            {"name": "path:kinematics", "remaining": 152, "seconds": 751.0},
            {"name": "path:static", "remaining": 60, "seconds": 809.0},
        ],
    }


def planner_tally(records: Iterable[Record]) -> dict[str, Any]:
    """Per planner of the obstacles stage's cascade: compositions it was tried on, solved, and
    the seconds it spent (summed over compositions, in the workers), on all and on those no
    planner of the cascade solved; plus the cascade's and TS-RRT's counts and their union.
    Empty when the obstacles stage did not run a cascade."""
    planners: dict[str, dict[str, float]] = {}
    cascade = rrt = either = 0
    ran = False
    order: list[str] = []
    for record in records:
        entry = record.data.get("obstacles")
        baseline = record.data.get("obstacles:rrt")
        rrt_ok = isinstance(baseline, dict) and bool(baseline.get("passed"))
        rrt += rrt_ok
        if not isinstance(entry, dict) or entry.get("planner") != "cascade":
            continue
        ran = True
        order = order or list(entry.get("order", []))
        solved = entry.get("solved_by") is not None
        cascade += solved
        either += solved or rrt_ok
        for step in entry.get("steps", []):
            tally = planners.setdefault(
                step["planner"], {"tried": 0, "solved": 0, "seconds": 0.0, "unsolved_seconds": 0.0}
            )
            tally["tried"] += 1
            tally["solved"] += bool(step["ok"])
            tally["seconds"] += float(step.get("seconds", 0.0))
            if not solved:
                tally["unsolved_seconds"] += float(step.get("seconds", 0.0))
    if not ran:
        return {}
    rounded = {
        name: {k: round(v, 3) if isinstance(v, float) else v for k, v in t.items()}
        for name, t in planners.items()
    }
    return {"order": order, "planners": rounded, "cascade": cascade, "rrt": rrt, "any": either}


def table_rows(
    stages: Sequence[StageSummary],
    total: int,
    *,
    paper: bool,
    planners: Mapping[str, Any] | None = None,
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table II analogue (strings, ready to print).

    With a cascade's ``planners`` tally (:func:`planner_tally`), the obstacles stage shows the
    paper's planner alone (its count; its time is not separable from the stage's), the cascade,
    TS-RRT and "solved by any" (cascade or TS-RRT)."""
    header = ["stage", "left", "time [s]", "stage [s]"]
    if paper:
        header += ["paper: left", "paper: time [s]", "speed-up"]
    reference = {n: (r, s) for n, _, r, s in PAPER_TABLE_II}
    rows = [["compositions (eq. 2)", str(total), "", ""] + (["18660", "", ""] if paper else [])]

    def row(title: str, left: int, at: str, own: str, name: str, seconds: float) -> list[str]:
        cells = [title, str(left), at, own]
        if paper:
            ref = reference.get(name)
            if ref is None:
                cells += ["", "", ""]
            else:
                speedup = f"{ref[1] / seconds:.0f}x" if seconds > 0 else ""
                cells += [str(ref[0]), f"{ref[1]:g}", speedup]
        return cells

    tally = planners or {}
    for s in stages:
        title = TITLES.get(s.name, s.name)
        at, own = f"{s.seconds:.2f}", f"{s.stage_seconds:.2f}"
        if s.name == "obstacles" and tally:
            proposed = tally["planners"].get("proposed")
            if proposed is not None:
                rows.append(row(TITLES["obstacles"], proposed["solved"], "", "", "obstacles", 0.0))
            order = ", ".join(PLANNER_LABELS.get(p, p) for p in tally["order"])
            rows.append(row(f"with obstacles: cascade ({order})", s.remaining, at, own, "-", 0))
            continue
        if s.name == "obstacles" and not paper:
            title = "with obstacles"
        rows.append(row(title, s.remaining, at, own, s.name, s.seconds))
    if tally and any(s.name == "obstacles:rrt" for s in stages):
        rows.append(row("with obstacles: solved by any", tally["any"], "", "", "-", 0.0))
    return header, rows


def planner_table(planners: Mapping[str, Any]) -> str:
    """The cascade's planners: compositions tried and solved, and their seconds."""
    if not planners:
        return ""
    header = ["obstacles stage planner", "tried", "solved", "seconds", "on unsolved [s]"]
    rows = [
        [
            PLANNER_LABELS.get(name, name),
            str(t["tried"]),
            str(t["solved"]),
            f"{t['seconds']:.2f}",
            f"{t['unsolved_seconds']:.2f}",
        ]
        for name, t in planners["planners"].items()
    ]
    return format_table(header, rows)


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table with aligned columns (numbers right-aligned)."""
    widths = [max(len(str(c)) for c in column) for column in zip(header, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        out = []
        for i, (cell, width) in enumerate(zip(cells, widths, strict=True)):
            out.append(cell.ljust(width) if i == 0 else cell.rjust(width))
        return "  ".join(out).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), rule, *(line(r) for r in rows)])


def table_ii(
    stages: Sequence[StageSummary],
    total: int,
    *,
    paper: bool,
    planners: Mapping[str, Any] | None = None,
) -> str:
    """The Table II analogue as text (see :func:`table_rows`)."""
    return format_table(*table_rows(stages, total, paper=paper, planners=planners))


def planner_comparison(result: Any) -> str:
    """Path length and smoothness of both planners on the compositions both solved."""
    both = []
    for record in result.planner_records():
        a, b = record.data.get("obstacles"), record.data.get("obstacles:rrt")
        if (
            isinstance(a, dict)
            and isinstance(b, dict)
            and a.get("solved_by", "proposed") == "proposed"
            and "path_length" in a
            and "path_length" in b
        ):
            both.append((a, b))
    if not both:
        return ""

    def mean(key: str, i: int) -> float:
        return sum(pair[i][key] for pair in both) / len(both)

    rows = [
        ["proposed planner", f"{mean('path_length', 0):.3f}", f"{mean('turning', 0):.2f}"],
        ["TS-RRT", f"{mean('path_length', 1):.3f}", f"{mean('turning', 1):.2f}"],
    ]
    header = [
        f"on the {len(both)} compositions both solved",
        "mean TCP path [m]",
        "mean turning [rad]",
    ]
    return format_table(header, rows)
