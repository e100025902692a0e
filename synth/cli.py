"""The ``synth`` command line: a thin layer over the public API.

Every domain error (a :class:`~synth.exceptions.SynthError`) becomes one line on stderr and
exit code 1, in :class:`_Commands`; usage errors are click's (exit code 2).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from typer.core import TyperGroup

from synth.exceptions import SynthError
from synth.model.limits import MAX_DOF, MAX_EXPORT, count_text

if TYPE_CHECKING:
    from synth.model.composition import Enumeration
    from synth.model.library import ModuleLibrary


class _Commands(TyperGroup):
    """The one place where domain errors become one line on stderr and exit code 1."""

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except SynthError as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(1) from None
        except OSError as e:  # a file the user named cannot be written or read
            where = f"{e.filename}: " if e.filename else ""
            typer.echo(f"error: {where}{e.strerror or e}", err=True)
            raise typer.Exit(1) from None


app = typer.Typer(
    cls=_Commands,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Task-driven configuration synthesis of modular robot manipulators.",
)

LibraryOption = Annotated[
    Path | None,
    typer.Option(
        "--library",
        "-l",
        help="Folder of module files, or a shipped library's name (paper, improv, "
        "timor_primitives; default: paper).",
        show_default=False,
    ),
]
MinDof = Annotated[int, typer.Option("--min-dof", min=1, max=MAX_DOF, help="Smallest DOF.")]
MaxDof = Annotated[int, typer.Option("--max-dof", min=1, max=MAX_DOF, help="Largest DOF.")]


def _library(path: Path | None) -> ModuleLibrary:
    from synth.model.library import load_library

    return load_library(path)


def _enumeration(library: Path | None, min_dof: int, max_dof: int) -> Enumeration:
    from synth.model.composition import Enumeration

    return Enumeration(_library(library), min_dof, max_dof)


@app.command()
def modules(library: LibraryOption = None) -> None:
    """Show a library's modules, like the paper's Table I."""
    from synth.io.library_table import module_table

    typer.echo(module_table(_library(library)))


@app.command()
def count(library: LibraryOption = None, min_dof: MinDof = 2, max_dof: MaxDof = 6) -> None:
    """Count the compositions per DOF and in total (eq. 2)."""
    from synth.io.report import format_table

    enumeration = _enumeration(library, min_dof, max_dof)
    rows = [[str(dof), str(n)] for dof, n in enumeration.counts_by_dof().items()]
    rows.append(["total", str(enumeration.size)])
    typer.echo(format_table(["DOF", "compositions"], rows))


@app.command("list")
def list_compositions(
    library: LibraryOption = None,
    min_dof: MinDof = 2,
    max_dof: MaxDof = 6,
    limit: Annotated[int, typer.Option(min=0, help="Most compositions to list (0: all).")] = 20,
    offset: Annotated[int, typer.Option(min=0, help="Compositions to skip first.")] = 0,
) -> None:
    """List compositions with their index k, in enumeration order."""
    enumeration = _enumeration(library, min_dof, max_dof)
    last = enumeration.size if limit == 0 else min(enumeration.size, offset + limit)
    for k in range(offset + 1, last + 1):
        composition = enumeration.at(k)
        typer.echo(f"{k}\t{composition.dof}\t{composition.name}")


@app.command()
def export(
    names: Annotated[
        list[str] | None,
        typer.Argument(help="Composition names, e.g. B-J1-L1-J1-L3-EE2.", show_default=False),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="URDF file to write (one composition).", show_default=False
        ),
    ] = None,
    directory: Annotated[
        Path | None,
        typer.Option(
            "--dir", "-d", help="Folder to write <name>.urdf files into.", show_default=False
        ),
    ] = None,
    indices: Annotated[
        str | None,
        typer.Option(
            "--indices",
            help="Also export an index range K1:K2 (inclusive), with --dir.",
            show_default=False,
        ),
    ] = None,
    library: LibraryOption = None,
    min_dof: MinDof = 1,
    max_dof: MaxDof = 99,
    format: Annotated[
        str,
        typer.Option(
            "--format",
            "-f",
            help="urdf, or mjcf (MuJoCo's compilation of the URDF; pip install 'synth[mjcf]').",
        ),
    ] = "urdf",
) -> None:
    """Write compositions as URDF (or MJCF) files."""
    from synth.exceptions import CompositionError
    from synth.io.folder import write_file
    from synth.model.assembly import assemble_urdf

    if format not in ("urdf", "mjcf"):
        raise CompositionError(f"--format {format!r}: valid formats are urdf and mjcf")
    if format == "mjcf":
        from synth.io.mjcf import export_mjcf as writer
    else:
        writer = assemble_urdf
    suffix = ".xml" if format == "mjcf" else ".urdf"

    enumeration = _enumeration(library, min_dof, max_dof)
    chosen = [enumeration.parse(n) for n in names or []]
    if indices:
        try:
            first, last = (int(part) for part in indices.split(":"))
        except ValueError:
            raise CompositionError(
                f"--indices {indices!r}: give K1:K2 with whole numbers, e.g. 1:100"
            ) from None
        if not 1 <= first <= last <= enumeration.size or last - first >= MAX_EXPORT:
            raise CompositionError(
                f"--indices {indices!r}: give 1 <= K1 <= K2 <= N = "
                f"{count_text(enumeration.size)} (for "
                f"DOF {min_dof} to {max_dof}), at most {MAX_EXPORT} at once"
            )
        chosen += [enumeration.at(k) for k in range(first, last + 1)]
    if not chosen:
        raise CompositionError("nothing to export: give composition names or --indices K1:K2")
    if output is not None:
        if len(chosen) != 1 or directory is not None:
            raise CompositionError("-o/--output writes one composition; use --dir for several")
        write_file(output, writer(chosen[0]))
        typer.echo(f"wrote {output}")
        return
    if directory is None:
        raise CompositionError(
            f"say where to write: -o FILE{suffix} for one composition, --dir DIR"
        )
    directory.mkdir(parents=True, exist_ok=True)
    for composition in chosen:
        write_file(directory / f"{composition.name}{suffix}", writer(composition))
    typer.echo(f"wrote {len(chosen)} {format.upper()} file(s) to {directory}")


@app.command()
def task(
    file: Annotated[
        Path | None,
        typer.Argument(
            help="Task file to check and show (default: the built-in task).", show_default=False
        ),
    ] = None,
    write: Annotated[
        Path | None,
        typer.Option(
            "--write",
            help="Write a built-in task's TOML here (--name), to start a task of your own.",
            show_default=False,
        ),
    ] = None,
    name: Annotated[
        str, typer.Option("--name", help="The built-in task to show or write (see --list).")
    ] = "paper",
    list_tasks: Annotated[bool, typer.Option("--list", help="List the built-in tasks.")] = False,
) -> None:
    """Check and show a task file, or list the built-in tasks, or write one out."""
    from synth.io.folder import write_file
    from synth.model.task import BUILT_IN_TASKS, Task, built_in_task_text

    if list_tasks:
        for key, about in BUILT_IN_TASKS.items():
            typer.echo(f"{key:12s} {about}")
        return
    if write is not None:
        write_file(write, built_in_task_text(name))
        typer.echo(f"wrote {write} (built-in task {name!r})")
        return
    t = Task.load(file) if file else Task.built_in(name)
    typer.echo(f"task {t.name!r} ({t.source})")
    typer.echo(f"  base {list(t.base_position)} rpy {list(t.base_rpy)}")
    if t.via or t.sequence:
        for k, w in enumerate(t.waypoints):
            change = f", picks {list(w.pick[0])} N" if w.pick else ", places" if w.place else ""
            oriented = f" rpy {list(w.rpy)}" if w.rpy is not None else ""
            typer.echo(f"  goal {k + 1} {w.name or ''} {list(w.position)}{oriented}{change}")
    else:
        typer.echo(f"  start {list(t.start.position)}  goal {list(t.goal.position)}")
    typer.echo(f"  payload force {list(t.force)} N, moment {list(t.moment)} N m")
    for o in t.obstacles:
        typer.echo(f"  obstacle {o.name or ''} {o.describe()}")
    if t.floor is not None:
        typer.echo(f"  floor at z = {t.floor.height:g} m")
    typer.echo(
        f"  dt {t.dt:g}, DOF {t.min_dof}..{t.max_dof}, planner {t.planner.method}, seed {t.seed}"
    )
    typer.echo(f"  objective {t.objective.text()}")


@app.command()
def run(
    task_file: Annotated[
        Path | None,
        typer.Argument(
            metavar="TASK",
            help="Task file (TOML); default: the seed paper's task.",
            show_default=False,
        ),
    ] = None,
    library: LibraryOption = None,
    builtin: Annotated[
        str | None,
        typer.Option(
            "--task",
            help="A built-in task by name instead of a file (synth task --list).",
            show_default=False,
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            "-w",
            min=1,
            help="Worker processes (default: all cores; 1: in-process).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[  # a str: Path('') would silently become the current folder
        str, typer.Option("--out", "-o", help="Results folder to write.")
    ] = "results",
    planner: Annotated[
        str | None,
        typer.Option(
            help=(
                "Obstacle planner: proposed, rrt, cascade (the task's planner.cascade in turn) "
                "or both (cascade, and TS-RRT beside it); default: the task's."
            ),
            show_default=False,
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars.")] = False,
    best: Annotated[
        int | None,
        typer.Option(
            "--best",
            min=1,
            help="Find the K best by the task's objective, provably, deciding compositions "
            "in ascending order of its module terms instead of all of them.",
            show_default=False,
        ),
    ] = None,
    resume: Annotated[
        str | None,
        typer.Option(
            "--resume",
            metavar="OUT",
            help="Continue the interrupted run in this results folder (same task, --planner "
            "and --library; checked): decided compositions are kept, the rest decided.",
            show_default=False,
        ),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="Run on a Dask cluster: its scheduler's address, e.g. tcp://HOST:8786 "
            "(pip install 'synth[dask]').",
            show_default=False,
        ),
    ] = None,
    dask_local: Annotated[
        int | None,
        typer.Option(
            "--dask-local",
            min=1,
            metavar="N",
            help="Run on a Dask LocalCluster of N worker processes started for the run.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run the synthesis funnel over every composition and write a results folder."""
    from dataclasses import replace

    from synth.exceptions import ResultsError, TaskError
    from synth.funnel.synthesis import synthesize
    from synth.io.progress import StageBars
    from synth.io.report import table_ii
    from synth.model.task import PLANNERS, Task

    folder = out if resume is None else resume
    if resume is not None and out not in ("results", resume):
        raise ResultsError(f"--resume {resume} and --out {out}: give one results folder")
    if scheduler is not None and dask_local is not None:
        raise ResultsError("--scheduler and --dask-local: give one Dask cluster")
    if task_file is not None and builtin is not None:
        raise TaskError("--task", "", "give a task file or --task NAME, not both")
    t = Task.load(task_file) if task_file else Task.built_in(builtin or "paper")
    if planner is not None:
        if planner not in PLANNERS:
            raise TaskError(
                "--planner", "", f"unknown planner {planner!r}; valid: {', '.join(PLANNERS)}"
            )
        t = replace(t, planner=replace(t.planner, method=planner))  # type: ignore[arg-type]
    lib = _library(library)
    with StageBars(enabled=not quiet) as bars:
        result = synthesize(
            t,
            lib,
            workers=workers,
            out=folder,
            progress=bars.update,
            best=best,
            resume=resume is not None,
            scheduler=scheduler,
            dask_local=dask_local,
        )
    typer.echo(
        f"task {t.name!r}, library {lib.name!r}: {result.total} compositions, "
        f"{result.workers} worker(s), {result.executor}"
    )
    from synth.io.report import planner_comparison, planner_table, planner_tally

    tally = planner_tally(result.planner_records())
    paper = t.is_default() and best is None
    typer.echo(table_ii(result.stages, result.total, paper=paper, planners=tally))
    if tally:
        typer.echo(planner_table(tally))
    _echo_ranking(result, best)
    comparison = planner_comparison(result)
    if comparison:
        typer.echo(comparison)
    typer.echo(f"{len(result.survivors)} survivor(s); results in {folder}/")
    if result.interrupted:
        typer.echo(
            f"interrupted: every decided composition is kept; continue with "
            f"synth run --resume {folder} (the same task and options)",
            err=True,
        )
        raise typer.Exit(130)


@app.command()
def explain(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
    name: Annotated[str, typer.Argument(help="Composition name.")],
) -> None:
    """Say what a run decided for one composition, and why."""
    from synth.io.results import explain_record

    typer.echo(explain_record(results, name))


@app.command()
def check(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
) -> None:
    """Re-check every survivor independently: yourdfpy FK of its URDF, limits, torques.

    First the folder is compared with what the run wrote (store, hashes, samples, limits);
    any difference is listed and the re-check does not run on tampered data.
    """
    from synth.io.integrity import verify_results
    from synth.io.recheck import recheck_results

    tampered = verify_results(results)
    for problem in tampered:
        typer.echo(f"tampered: {results}/{problem}")
    if tampered:
        typer.echo(f"{len(tampered)} difference(s) from what 'synth run' wrote", err=True)
        raise typer.Exit(1)
    reports = recheck_results(results)
    failed = [r for r in reports if not r.ok]
    for r in reports:
        typer.echo(r.describe())
    survivors = len({r.name for r in reports})
    typer.echo(
        f"{len(reports) - len(failed)} of {len(reports)} path(s) of {survivors} survivor(s) "
        "pass the re-check"
    )
    if failed:
        raise typer.Exit(1)


@app.command()
def plot(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
    name: Annotated[
        str | None,
        typer.Argument(
            help="A survivor to draw (Fig. 4); omit it for the funnel chart.", show_default=False
        ),
    ] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")] = Path(
        "fig.png"
    ),
) -> None:
    """Draw a survivor's paths like the paper's Fig. 4, or the funnel of stage counts."""
    from synth.io.plot import plot_funnel, plot_paths

    if name is None:
        plot_funnel(results, output)
    else:
        plot_paths(results, name, output)
    typer.echo(f"wrote {output}")


def _echo_ranking(result: Any, best: int | None) -> None:
    """The top of a run's ranking (5, or the K of --best) and, for --best, its proof."""
    from synth.io.ranking import ranking_table

    objective = result.task.objective
    top = result.ranked(limit=best or 5)
    if result.search is not None:
        typer.echo("(the stage counts above are those of the decided compositions)")
        typer.echo(result.search.describe())
    if top:
        typer.echo(f"top {len(top)} by {objective.text()}:")
        typer.echo(ranking_table(top, objective, result.library.currency))


@app.command("rank")
def rank_command(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
    by: Annotated[
        list[str] | None,
        typer.Option(
            "--by",
            help="A cost term to rank by; repeat for a lexicographic order "
            "(default: the run's objective).",
            show_default=False,
        ),
    ] = None,
    limit: Annotated[int, typer.Option(min=0, help="Most compositions to show (0: all).")] = 20,
) -> None:
    """Rank a run's survivors by cost terms, from its record store (nothing is rerun)."""
    from synth.io.ranking import rank_results, ranking_table

    objective, ranked, currency = rank_results(results, by or (), limit or None)
    typer.echo(f"{len(ranked)} survivor(s) by {objective.text()}:")
    typer.echo(ranking_table(ranked, objective, currency))


@app.command()
def view(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
    name: Annotated[
        str | None,
        typer.Argument(
            help="Composition to show first (a survivor, or a rejected one at its failure).",
            show_default=False,
        ),
    ] = None,
    host: Annotated[
        str, typer.Option(help="Address to listen on (127.0.0.1: this machine only).")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option(min=1, max=65535, help="Port to listen on.")] = 8080,
) -> None:
    """Serve an interactive 3D view of the results in the browser (pip install '.[view]')."""
    import time

    from synth.io.view import serve

    viewer = serve(results, name, host=host, port=port)
    typer.echo(f"synth view: open http://{host}:{viewer.server.get_port()} (Ctrl-C stops)")
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        viewer.server.stop()


@app.command("report")
def report_command(
    results: Annotated[Path, typer.Argument(help="Results folder of 'synth run'.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="HTML file to write.")] = Path(
        "report.html"
    ),
    best: Annotated[
        int, typer.Option(min=0, help="Survivors to show in the 3D scene, best first.")
    ] = 10,
) -> None:
    """Write one self-contained HTML report: Table II, funnel, survivors, 3D playback."""
    from synth.io.report_html import write_report

    path = write_report(results, output, best=best)
    typer.echo(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")


@app.command("import-modules")
def import_modules_command(
    modules: Annotated[Path, typer.Argument(help="A Timor/CoBRA module set (modules.json).")],
    output: Annotated[Path, typer.Option("--output", "-o", help="The kit folder to write.")],
    drop: Annotated[
        list[str] | None,
        typer.Option(
            help="A field whose facts may be left out (gearRatio, motorInertia, "
            "limits.acceleration, ignore_collisions, header); repeat. They go to IMPORT.md.",
            show_default=False,
        ),
    ] = None,
    cap_infinite: Annotated[
        float | None,
        typer.Option(help="Replace infinite efforts and velocities by this value.", min=0.0),
    ] = None,
    balance_inertia: Annotated[
        bool,
        typer.Option(help="Raise inertias that break the triangle inequality until they hold."),
    ] = False,
    min_moving_mass: Annotated[
        float | None,
        typer.Option(help="Give massless bodies that a joint moves this mass [kg].", min=0.0),
    ] = None,
    meshes: Annotated[
        str, typer.Option(help="copy: mesh files into the kit; relative: name them in place.")
    ] = "copy",
) -> None:
    """Convert a Timor/CoBRA module set into a synth module library (one file per module)."""
    from synth.exceptions import KitImportError
    from synth.model.library import load_library
    from synth.model.timor import import_modules, write_kit

    if meshes not in ("copy", "relative"):
        raise typer.BadParameter("--meshes is copy or relative")
    try:
        result = import_modules(
            modules,
            drop=drop or (),
            cap_infinite=cap_infinite,
            balance_inertia=balance_inertia,
            min_moving_mass=min_moving_mass,
        )
    except KitImportError as e:
        for line in e.problems:
            typer.echo(f"error: {line}", err=True)
        raise typer.Exit(1) from None
    write_kit(result, output, meshes=meshes)
    library = load_library(output)  # every module file loads, or the error names it
    typer.echo(
        f"wrote {len(library)} modules to {output} ({len(result.dropped)} fact(s) dropped, "
        f"{len(result.adjusted)} value(s) adjusted: {output / 'IMPORT.md'})"
    )


def main() -> None:
    """Entry point of the ``synth`` command."""
    app(prog_name="synth")
