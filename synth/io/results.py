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
import stat
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import ResultsError
from synth.io.ranking_store import terms_table_sql, write_terms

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
        if all(type(v) is float for v in value):  # a configuration, a waypoint: no recursion
            if all(map(math.isfinite, value)):
                return list(value)
            return [v if math.isfinite(v) else None for v in value]
        return [to_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _plain(value: Any) -> Any:
    """What :data:`_ENCODER` cannot write itself, as :func:`to_json` converts it."""
    if isinstance(value, np.ndarray | np.floating | np.integer | np.bool_ | Mapping):
        return to_json(value)
    raise TypeError(f"{type(value).__name__} is not JSON")


_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False, default=_plain)
"""Writes ``to_json(data)``'s text of data that holds finite floats alone (it refuses
non-finite ones, which :func:`to_json` turns into null), without building the converted copy."""


def record_row(r: Record) -> tuple[int, str, int, str, int, str, str]:
    """A record as a row of the ``compositions`` table: its data as ``json.dumps(to_json(
    data))`` writes it (compact), for data whose keys are str or int (the stages'; the
    encoder would write a bool or None key as JSON's, not as ``str``)."""
    try:
        data = _ENCODER.encode(r.data)
    except (ValueError, TypeError):  # a non-finite float, a key that is not a str
        data = json.dumps(to_json(r.data), separators=(",", ":"))
    return (r.index, r.name, r.dof, r.stage, int(r.passed), r.reason, data)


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
            CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS files (path TEXT PRIMARY KEY, sha256 TEXT NOT NULL);
            """
        )
        self.connection.execute(terms_table_sql())

    def write_meta(self, meta: Mapping[str, Any]) -> None:
        """Store run facts (synth version, format, task and library hashes), JSON-encoded."""
        self.connection.executemany(
            "INSERT OR REPLACE INTO meta VALUES (?, ?)",
            [(k, json.dumps(v, sort_keys=True)) for k, v in meta.items()],
        )
        self.connection.commit()

    def write_files(self, hashes: Mapping[str, str]) -> None:
        """Store the sha256 of files written into the folder (paths relative to it)."""
        self.connection.executemany("INSERT OR REPLACE INTO files VALUES (?, ?)", hashes.items())
        self.connection.commit()

    def write(self, records: Sequence[Record]) -> None:
        """Insert or replace records and commit."""
        self.connection.executemany(
            "INSERT OR REPLACE INTO compositions VALUES (?, ?, ?, ?, ?, ?, ?)",
            map(record_row, records),
        )
        self.write_terms(records)
        self.connection.commit()

    def write_terms(self, records: Sequence[Record]) -> None:
        """Mirror the survivors' cost terms in the ``terms`` table (no commit)."""
        write_terms(self.connection, records)

    def _select(self, query: str, args: Sequence[object] = ()) -> Iterator[Record]:
        for row in self.connection.execute(query, args):
            yield _record(self.path, row)

    def close(self) -> None:
        self.connection.commit()
        self.connection.close()


def _connect(
    path: Path, tables: tuple[str, ...] = ("compositions",)
) -> tuple[Path, sqlite3.Connection]:
    """A read-only connection to a folder's store (or a store file), checked to be synth's.

    Raises:
        ResultsError: No store, or a file that is not a synth store (truncated, another
            database, a store without the tables asked for).
    """
    db = path / DATABASE if path.is_dir() else path
    if not db.is_file():
        raise ResultsError(f"{db}: no record store; is {path} a synth results folder?")
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        present = {
            row[0]
            for row in connection.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        missing = set(tables) - present
        if missing == {"meta", "files"}:
            raise ResultsError(
                f"{db}: has no meta and files tables (written by an earlier synth); "
                "run again to check it"
            )
        if missing:
            raise ResultsError(f"{db}: not a synth store (no {', '.join(sorted(missing))} table)")
    except sqlite3.DatabaseError as e:
        connection.close()
        raise ResultsError(f"{db}: not a synth store ({e})") from e
    except ResultsError:
        connection.close()
        raise
    return db, connection


def _rows(db: Path, connection: sqlite3.Connection, query: str, args: Sequence[object] = ()):
    """Rows of a query, with database damage as one ResultsError."""
    try:
        yield from connection.execute(query, args)
    except sqlite3.DatabaseError as e:
        raise ResultsError(f"{db}: not a synth store ({e})") from e


def _record(db: Path, row: tuple[Any, ...]) -> Record:
    idx, name, dof, st, ok, reason, data = row
    try:
        return Record(idx, name, dof, st, bool(ok), reason, json.loads(data))
    except (TypeError, ValueError) as e:
        raise ResultsError(f"{db}: record {idx}: data is not valid JSON ({e})") from e


def read_meta(folder: Path | str) -> dict[str, Any]:
    """The run facts of a folder's store (``synth``, ``format``, ``task``, hashes)."""
    db, connection = _connect(Path(folder), ("compositions", "meta", "files"))
    try:
        meta = {}
        for key, value in _rows(db, connection, "SELECT key, value FROM meta"):
            try:
                meta[key] = json.loads(value)
            except (TypeError, ValueError) as e:
                raise ResultsError(f"{db}: meta {key!r} is not valid JSON") from e
        return meta
    finally:
        connection.close()


def read_file_hashes(folder: Path | str) -> dict[str, str]:
    """The sha256 of every file the run wrote, by path relative to the folder."""
    db, connection = _connect(Path(folder), ("compositions", "meta", "files"))
    try:
        return dict(_rows(db, connection, "SELECT path, sha256 FROM files"))
    finally:
        connection.close()


def read_records(
    path: Path, *, stage: str | None = None, passed: bool | None = None
) -> Iterator[Record]:
    """Records of a results folder's store (or a store file), in index order."""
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
    db, connection = _connect(path)
    try:
        for row in _rows(db, connection, query + " ORDER BY idx", args):
            yield _record(db, row)
    finally:
        connection.close()


def read_summary(folder: Path | str) -> dict[str, Any]:
    """The ``summary.json`` of a results folder."""
    path = Path(folder) / SUMMARY
    if not Path(folder).is_dir():
        raise ResultsError(f"{folder}: not a folder; give a results folder of 'synth run'")
    if not path.exists():
        raise ResultsError(f"{folder}: no {SUMMARY}; give a folder written by 'synth run'")
    summary = read_json_file(path, "summary")
    if not isinstance(summary, dict):
        raise ResultsError(
            f"{path}: not a synth summary (a JSON object expected, got {type(summary).__name__})"
        )
    if summary.get("format") != FORMAT:
        raise ResultsError(
            f"{path}: format: results format {summary.get('format')!r}; "
            f"this synth reads format {FORMAT}"
        )
    check_shape(path, summary, SUMMARY_SHAPE)
    for i, stage in enumerate(summary["stages"]):
        if not isinstance(stage, dict):
            raise ResultsError(f"{path}: stages[{i}]: must be an object, got {stage!r:.40}")
        check_shape(path, stage, STAGE_SHAPE, f"stages[{i}].")
    return summary


STAGE_SHAPE = {"name": str, "remaining": int, "seconds": float, "entered": int}
SURVIVOR_SHAPE: dict[str, Any] = {
    "T_world_base": list,
    "q_start": list,
    "q_goal": list,
    "path": {"dt": float, "waypoints": list, "times": list, "q": list},
    "ik_solutions": {"start": list, "goal": list},
}
"""The keys (and their JSON types) that readers of a survivor's JSON rely on."""


SUMMARY_SHAPE: dict[str, Any] = {
    "task": {
        "base_position": list,
        "base_rpy": list,
        "start": {"position": list, "tolerance": float},
        "goal": {"position": list, "tolerance": float},
        "force": list,
        "moment": list,
        "module_gravity": bool,
        "gravity": list,
        "obstacles": list,
        "dt": float,
        "min_dof": int,
        "max_dof": int,
        "planner": {"check_factor": int},
    },
    "library": {"name": str, "path": str, "modules": list},
    "total": int,
    "stages": list,
    "survivors": list,
    "interrupted": bool,
}
"""The keys (and their JSON types) that readers of ``summary.json`` rely on."""


def check_shape(
    path: Path, data: Mapping[str, Any], shape: Mapping[str, Any], at: str = ""
) -> None:
    """Raise a ResultsError naming the first key of ``shape`` missing or mistyped in data."""
    for key, kind in shape.items():
        name = f"{at}{key}"
        if key not in data:
            raise ResultsError(f"{path}: {name}: missing; the file is damaged or not synth's")
        value = data[key]
        if isinstance(kind, dict):
            if not isinstance(value, dict):
                raise ResultsError(f"{path}: {name}: must be an object, got {value!r:.40}")
            check_shape(path, value, kind, f"{name}.")
            continue
        ok = (
            isinstance(value, int | float) and not isinstance(value, bool)
            if kind is float
            else isinstance(value, kind) and (kind is bool or not isinstance(value, bool))
        )
        if not ok:
            raise ResultsError(
                f"{path}: {name}: must be {'a number' if kind is float else kind.__name__}, "
                f"got {value!r:.40}"
            )


MAX_JSON_BYTES = 256 * 2**20


def read_json_file(path: Path, what: str) -> Any:
    """A JSON file of a results folder (a regular file, bounded size, UTF-8)."""
    try:
        st = path.stat()
    except OSError as e:
        raise ResultsError(f"{path}: cannot read the {what} ({e.strerror})") from e
    if not stat.S_ISREG(st.st_mode):
        raise ResultsError(f"{path}: not a regular file")
    if st.st_size > MAX_JSON_BYTES:
        raise ResultsError(f"{path}: {st.st_size} bytes; a {what} is at most {MAX_JSON_BYTES}")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ResultsError(f"{path}: not UTF-8 (byte {e.start}: {e.reason})") from e
    except RecursionError:
        raise ResultsError(f"{path}: JSON nested too deeply") from None
    except ValueError as e:
        raise ResultsError(f"{path}: not valid JSON ({e})") from e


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
    data = read_json_file(path, "survivor file")
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: not a survivor file (a JSON object expected)")
    check_shape(path, data, SURVIVOR_SHAPE)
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
        s_tried, s_valid = step["starts"]
        sets = f", {s_valid} of {s_tried} starts"
        if "goals" in step:  # no goal set is searched where no start is valid
            g_tried, g_valid = step["goals"]
            sets += f" and {g_valid} of {g_tried} goals"
        sets += " valid"
    outcome = "solved" if step["ok"] else f"failed: {step['reason']}"
    segment = f"segment {step['segment']}: " if "segment" in step else ""
    return (
        f"    {number}. {segment}{step['planner']} ({step.get('evaluations', 0)} evaluations, "
        f"{step.get('seconds', 0.0):.3f} s{sets}): {outcome}"
    )


def _records_named(folder: Path, name: str) -> Iterator[Record]:
    db, connection = _connect(folder)
    try:
        for row in _rows(
            db,
            connection,
            "SELECT idx, name, dof, stage, passed, reason, data FROM compositions WHERE name = ?",
            (name,),
        ):
            yield _record(db, row)
    finally:
        connection.close()


def read_record(folder: Path | str, name: str) -> Record | None:
    """The record of one composition of a results folder by name, or None."""
    return next(_records_named(Path(folder), name), None)
