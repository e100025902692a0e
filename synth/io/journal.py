"""The store of a run in progress: what is decided, what waits for which stage, per-stage tallies.

A funnel run keeps its whole state in the record store, beside the records, so that memory
does not grow with the number of compositions and a killed run can go on where it stopped:

* ``pending (stage, idx, done, candidate)``: the candidates that entered a stage (after the
  first), as exact bytes (:meth:`synth.funnel.executor.Portable.encode`); ``done`` once the
  unit that held it is decided;
* ``blocks (block)``: the first stage's blocks that are decided;
* ``stages (position, ...)``: per stage, compositions entered and passed, wall time spent
  (summed over the runs that worked on it) and whether it finished.

Every unit's outcome is one transaction (:meth:`RunStore.commit_unit`): its records, the
candidates it hands on, its own candidates marked done, its tallies. A run killed at any
moment therefore leaves each unit either wholly decided or wholly pending, and a resumed run
redoes exactly the pending ones. A finished stage's pending rows are deleted.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from synth.exceptions import ResultsError
from synth.io.results import Record, RecordStore, record_row

PAGE = 2048
"""Pending rows read at a time."""


@dataclass(frozen=True)
class StageTally:
    """One stage's row of the ``stages`` table.

    Attributes:
        position: Stage position.
        name: Stage name.
        entered: Compositions that entered it.
        passed: Compositions it passed (a baseline: its own verdicts that passed).
        seconds: Wall time spent on it [s], summed over the runs that worked on it.
        finished: Whether every unit of it is decided.
    """

    position: int
    name: str
    entered: int
    passed: int
    seconds: float
    finished: bool


class RunStore(RecordStore):
    """A record store with the tables of a run in progress (see the module docstring)."""

    def __init__(self, path: Path):
        super().__init__(path)
        self.connection.executescript(
            """
            CREATE TABLE IF NOT EXISTS pending (
                stage INTEGER NOT NULL,
                idx INTEGER NOT NULL,
                done INTEGER NOT NULL DEFAULT 0,
                candidate BLOB NOT NULL,
                PRIMARY KEY (stage, idx)
            ) WITHOUT ROWID;
            CREATE TABLE IF NOT EXISTS blocks (block INTEGER PRIMARY KEY);
            CREATE TABLE IF NOT EXISTS stages (
                position INTEGER PRIMARY KEY,
                name TEXT NOT NULL,
                entered INTEGER NOT NULL,
                passed INTEGER NOT NULL,
                seconds REAL NOT NULL,
                finished INTEGER NOT NULL
            );
            """
        )

    # ---------------------------------------------------------------- reading

    def tally(self, position: int) -> StageTally | None:
        row = self.connection.execute(
            "SELECT position, name, entered, passed, seconds, finished FROM stages "
            "WHERE position = ?",
            (position,),
        ).fetchone()
        if row is None:
            return None
        position, name, entered, passed, seconds, finished = row
        return StageTally(position, name, entered, passed, seconds, bool(finished))

    def decided_blocks(self) -> set[int]:
        return {b for (b,) in self.connection.execute("SELECT block FROM blocks")}

    def pending_count(self, position: int, *, done: bool | None = None) -> int:
        query = "SELECT count(*) FROM pending WHERE stage = ?"
        args: tuple[int, ...] = (position,)
        if done is not None:
            query += " AND done = ?"
            args = (position, int(done))
        return int(self.connection.execute(query, args).fetchone()[0])

    def pending(self, position: int) -> Iterator[tuple[int, bool, bytes]]:
        """(index, done, candidate bytes) of a stage's candidates in index order, read a page
        at a time (so the run may write between pages)."""
        last = 0
        while True:
            rows = self.connection.execute(
                "SELECT idx, done, candidate FROM pending WHERE stage = ? AND idx > ? "
                "ORDER BY idx LIMIT ?",
                (position, last, PAGE),
            ).fetchall()
            if not rows:
                return
            for idx, done, blob in rows:
                yield idx, bool(done), blob
            last = rows[-1][0]

    def records_at(self, indices: Sequence[int]) -> dict[int, Record]:
        """The stored records of some compositions, by index."""
        marks = ", ".join("?" * len(indices))
        return {
            r.index: r
            for r in self._select(f"SELECT * FROM compositions WHERE idx IN ({marks})", indices)
        }

    # ---------------------------------------------------------------- writing

    def start_stage(self, position: int, name: str, entered: int) -> StageTally:
        """The tally of a stage, created (nothing passed, no time) when it is new."""
        self.connection.execute(
            "INSERT OR IGNORE INTO stages VALUES (?, ?, ?, 0, 0.0, 0)", (position, name, entered)
        )
        self.connection.commit()
        tally = self.tally(position)
        assert tally is not None
        if tally.name != name:
            raise ResultsError(
                f"{self.path}: stage {position} is {tally.name!r} in the store, not {name!r}"
            )
        return tally

    def commit_unit(
        self,
        position: int,
        *,
        block: int | None,
        inputs: Sequence[int],
        new: Sequence[Record],
        changed: Sequence[Record],
        forward: Sequence[tuple[int, int, bytes]],
        passed: int,
        seconds: float,
    ) -> None:
        """One unit's outcome, in one transaction.

        Args:
            position: The stage.
            block: The first stage's block the unit decided (None for later stages).
            inputs: Indices of the unit's candidates (marked done).
            new: Records of compositions decided now (an index decided twice is an error).
            changed: Records that replace stored ones (a baseline's verdicts added).
            forward: (stage, index, candidate bytes) handed on to later stages.
            passed: Compositions the unit passed.
            seconds: Wall time to add to the stage's.
        """
        c = self.connection
        try:
            c.executemany(
                "INSERT INTO compositions VALUES (?, ?, ?, ?, ?, ?, ?)", map(record_row, new)
            )
            c.executemany(
                "INSERT OR REPLACE INTO compositions VALUES (?, ?, ?, ?, ?, ?, ?)",
                map(record_row, changed),
            )
            self.write_terms([*new, *changed])
            c.executemany("INSERT INTO pending VALUES (?, ?, 0, ?)", forward)
            if block is not None:
                c.execute("INSERT INTO blocks VALUES (?)", (block,))
            c.executemany(
                "UPDATE pending SET done = 1 WHERE stage = ? AND idx = ?",
                [(position, i) for i in inputs],
            )
            c.execute(
                "UPDATE stages SET passed = passed + ?, seconds = seconds + ? WHERE position = ?",
                (passed, seconds, position),
            )
            c.commit()
        except sqlite3.IntegrityError as e:
            c.rollback()
            raise ResultsError(f"{self.path}: a composition decided twice ({e})") from e

    def finish_stage(self, position: int, seconds: float) -> None:
        """Mark a stage finished, add its last seconds, drop its pending rows."""
        self.connection.execute(
            "UPDATE stages SET finished = 1, seconds = seconds + ? WHERE position = ?",
            (seconds, position),
        )
        self.connection.execute("DELETE FROM pending WHERE stage = ?", (position,))
        self.connection.commit()

    def add_seconds(self, position: int, seconds: float) -> None:
        self.connection.execute(
            "UPDATE stages SET seconds = seconds + ? WHERE position = ?", (seconds, position)
        )
        self.connection.commit()
