"""A run's records read lazily from its store: by index, by name, survivors, per stage.

:class:`StoredRecords` is the ``records`` of a :class:`~synth.funnel.synthesis.SynthesisResult`:
a read-only mapping from index to :class:`~synth.io.results.Record` that holds none of them;
each access is a query on the store (an index on ``idx``, one on ``name``), so a result of a
million compositions costs what one record costs. Iteration streams rows in index order.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, overload

from synth.io.results import Record, _connect, _record, _rows

_COLUMNS = "idx, name, dof, stage, passed, reason, data"


class StoredRecords(Mapping[int, Record]):
    """The records of a store, by index, read on demand.

    Args:
        path: The results folder (or the store file).
        keep: An object kept alive as long as the view (e.g. the temporary folder of a run
            without ``out``).
    """

    def __init__(self, path: Path, keep: object = None):
        self.path = Path(path)
        self._keep = keep
        self._connection: sqlite3.Connection | None = None
        self._db = self.path

    def _query(self, query: str, args: Sequence[object] = ()) -> Iterator[tuple[Any, ...]]:
        if self._connection is None:
            self._db, self._connection = _connect(self.path)
        yield from _rows(self._db, self._connection, query, args)

    def _records(self, where: str = "", args: Sequence[object] = ()) -> Iterator[Record]:
        query = f"SELECT {_COLUMNS} FROM compositions {where} ORDER BY idx"
        for row in self._query(query, args):
            yield _record(self._db, row)

    def __getitem__(self, index: int) -> Record:
        for record in self._records("WHERE idx = ?", (index,)):
            return record
        raise KeyError(index)

    def __iter__(self) -> Iterator[int]:
        for (index,) in self._query("SELECT idx FROM compositions ORDER BY idx"):
            yield index

    def __len__(self) -> int:
        return self.count()

    def values(self) -> Iterator[Record]:  # type: ignore[override]
        return self._records()

    def items(self) -> Iterator[tuple[int, Record]]:  # type: ignore[override]
        return ((r.index, r) for r in self._records())

    def count(self, *, passed: bool | None = None) -> int:
        """How many records (of survivors, of rejections, of either)."""
        where, args = ("", ()) if passed is None else ("WHERE passed = ?", (int(passed),))
        return int(next(self._query(f"SELECT count(*) FROM compositions {where}", args))[0])

    def named(self, name: str) -> Record | None:
        """The record of a composition by name, or None."""
        return next(self._records("WHERE name = ?", (name,)), None)

    def survivors(self) -> RecordList:
        """The survivors' records in index order, lazily."""
        return RecordList(
            lambda: self.count(passed=True), lambda: self._records("WHERE passed = 1")
        )

    def at_stages(self, prefix: str) -> Iterator[Record]:
        """The records of the compositions whose last stage's name starts with ``prefix``."""
        return self._records("WHERE stage >= ? AND stage < ?", (prefix, prefix + "\uffff"))

    def close(self) -> None:
        if self._connection is not None:
            self._connection.close()
            self._connection = None


class RecordList(Sequence[Record]):
    """A sequence of records read on demand (its length and its items are queries)."""

    def __init__(self, length: Callable[[], int], records: Callable[[], Iterator[Record]]):
        self._length = length
        self._records = records

    def __len__(self) -> int:
        return self._length()

    def __iter__(self) -> Iterator[Record]:
        return self._records()

    @overload
    def __getitem__(self, i: int) -> Record: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[Record]: ...
    def __getitem__(self, i: int | slice) -> Record | Sequence[Record]:
        if isinstance(i, slice):
            return list(self)[i]
        n = len(self)
        if not -n <= i < n:
            raise IndexError(i)
        i %= n
        for k, record in enumerate(self):
            if k == i:
                return record
        raise IndexError(i)  # pragma: no cover - the store changed meanwhile

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Sequence):
            return list(self) == list(other)
        return NotImplemented

    def __hash__(self) -> int:
        return id(self)


def lazy_or_filtered(records: Mapping[int, Record], prefix: str) -> Iterator[Record]:
    """The records at stages named ``prefix...``, through the store's index when it has one."""
    if isinstance(records, StoredRecords):
        return records.at_stages(prefix)
    return (r for r in records.values() if r.stage.startswith(prefix))
