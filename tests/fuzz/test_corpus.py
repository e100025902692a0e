"""The hostile-input corpus: every case is refused with one line, quickly, and starts no run.

About 1,250 seeded cases (tasks, module libraries, CLI calls, damaged results folders) go
through the CLI in-process (and each `synth run` also through `synthesize()`, which must
raise the same error) with the funnel replaced by a tripwire (``RunStarted``); the
assertions are those of ``runner._verdict``: exit code 1 (click's usage errors: 2), exactly one
``error:`` line naming the file and the field, no traceback, no run, each case well under 5 s
of CPU.
"""

from __future__ import annotations

import math
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.exceptions import ModuleError, TaskError
from synth.funnel.synthesis import synthesize
from synth.model.library import load_library
from synth.model.limits import task_bound
from synth.model.task import Task, default_task_text
from synth.model.urdf_rules import parse_number
from tests.fuzz.corpus import PAPER, corpus, to_toml
from tests.fuzz.runner import SLOW_SECONDS, run_all, table
from tests.utils import small_library, small_task


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    library = small_library(root / "lib", ("B", "J1", "J2", "L1", "L3", "EE1"))
    source = root / "source"
    task = small_task(**{'method = "both"': 'method = "proposed"'})
    assert synthesize(task, load_library(library.path), workers=1, out=source, block_size=64)
    cases = corpus(source)
    (root / "cases").mkdir()
    return run_all(cases, root / "cases")


def test_the_corpus_is_large_and_covers_every_family(outcomes):
    families = {o.case.family for o in outcomes}
    assert len(outcomes) >= 1000 and families == {"task", "module", "cli", "results"}


@pytest.mark.parametrize("family", ["task", "module", "cli", "results"])
def test_every_hostile_input_gets_one_clear_line(outcomes, family):
    mine = [o for o in outcomes if o.case.family == family]
    bad = [o.describe() for o in mine if o.verdict != "clean"]
    assert not bad, f"{len(bad)} of {len(mine)}:\n" + "\n".join(bad[:20]) + "\n" + table(outcomes)


def test_no_case_is_slow(outcomes):
    slow = [o.describe() for o in outcomes if o.cpu > SLOW_SECONDS]
    assert not slow, slow


# --------------------------------------------------------------------------- properties

_DEFAULT = tomllib.loads(default_task_text())
_FIELDS = [("path", "dt"), ("ik", "seeds"), ("planner", "check_factor"), ("dof", "max")]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    field=st.sampled_from(_FIELDS),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**80), max_value=2**80),
        st.text(max_size=5),
        st.booleans(),
    ),
)
def test_any_value_gives_a_task_or_one_task_error(field, value):
    table_name, key = field
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in _DEFAULT.items()}
    data[table_name][key] = value
    try:
        task = Task.from_toml(to_toml(data), source="t.toml")
    except TaskError as e:
        assert "\n" not in str(e) and str(e).startswith("t.toml:")
        return
    bound = task_bound(f"{table_name}.{key}")
    assert bound is not None and isinstance(value, int | float) and not isinstance(value, bool)
    assert bound.low <= value <= bound.high and task.source == "t.toml"


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=12))
def test_module_numbers_are_ascii_decimals_that_float_reads_alike(text):
    value = parse_number(text)
    if value is None:
        return
    assert text.isascii() and text == text.strip() and "_" not in text
    assert value == float(text)


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, width=64))
def test_every_finite_float_written_by_repr_parses_back(x):
    assert parse_number(repr(x)) == x or math.isinf(parse_number(repr(x)) or 0.0)


def test_module_files_hidden_and_upper_case(tmp_path):
    folder = tmp_path / "lib"
    small_library(folder, ("B", "J1", "L1", "EE1"))
    (folder / ".J9.xml").write_text("not even xml")
    assert "J9" not in load_library(folder)  # hidden files are skipped
    (folder / "J3.XML").write_text((PAPER / "J1.xml").read_text())
    with pytest.raises(Exception, match=r"J3.XML: module files end in '.xml'"):
        load_library(folder)


def test_a_deep_chain_of_links_is_checked_in_linear_time(tmp_path):
    import time

    def chain(n: int) -> str:
        links = "".join(f'<link name="${{prefix}}l{i}"/>' for i in range(n))
        joints = "".join(
            f'<joint name="${{prefix}}j{i}" type="fixed"><parent link="${{prefix}}l{i}"/>'
            f'<child link="${{prefix}}l{i + 1}"/></joint>'
            for i in range(n - 1)
        )
        return f'<module name="L9" kind="link" in="l0" out="l{n - 1}">{links}{joints}</module>'

    from synth.model.module import parse_module

    times = []
    for n in (1000, 4000):
        started = time.process_time()
        with pytest.raises(ModuleError, match="collision"):
            parse_module(tmp_path / "L9.xml", chain(n))
        times.append(time.process_time() - started)
    assert times[1] < 8 * times[0] + 0.05  # quadratic would be 16 times
