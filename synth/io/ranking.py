"""Rankings of results folders and their tables: ``synth rank`` and the top of ``synth run``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from synth.exceptions import ResultsError
from synth.io.ranking_store import rank_store
from synth.io.report import format_table
from synth.io.results import read_summary
from synth.model.costs import TERMS, Key, Objective, Ranked

SHOWN = ("price", "mass", "modules", "dof", "path_length", "peak_torque", "clearance")
"""Terms a ranking table shows after the objective's own."""

_FORMATS = {
    "price": "{:g}",
    "mass": "{:.4g}",
    "modules": "{:.0f}",
    "dof": "{:.0f}",
    "peak_torque": "{:.3f}",
    "margin_start": "{:.3f}",
    "margin_goal": "{:.3f}",
    "path_length": "{:.3f}",
    "joint_path_length": "{:.3f}",
    "energy": "{:.2f}",
    "manipulability": "{:.4g}",
    "clearance": "{:.3f}",
}


def objective_from_dict(data: Mapping[str, Any], source: str) -> Objective:
    """The objective stored in a ``summary.json`` (:meth:`Objective.as_dict`)."""
    try:
        keys = tuple(Key(tuple((str(t), float(w)) for t, w in key)) for key in data["keys"])
    except (KeyError, TypeError, ValueError) as e:
        raise ResultsError(f"{source}: objective: not an objective ({e!r})") from e
    unknown = [t for k in keys for t in k.terms if t not in TERMS]
    if unknown or not keys:
        raise ResultsError(f"{source}: objective: unknown cost term(s) {unknown}")
    return Objective(keys)


def rank_results(
    folder: Path | str, by: Sequence[str] = (), limit: int | None = None
) -> tuple[Objective, list[Ranked], str]:
    """Re-rank a results folder's survivors from its store, without running anything.

    Args:
        folder: A results folder of ``synth run``.
        by: Terms of a lexicographic objective; the run's own objective when empty.
        limit: Keep the best ``limit``.

    Returns:
        (objective, ranking best first, the library's currency).
    """
    folder = Path(folder)
    summary = read_summary(folder)
    if by:
        objective = Objective.by(*by, source="--by", field="")
    elif summary.get("objective"):
        objective = objective_from_dict(summary["objective"], str(folder / "summary.json"))
    else:
        raise ResultsError(f"{folder}: the run records no objective; give --by TERM")
    ranked = rank_store(folder, objective, limit)
    return objective, ranked, str(summary.get("library", {}).get("currency", ""))


def ranking_table(ranked: Sequence[Ranked], objective: Objective, currency: str = "") -> str:
    """The ranking as a text table: rank, k, name, the objective's terms, then a few more."""
    terms = list(objective.terms) + [t for t in SHOWN if t not in objective.terms]
    header = ["rank", "k", "name"] + [
        f"price [{currency}]" if t == "price" and currency else t for t in terms
    ]
    width = max((len(r.name) for r in ranked), default=0)
    rows = [
        [str(r.rank), str(r.index), r.name.ljust(width)] + [_cell(t, r.terms.get(t)) for t in terms]
        for r in ranked
    ]
    return format_table(header, rows)


def _cell(term: str, value: float | None) -> str:
    return "-" if value is None else _FORMATS.get(term, "{:.4g}").format(value)
