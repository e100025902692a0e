"""Results of a synthesis run: value types, the SQLite record store and the results folder.

A results folder holds::

    summary.json            task, library, N, per-stage counts and cumulative times, survivors
    compositions.sqlite     one record per composition: stage reached, verdict, reason, data
    survivors/<name>.urdf   the survivor's robot description
    survivors/<name>.json   its IK solutions and paths (sampled times and joint values)

SQLite is the record store: it ships with Python, appends row by row (a run that is
interrupted keeps every committed record), holds millions of rows in one file with an index
on the name, and anyone can query it (``sqlite3 compositions.sqlite``) without synth.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import ResultsError

FORMAT = 1
SUMMARY = "summary.json"
DATABASE = "compositions.sqlite"
SURVIVORS = "survivors"


@dataclass(frozen=True)
class Record:
    """The verdict of one composition.

    Attributes:
        index: Enumeration index k.
        name: Composition name.
        dof: Degrees of freedom.
        stage: The last stage it went through (the one that rejected it, if any).
        passed: Whether it passed every stage that ran.
        reason: Why it was rejected, with numbers; empty for survivors.
        data: The stages' findings (IK solutions, margins, paths), JSON-ready.
    """

    index: int
    name: str
    dof: int
    stage: str
    passed: bool
    reason: str
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class StageSummary:
    """One row of the Table II analogue.

    Attributes:
        name: Stage name (``reach``, ``kinematics``, ``static``, ``path``, ``obstacles``, or
            ``obstacles:rrt`` for the baseline planner).
        remaining: Compositions left after the stage.
        seconds: Cumulative wall time at the end of the stage [s].
        stage_seconds: Wall time of the stage alone [s].
        entered: Compositions that entered the stage.
    """

    name: str
    remaining: int
    seconds: float
    stage_seconds: float
    entered: int


def to_json(value: Any) -> Any:
    """numpy arrays and scalars to lists and floats, recursively."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.floating | np.integer | np.bool_):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class RecordStore:
    """The SQLite table of composition records, written as a run proceeds."""

    def __init__(self, path: Path):
        self.path = path
        self.connection = sqlite3.connect(path)
        self.connection.execute("PRAGMA journal_mode=WAL")
        self.connection.execute("PRAGMA synchronous=NORMAL")
        self.connection.executescript(
            """
            CREATE TABLE IF NOT EXISTS compositions (
                idx INTEGER PRIMARY KEY,
                name TEXT NOT NULL UNIQUE,
                dof INTEGER NOT NULL,
                stage TEXT NOT NULL,
                passed INTEGER NOT NULL,
                reason TEXT NOT NULL,
                data TEXT NOT NULL
            );
            CREATE INDEX IF NOT EXISTS compositions_stage ON compositions(stage, passed);
            """
        )

    def write(self, records: Sequence[Record]) -> None:
        """Insert or replace records and commit."""
        self.connection.executemany(
            "INSERT OR REPLACE INTO compositions VALUES (?, ?, ?, ?, ?, ?, ?)",
            [
                (
                    r.index,
                    r.name,
                    r.dof,
                    r.stage,
                    int(r.passed),
                    r.reason,
                    json.dumps(to_json(r.data), separators=(",", ":")),
                )
                for r in records
            ],
        )
        self.connection.commit()

    def close(self) -> None:
        self.connection.commit()
        self.connection.close()


def read_records(
    path: Path, *, stage: str | None = None, passed: bool | None = None
) -> Iterator[Record]:
    """Records of a results folder's store (or a store file), in index order."""
    db = path / DATABASE if path.is_dir() else path
    if not db.exists():
        raise ResultsError(f"{db}: no record store; is {path} a synth results folder?")
    query = "SELECT idx, name, dof, stage, passed, reason, data FROM compositions"
    args: list[object] = []
    where = []
    if stage is not None:
        where.append("stage = ?")
        args.append(stage)
    if passed is not None:
        where.append("passed = ?")
        args.append(int(passed))
    if where:
        query += " WHERE " + " AND ".join(where)
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        for idx, name, dof, st, ok, reason, data in connection.execute(
            query + " ORDER BY idx", args
        ):
            yield Record(idx, name, dof, st, bool(ok), reason, json.loads(data))
    finally:
        connection.close()


def read_summary(folder: Path | str) -> dict[str, Any]:
    """The ``summary.json`` of a results folder."""
    path = Path(folder) / SUMMARY
    try:
        summary: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(
            f"{folder}: no {SUMMARY}; give a folder written by 'synth run'"
        ) from None
    except json.JSONDecodeError as e:
        raise ResultsError(f"{path}: not valid JSON ({e})") from e
    if summary.get("format") != FORMAT:
        raise ResultsError(
            f"{path}: results format {summary.get('format')!r}; this synth reads format {FORMAT}"
        )
    return summary


def read_survivor(folder: Path | str, name: str) -> dict[str, Any]:
    """The JSON of one survivor of a results folder."""
    path = Path(folder) / SURVIVORS / f"{name}.json"
    if not path.exists():
        known = sorted(p.stem for p in (Path(folder) / SURVIVORS).glob("*.json"))
        hint = (
            f"survivors: {', '.join(known[:5])}{' ...' if len(known) > 5 else ''}"
            if known
            else "the run has no survivors"
        )
        raise ResultsError(f"{name!r} is not a survivor of {folder}; {hint}")
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def explain_record(folder: Path | str, name: str) -> str:
    """What a run decided for one composition, and why, as text."""
    folder = Path(folder)
    summary = read_summary(folder)
    matches = [r for r in _records_named(folder, name)]
    if not matches:
        if summary.get("interrupted"):
            return f"{name}: not decided (the run was interrupted before it)"
        raise ResultsError(
            f"{name!r} is not a composition of the run in {folder} "
            f"(library {summary['library']['name']!r})"
        )
    record = matches[0]
    lines = [f"{record.name} (k = {record.index}, {record.dof} DOF)"]
    if record.passed:
        lines.append(f"  passed every stage through {record.stage}")
    else:
        lines.append(f"  rejected at stage {record.stage}: {record.reason}")
    for key in ("q_start", "q_goal"):
        if key in record.data:
            lines.append(f"  {len(record.data[key])} IK solution(s) at the {key[2:]}")
    for stage in ("obstacles", "obstacles:rrt"):
        entry = record.data.get(stage)
        cascade = isinstance(entry, dict) and entry.get("planner") == "cascade"
        if isinstance(entry, dict) and cascade:
            lines.append(f"  {stage}: cascade of {len(entry.get('steps', []))} step(s)")
            lines.extend(_cascade_step(i, step) for i, step in enumerate(entry["steps"], 1))
        if isinstance(entry, dict) and "path_length" in entry:
            lines.append(
                f"  {stage}: path {entry['path_length']:.3f} m, turning "
                f"{entry['turning']:.2f} rad, {entry.get('seconds', 0):.3f} s"
            )
        elif isinstance(entry, dict) and entry.get("reason") and not cascade:
            lines.append(f"  {stage}: {entry['reason']}")
    return "\n".join(lines)


def _cascade_step(number: int, step: Mapping[str, Any]) -> str:
    """One line per planner of the cascade: outcome, work, start/goal sets."""
    sets = ""
    if "starts" in step:
        (s_tried, s_valid), (g_tried, g_valid) = step["starts"], step["goals"]
        sets = f", {s_valid} of {s_tried} starts and {g_valid} of {g_tried} goals valid"
    outcome = "solved" if step["ok"] else f"failed: {step['reason']}"
    return (
        f"    {number}. {step['planner']} ({step.get('evaluations', 0)} evaluations, "
        f"{step.get('seconds', 0.0):.3f} s{sets}): {outcome}"
    )


def _records_named(folder: Path, name: str) -> Iterator[Record]:
    db = folder / DATABASE
    if not db.exists():
        raise ResultsError(f"{db}: no record store; is {folder} a synth results folder?")
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        for idx, nm, dof, st, ok, reason, data in connection.execute(
            "SELECT idx, name, dof, stage, passed, reason, data FROM compositions WHERE name = ?",
            (name,),
        ):
            yield Record(idx, nm, dof, st, bool(ok), reason, json.loads(data))
    finally:
        connection.close()
