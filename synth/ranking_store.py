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

from synth.costs import TERMS
from synth.exceptions import ResultsError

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


def read_terms(path: Path) -> list[tuple[int, str, dict[str, float | None]]]:
    """(index, name, terms) of every survivor in a results folder's store (or a store file),
    in index order."""
    from synth.results import DATABASE

    db = path / DATABASE if path.is_dir() else path
    if not db.exists():
        raise ResultsError(f"{db}: no record store; is {path} a synth results folder?")
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        known = connection.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table' AND name = ?", (TABLE,)
        ).fetchone()
        if known is None:
            raise ResultsError(
                f"{db}: the store has no cost terms (written by an older synth); run it again"
            )
        names = tuple(TERMS)
        columns = ", ".join(f'"{t}"' for t in names)
        query = f"SELECT idx, name, {columns} FROM {TABLE} ORDER BY idx"
        return [
            (row[0], row[1], dict(zip(names, row[2:], strict=True)))
            for row in connection.execute(query)
        ]
    finally:
        connection.close()
