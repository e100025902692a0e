"""The exception family of synth: one root, one subclass per failure mode.

Every message says what was wrong, where (file, element, field, composition) and what is
valid. The data behind a message is kept on attributes so that callers need not parse it.
"""

from __future__ import annotations

from pathlib import Path


class SynthError(Exception):
    """Root of every error synth raises on purpose."""


class ModuleError(SynthError):
    """A module fragment file is malformed or violates a module rule.

    Attributes:
        path: The module file.
        element: The offending element, e.g. ``<joint name="joint"> <limit>``; empty when
            the problem concerns the whole file.
        line: Line number in the file, or ``None`` when unknown.
        problem: What is wrong and what is valid.
    """

    def __init__(
        self, path: Path | str, problem: str, *, element: str = "", line: int | None = None
    ):
        self.path = Path(path)
        self.element = element
        self.line = line
        self.problem = problem
        where = f"{self.path}" + (f":{line}" if line else "")
        what = f" {element}:" if element else ""
        super().__init__(f"{where}:{what} {problem}")


class LibraryError(SynthError):
    """A module library as a whole is unusable (missing folder, duplicate or missing kinds)."""


class CompositionError(SynthError):
    """A composition name or module sequence is not valid for a library."""


class KitImportError(SynthError):
    """A module set (Timor/CoBRA ``modules.json``) holds facts synth cannot represent.

    Attributes:
        problems: One line per fact, each naming the file, the module and the field.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class TaskError(SynthError):
    """A task file or task value is invalid.

    Attributes:
        source: The task file, or ``"<task>"`` for a task built in Python.
        field: Dotted name of the offending field, e.g. ``obstacles[1].radius``.
        problem: What is wrong and what is valid.
    """

    def __init__(self, source: Path | str, field: str, problem: str):
        self.source = str(source)
        self.field = field
        self.problem = problem
        where = f"{self.source}: {field}:" if field else f"{self.source}:"
        super().__init__(f"{where} {problem}")


class ModelError(SynthError):
    """A composition's URDF could not be turned into a robot model."""


class ResultsError(SynthError):
    """A results folder is missing, incomplete or of another format version."""


class MissingExtraError(SynthError):
    """An optional dependency is not installed; the message names the extra to install."""


class MissingDependencyError(SynthError):
    """A runtime dependency cannot be imported (e.g. no wheel for this platform); the message
    names what to install."""


class WorkerError(SynthError):
    """A worker process died (killed, out of memory) or a cluster lost the work of a unit; the
    finished units are kept and ``synth run --resume`` continues."""


class SchedulerError(SynthError):
    """A Dask scheduler cannot be reached at the address given, or has no workers."""


class VerificationError(SynthError):
    """An internal consistency check failed (a certified path fails its fine re-check): a bug."""
