"""Run corpus cases through the CLI in-process and classify each outcome.

Run as a script for the table of outcomes per family (the issue's table)::

    .venv/bin/python -m tests.fuzz.runner
"""

from __future__ import annotations

import itertools
import os
import signal
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import typer.testing
from typer.testing import CliRunner

from synth.cli import app
from tests.fuzz.corpus import Case, corpus

HANG_SECONDS = 20.0  # a case still running after this is stopped and counted as a hang
SLOW_SECONDS = 5.0  # every case must finish well within this


class RunStarted(Exception):
    """Raised in place of the funnel: a hostile input must be refused before a run starts."""


class Hang(Exception):
    pass


@dataclass(frozen=True)
class Outcome:
    """How synth answered a case: ``clean``, ``traceback``, ``hang``, ``accepted``, ``unclear``."""

    case: Case
    verdict: str
    seconds: float  # wall time [s]
    cpu: float  # this process's CPU time [s]: robust to a loaded machine
    output: str

    def describe(self) -> str:
        return f"{self.case.family} {self.case.label!r}: {self.verdict} ({self.output[-300:]!r})"


def _refuse_run(*args: object, **kwargs: object) -> None:
    raise RunStarted


def _alarm(signum: int, frame: object) -> None:
    raise Hang


_COMMAND = typer.main.get_command(app)


def _cached_command(application: object) -> object:
    """typer builds the click command anew on every invoke (tens of ms); build it once."""
    return _COMMAND if application is app else typer.main.get_command(application)  # type: ignore[arg-type]


def run_case(case: Case, folder: Path) -> Outcome:
    """Build the case in ``folder``, run it with the funnel replaced, classify the answer."""
    runner = CliRunner()
    cwd = os.getcwd()
    previous = signal.signal(signal.SIGALRM, _alarm)
    started, cpu = time.perf_counter(), time.process_time()
    try:
        signal.setitimer(signal.ITIMER_REAL, HANG_SECONDS)
        args = case.build(folder)
        with (
            mock.patch("synth.funnel.synthesis._run_funnel", _refuse_run),
            mock.patch.object(typer.testing, "_get_command", _cached_command),
        ):
            result = runner.invoke(app, args)
            output, exception, code = result.output, result.exception, result.exit_code
            if code == 1 and _api_comparable(args):
                output, exception, code = _through_the_api(args, output, exception, code)
    except Hang:
        output, exception, code = "", Hang(), -1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(cwd)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
    return Outcome(case, _verdict(case, output, exception, code), seconds, cpu, output)


def _api_comparable(args: list[str]) -> bool:
    """A ``synth run`` whose options all have an API equivalent."""
    return args[0] == "run" and not {"--planner", "--workers"} & set(args)


def _through_the_api(
    args: list[str], output: str, exception: BaseException | None, code: int
) -> tuple[str, BaseException | None, int]:
    """The same run through ``synthesize()``: it must raise the SynthError the CLI printed."""
    from synth.exceptions import SynthError
    from synth.funnel.synthesis import synthesize
    from synth.model.library import load_library
    from synth.model.task import Task

    options = dict(itertools.pairwise(args[1:]))
    task_file = args[1] if len(args) > 1 and not args[1].startswith("-") else None
    try:
        task = Task.load(task_file) if task_file else Task.default()
        library = load_library(options.get("--library"))
        synthesize(task, library, workers=1, out=options.get("--out", "results"))
    except SynthError as e:
        if f"error: {e}" not in output:
            return f"{output}API said otherwise: {e}\n", exception, 3
        return output, exception, code
    except RunStarted:
        return output + "the API started the run\n", RunStarted(), code
    except Exception as e:  # the API must raise SynthError only
        return output + f"Traceback (API): {type(e).__name__}: {e}\n", e, code
    return output + "the API accepted it\n", RunStarted(), code


def _verdict(case: Case, output: str, exception: BaseException | None, code: int) -> str:
    if isinstance(exception, Hang):
        return "hang"
    if isinstance(exception, RunStarted) or code == 0:
        return "accepted"
    if "Traceback" in output or (exception is not None and not isinstance(exception, SystemExit)):
        return "traceback"
    lines = [line for line in output.splitlines() if line.strip()]
    if code == 2:  # click's usage error: "Error: Invalid value for '--opt': ..."
        errors = [line for line in lines if "Error" in line]
        named = errors and all(n in errors[-1] for n in case.names)
        return "clean" if named else "unclear"
    if code != 1:
        return "unclear"
    if (
        case.report
        and lines
        and all(
            line.startswith("tampered: ") or line.endswith("from what 'synth run' wrote")
            for line in lines
        )
    ):
        text = "\n".join(lines)
        return "clean" if all(n in text for n in case.names) else "unclear"
    if len(lines) == 1 and lines[0].startswith("error: "):
        return "clean" if all(n in lines[0] for n in case.names) else "unclear"
    return "unclear"


def run_all(cases: list[Case], root: Path) -> list[Outcome]:
    outcomes = []
    for i, case in enumerate(cases):
        folder = root / f"c{i}"
        folder.mkdir()
        outcomes.append(run_case(case, folder))
    return outcomes


def table(outcomes: list[Outcome]) -> str:
    """The issue's table: cases and outcomes per family."""
    rows = ["| corpus | cases | clean one-line error | traceback | hang | accepted | unclear |"]
    rows.append("|---|---|---|---|---|---|---|")
    for family in ("task", "module", "cli", "results"):
        counts = Counter(o.verdict for o in outcomes if o.case.family == family)
        total = sum(counts.values())
        rows.append(
            f"| {family} | {total} | {counts['clean']} | {counts['traceback']} | "
            f"{counts['hang']} | {counts['accepted']} | {counts['unclear']} |"
        )
    return "\n".join(rows)


def main() -> None:
    from synth.funnel.synthesis import synthesize
    from synth.model.library import load_library
    from tests.utils import small_library, small_task

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        library = small_library(root / "lib", ("B", "J1", "J2", "L1", "L3", "EE1"))
        source = root / "source"
        task = small_task(**{'method = "both"': 'method = "proposed"'})
        synthesize(task, load_library(library.path), workers=1, out=source, block_size=64)
        cases = corpus(source)
        (root / "cases").mkdir()
        started = time.perf_counter()
        outcomes = run_all(cases, root / "cases")
        print(table(outcomes))
        wall = time.perf_counter() - started
        slowest = max(outcomes, key=lambda o: o.seconds)
        print(
            f"{len(outcomes)} cases in {wall:.1f} s wall, "
            f"{sum(o.cpu for o in outcomes):.1f} s CPU; slowest {slowest.seconds:.2f} s wall "
            f"({slowest.case.family} {slowest.case.label!r}), "
            f"{max(o.cpu for o in outcomes):.2f} s CPU"
        )
        for o in outcomes:
            if o.verdict != "clean":
                print(o.describe())


if __name__ == "__main__":
    main()
