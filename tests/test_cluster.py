"""The Dask backend: a LocalCluster gives the local executor's verdicts; its one-line errors.

The cluster tests need the ``dask`` extra (``pip install '.[dask]'``) and are skipped without
it; ``.ci/run`` installs it and runs them. The missing-extra error is tested either way.
"""

from __future__ import annotations

import builtins
import contextlib
import importlib.util
import json
import sqlite3
from collections.abc import Iterator

import pytest
from typer.testing import CliRunner

from synth.cli import app
from synth.exceptions import MissingExtraError
from synth.funnel.synthesis import synthesize
from synth.io.results import DATABASE, read_summary
from synth.model.library import load_library
from tests.utils import SMALL_TASK, small_task, without_seconds

PROPOSED = {'method = "both"': 'method = "proposed"'}


def verdicts(folder):
    rows = sqlite3.connect(folder / DATABASE).execute(
        "SELECT idx, name, stage, passed, reason, data FROM compositions ORDER BY idx"
    )
    return [(*row[:5], without_seconds(json.loads(row[5]))) for row in rows]


def test_without_dask_the_scheduler_option_names_the_extra(monkeypatch, tmp_path):
    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(MissingExtraError, match=r"pip install 'synth\[dask\]'"):
        synthesize(small_task(), load_library(), scheduler="tcp://127.0.0.1:8786")
    task_file = tmp_path / "small.toml"
    task_file.write_text(SMALL_TASK)
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["run", str(task_file), "--scheduler", "tcp://127.0.0.1:8786", "-o", str(out)]
    )
    assert result.exit_code == 1 and len(result.output.strip().splitlines()) == 1
    assert "synth[dask]" in result.output and not out.exists()  # refused before any file


needs_dask = pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="needs the dask extra: pip install '.[dask]'",
)


@needs_dask
@pytest.mark.parametrize("address", ["tcp://127.0.0.1:9", "no-port-here"])
def test_an_unknown_scheduler_address_is_one_line(monkeypatch, tmp_path, address):
    from synth.funnel import cluster

    monkeypatch.setattr(cluster, "CONNECT_SECONDS", 1)
    task_file = tmp_path / "small.toml"
    task_file.write_text(SMALL_TASK)
    result = CliRunner().invoke(
        app, ["run", str(task_file), "--scheduler", address, "-o", str(tmp_path / "out")]
    )
    assert result.exit_code == 1, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and f"--scheduler {address}: cannot reach" in lines[0], lines


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The small funnel on local processes."""
    out = tmp_path_factory.mktemp("local")
    result = synthesize(small_task(**PROPOSED), load_library(), workers=2, out=out, block_size=64)
    return result, out


@needs_dask
def test_a_local_cluster_gives_the_local_executors_verdicts(tmp_path, local):
    result, out = local
    task = small_task(**PROPOSED)
    dask = synthesize(task, load_library(), dask_local=2, out=tmp_path, block_size=64)
    assert dask.executor == "dask" and dask.workers == 2 and result.executor == "local processes"
    assert verdicts(tmp_path) == verdicts(out)
    assert read_summary(tmp_path)["survivors"] == result.survivor_names
    assert [(s.name, s.entered, s.remaining) for s in dask.stages] == [
        (s.name, s.entered, s.remaining) for s in result.stages
    ]


@needs_dask
def test_a_scheduler_address_runs_on_its_workers(tmp_path, local):
    _, out = local
    with distributed_cluster(2) as address:
        dask = synthesize(
            small_task(**PROPOSED), load_library(), scheduler=address, out=tmp_path, block_size=64
        )
    assert dask.executor == "dask" and dask.workers == 2
    assert verdicts(tmp_path) == verdicts(out)


@contextlib.contextmanager
def distributed_cluster(workers: int) -> Iterator[str]:
    """A LocalCluster's scheduler address, as 'dask scheduler' and 'dask worker' would give."""
    from distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, dashboard_address=None, silence_logs=50
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()
