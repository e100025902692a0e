"""The results folder as a safe place to write: a marker, a lock, atomic files, content hashes.

synth writes only into a folder it made (or an empty one) and deletes only its own files there:

* ``.synth-results`` marks a folder synth created; a non-empty folder without it is refused
  (unless it holds nothing but a summary, a store and survivor files: a folder of an earlier
  synth), so ``--out .`` in a folder of one's own files never deletes anything;
* ``.synth-lock`` is held with ``fcntl.flock`` while a run writes (the kernel releases it when
  the process dies), so a second run on the same folder is refused instead of interleaving;
* files are written under a temporary name and renamed into place, the summary last; a stale
  summary is removed before a new run starts, so a killed run never leaves an old summary
  beside a new store.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from synth.exceptions import ResultsError

MARKER = ".synth-results"
LOCK = ".synth-lock"
_OWN = ("summary.json", "compositions.sqlite", "compositions.sqlite-wal", "compositions.sqlite-shm")
_SURVIVOR_FILE = re.compile(r"[A-Za-z][A-Za-z0-9_]*(-[A-Za-z][A-Za-z0-9_]*)+\.(urdf|json)\Z")


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    return sha256_bytes(path.read_bytes())


def task_hash(task_data: Any) -> str:
    """Content hash of a task's JSON form (keys sorted)."""
    return sha256_bytes(json.dumps(task_data, sort_keys=True, separators=(",", ":")).encode())


def library_hash(files: Iterable[Path]) -> str:
    """Content hash of a library: every module file's name and bytes, in name order."""
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.name):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def write_file(path: Path, text: str) -> None:
    """Write a file the user named; a failure is one ResultsError naming it."""
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as e:
        raise ResultsError(f"{path}: cannot write ({e.strerror or e})") from e


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed into place."""
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, path)
    except OSError as e:
        temporary.unlink(missing_ok=True)
        raise ResultsError(f"{path}: cannot write ({e.strerror})") from e


def _only_synth_files(path: Path, entries: list[os.DirEntry[str]]) -> bool:
    """True for a results folder of a synth from before the marker: nothing but its files."""
    names = {e.name for e in entries}
    if "summary.json" not in names or not names <= {*_OWN, "survivors"}:
        return False
    survivors = path / "survivors"
    if survivors.is_symlink() or (survivors.exists() and not survivors.is_dir()):
        return False
    return not survivors.exists() or all(
        _SURVIVOR_FILE.match(e.name) and e.is_file() for e in os.scandir(survivors)
    )


class ResultsFolder:
    """A results folder opened for writing by one run: checked, marked, locked and cleaned.

    Use as a context manager; the lock is released on exit (or when the process dies).
    """

    def __init__(self, path: Path | str):
        text = str(path)
        if not text.strip():
            raise ResultsError("--out '': give a results folder name, e.g. --out results")
        self.path = Path(path)
        self._lock: IO[str] | None = None

    def __enter__(self) -> ResultsFolder:
        return self.open()

    def open(self, *, keep_store: bool = False) -> ResultsFolder:
        """Check, mark, lock and clean the folder; raise ResultsError when it is not safe.

        Args:
            keep_store: Keep the record store (to resume the run that wrote it): only the
                summary and the survivor files are removed.
        """
        if keep_store and not (self.path / MARKER).is_file():
            raise ResultsError(
                f"{self.path}: not a results folder of synth (no {MARKER}); nothing to resume"
            )
        self._check()
        self._acquire()
        try:
            self._clean(keep_store)
        except BaseException:
            self.release()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def _check(self) -> None:
        path = self.path
        try:
            st = path.lstat()
        except FileNotFoundError:
            try:
                path.mkdir(parents=True)
            except OSError as e:
                raise ResultsError(
                    f"{path}: cannot create the results folder ({e.strerror})"
                ) from e
            (path / MARKER).write_text("synth results folder\n", encoding="utf-8")
            return
        except OSError as e:
            raise ResultsError(f"{path}: cannot use as a results folder ({e.strerror})") from e
        if stat.S_ISLNK(st.st_mode):
            raise ResultsError(f"{path}: is a symbolic link; give a real folder for the results")
        if not stat.S_ISDIR(st.st_mode):
            what = "a file" if stat.S_ISREG(st.st_mode) else "a device, FIFO or socket"
            raise ResultsError(f"{path}: is {what}, not a folder; --out takes a results folder")
        if (path / MARKER).is_file():
            return
        try:
            entries = list(os.scandir(path))
        except OSError as e:
            raise ResultsError(f"{path}: cannot read the folder ({e.strerror})") from e
        if entries and not _only_synth_files(path, entries):
            raise ResultsError(
                f"{path}: the folder is not empty and was not made by synth (no {MARKER}); "
                "give a new or empty folder, synth deletes nothing of yours"
            )
        try:
            (path / MARKER).write_text("synth results folder\n", encoding="utf-8")
        except OSError as e:
            raise ResultsError(f"{path}: cannot write into the folder ({e.strerror})") from e

    def _acquire(self) -> None:
        import fcntl

        try:
            handle = open(self.path / LOCK, "a+", encoding="utf-8")  # noqa: SIM115 - held open
        except OSError as e:
            raise ResultsError(f"{self.path}: cannot write into the folder ({e.strerror})") from e
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise ResultsError(
                f"{self.path}: another synth run (pid {holder}) is writing this folder; "
                "wait for it or give another --out"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self._lock = handle

    def release(self) -> None:
        if self._lock is not None:
            with contextlib.suppress(OSError):
                self._lock.close()
            self._lock = None

    def _clean(self, keep_store: bool = False) -> None:
        """Remove the files of an earlier run: the summary first, then the store, survivors."""
        for name in _OWN[:1] if keep_store else _OWN:
            with contextlib.suppress(FileNotFoundError):
                (self.path / name).unlink()
        survivors = self.path / "survivors"
        if survivors.is_symlink() or (survivors.exists() and not survivors.is_dir()):
            raise ResultsError(
                f"{survivors}: is not a folder of this results folder (a link or a file); "
                "synth writes survivor files only into a real folder"
            )
        if survivors.is_dir():
            for entry in survivors.iterdir():
                if _SURVIVOR_FILE.match(entry.name) and entry.is_file():
                    entry.unlink()
