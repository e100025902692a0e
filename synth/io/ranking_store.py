"""The ``terms`` table of the record store: every survivor's cost terms, one column each.

The records' JSON ``data`` holds the terms too (``data["terms"]``), but a survivor's data also
holds its IK solutions and paths, kilobytes each; ranking reads this narrow table instead, so
that ranking 10^5 survivors from the store takes a fraction of a second.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from synth.exceptions import ResultsError
from synth.model.costs import TERMS, Objective, Ranked, TermTable, rank

TABLE = "terms"


class _HasTerms(Protocol):
    @property
    def index(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def data(self) -> Mapping[str, Any]: ...


def terms_table_sql() -> str:
    """``CREATE TABLE`` of the terms table: idx, name, one REAL column per term."""
    columns = ", ".join(f'"{t}" REAL' for t in TERMS)
    return (
        f"CREATE TABLE IF NOT EXISTS {TABLE} "
        f"(idx INTEGER PRIMARY KEY, name TEXT NOT NULL, {columns})"
    )


def write_terms(connection: sqlite3.Connection, records: Iterable[_HasTerms]) -> None:
    """Insert or replace the terms of the records that carry ``data["terms"]``."""
    rows = []
    for r in records:
        terms = r.data.get("terms")
        if isinstance(terms, Mapping):
            rows.append((r.index, r.name, *(terms.get(t) for t in TERMS)))
    if rows:
        marks = ", ".join("?" * (len(TERMS) + 2))
        connection.executemany(f"INSERT OR REPLACE INTO {TABLE} VALUES ({marks})", rows)


def _connect(path: Path) -> sqlite3.Connection:
    from synth.io.results import DATABASE

    db = path / DATABASE if path.is_dir() else path
    if not db.exists():
        raise ResultsError(f"{db}: no record store; is {path} a synth results folder?")
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    known = connection.execute(
        "SELECT name FROM sqlite_master WHERE type = 'table' AND name = ?", (TABLE,)
    ).fetchone()
    if known is None:
        connection.close()
        raise ResultsError(
            f"{db}: the store has no cost terms (written by an older synth); run it again"
        )
    return connection


def _table(rows: list[tuple[Any, ...]]) -> TermTable:
    values = np.array([row[2:] for row in rows], dtype=float).reshape(len(rows), len(TERMS))
    return TermTable(
        np.array([row[0] for row in rows], dtype=np.int64), [row[1] for row in rows], values
    )


_ALL = ", ".join(f'"{t}"' for t in TERMS)


def read_terms(path: Path) -> TermTable:
    """The terms of every survivor in a results folder's store (or a store file), in index
    order."""
    connection = _connect(path)
    try:
        rows = connection.execute(f"SELECT idx, name, {_ALL} FROM {TABLE} ORDER BY idx").fetchall()
    finally:
        connection.close()
    return _table(rows)


def rank_store(path: Path, objective: Objective, limit: int | None = None) -> list[Ranked]:
    """The survivors of a store best first by ``objective`` (ties by index), as
    :func:`~synth.model.costs.rank` of :func:`read_terms`, but with a ``limit`` only the
    objective's columns are read for all survivors, and whole rows only for the best."""
    if limit is None:
        return rank(read_terms(path), objective)
    connection = _connect(path)
    try:
        used = objective.terms
        columns = ", ".join(f'"{t}"' for t in used)
        rows = connection.execute(f"SELECT idx, {columns} FROM {TABLE}").fetchall()
        values = np.full((len(rows), len(TERMS)), np.nan)
        if rows:
            values[:, [list(TERMS).index(t) for t in used]] = np.array(
                [row[1:] for row in rows], dtype=float
            )
        index = np.array([row[0] for row in rows], dtype=np.int64)
        partial = TermTable(index, [""] * len(rows), values)
        best = [r.index for r in rank(partial, objective, limit)]
        if not best:
            return []
        marks = ", ".join("?" * len(best))
        chosen = connection.execute(
            f"SELECT idx, name, {_ALL} FROM {TABLE} WHERE idx IN ({marks})", best
        ).fetchall()
    finally:
        connection.close()
    return rank(_table(chosen), objective)
