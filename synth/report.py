"""Reports: the Table II analogue of a run, beside the seed paper's figures."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from synth.results import StageSummary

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


def table_rows(
    stages: Sequence[StageSummary], total: int, *, paper: bool
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table II analogue (strings, ready to print)."""
    header = ["stage", "left", "time [s]", "stage [s]"]
    if paper:
        header += ["paper: left", "paper: time [s]", "speed-up"]
    reference = {n: (r, s) for n, _, r, s in PAPER_TABLE_II}
    rows = [["compositions (eq. 2)", str(total), "", ""] + (["18660", "", ""] if paper else [])]
    for s in stages:
        title = TITLES.get(s.name, s.name)
        if s.name == "obstacles" and not paper:
            title = "with obstacles"
        row = [title, str(s.remaining), f"{s.seconds:.2f}", f"{s.stage_seconds:.2f}"]
        if paper:
            left, seconds = reference.get(s.name, (None, None))
            if left is None or seconds is None:
                row += ["", "", ""]
            else:
                speedup = f"{seconds / s.seconds:.0f}x" if s.seconds > 0 else ""
                row += [str(left), f"{seconds:g}", speedup]
        rows.append(row)
    return header, rows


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


def table_ii(stages: Sequence[StageSummary], total: int, *, paper: bool) -> str:
    """The Table II analogue as text."""
    return format_table(*table_rows(stages, total, paper=paper))


def planner_comparison(result: Any) -> str:
    """Path length and smoothness of both planners on the compositions both solved."""
    both = []
    for record in result.records.values():
        a, b = record.data.get("obstacles"), record.data.get("obstacles:rrt")
        if (
            isinstance(a, dict)
            and isinstance(b, dict)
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
