"""Enumeration (eq. 2): closed-form counts, order, random access and names."""

from __future__ import annotations

import itertools
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.exceptions import CompositionError
from synth.model.composition import Enumeration, count_compositions, parse_composition
from synth.model.library import load_library
from tests.utils import PAPER


def test_paper_count(library):
    assert count_compositions(library, 2, 6) == 18660
    assert Enumeration(library).counts_by_dof() == {2: 12, 3: 72, 4: 432, 5: 2592, 6: 15552}


def test_enumeration_is_lazy(library):
    first = next(iter(Enumeration(library, 2, 60)))  # ~10^46 compositions
    assert first.index == 1 and first.name == "B-J1-L1-EE1"


def test_order_and_random_access(library):
    enumeration = Enumeration(library, 2, 4)
    listed = list(enumeration)
    assert [c.index for c in listed] == list(range(1, len(enumeration) + 1))
    assert listed[0].name == "B-J1-L1-EE1" and listed[1].name == "B-J1-L1-EE2"
    for composition in listed[::7]:
        assert enumeration.at(composition.index).name == composition.name
        assert enumeration.index_of(composition.modules) == composition.index
    assert [c.dof for c in listed] == sorted(c.dof for c in listed)


def test_names_round_trip(library):
    enumeration = Enumeration(library)
    for k in (1, 18, 500, 9000, 18660):
        composition = enumeration.at(k)
        assert enumeration.parse(composition.name).index == k
    assert enumeration.parse("B-J1-L1-J1-L3-EE2").name == "B-J1-L1-J1-L3-EE2"


@pytest.mark.parametrize(
    ("name", "phrase"),
    [
        ("B-J1-L9-EE1", "unknown module 'L9'"),
        ("B-L1-J1-EE1", "base-link-joint-end_effector"),
        ("B-J1-L1", "base-joint-link"),
        ("B-EE1", "at least one joint-link pair"),
        ("J1-B-L1-EE1", "joint-base-link-end_effector"),
    ],
)
def test_bad_names(library, name, phrase):
    with pytest.raises(CompositionError, match=phrase):
        parse_composition(name, library)


def test_dof_out_of_range(library):
    with pytest.raises(CompositionError, match="outside the range"):
        Enumeration(library, 2, 3).parse("B-J1-L1-J1-L1-J1-L1-EE1")


def test_index_out_of_range(library):
    with pytest.raises(CompositionError, match="valid: 1 to 18660"):
        Enumeration(library).at(18661)


def _library(tmp_path, joints: int, links: int, ees: int, prismatic_ee: bool):
    """A library with the given numbers of modules (copies of the shipped ones, renamed)."""
    folder = tmp_path / f"lib_{joints}_{links}_{ees}_{prismatic_ee}"
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir()
    shutil.copy(PAPER / "B.xml", folder / "B.xml")
    for kind, source, count in (("J", "J1", joints), ("L", "L2", links), ("E", "EE1", ees)):
        text = (PAPER / f"{source}.xml").read_text()
        for i in range(count):
            name = f"{kind}{i}"
            (folder / f"{name}.xml").write_text(text.replace(f'name="{source}"', f'name="{name}"'))
    if prismatic_ee:  # a 0-DOF end effector: the last module of a composition adds no DOF
        text = (PAPER / "L2.xml").read_text()
        (folder / "Z.xml").write_text(
            text.replace('name="L2"', 'name="Z"').replace('kind="link"', 'kind="end_effector"')
        )
    return load_library(folder)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    joints=st.integers(1, 3),
    links=st.integers(1, 3),
    ees=st.integers(1, 2),
    zero_dof_ee=st.booleans(),
    min_dof=st.integers(1, 4),
    span=st.integers(0, 3),
)
def test_count_equals_closed_form(tmp_path, joints, links, ees, zero_dof_ee, min_dof, span):
    """Eq. (2) per end-effector DOF equals the number of compositions enumerated."""
    library = _library(tmp_path, joints, links, ees, zero_dof_ee)
    max_dof = min_dof + span
    enumeration = Enumeration(library, min_dof, max_dof)
    listed = list(enumeration)
    closed = 0
    for ee in library.end_effectors:
        x = ee.dof
        closed += sum(
            joints**i * links**i for i in range(1, max_dof + 1) if min_dof <= i + x <= max_dof
        )
    assert len(listed) == len(enumeration) == closed
    assert len({c.name for c in listed}) == len(listed)
    assert all(min_dof <= c.dof <= max_dof for c in listed)
    for c in itertools.islice(listed, 0, None, 5):
        assert enumeration.at(c.index).name == c.name


def test_a_run_of_indices_equals_at_across_lengths(library):
    """``Enumeration.run`` steps from one index; it must give what ``at`` gives, also across
    the change from one number of modules to the next and at the end."""
    enumeration = Enumeration(library, 1, 6)
    n = len(enumeration)
    for first, last in [(1, 40), (100, 700), (3000, 4200), (n - 30, n), (n - 5, n + 10)]:
        run = enumeration.run(first, last)
        expected = [enumeration.at(k) for k in range(first, min(last, n) + 1)]
        assert [(c.index, c.name) for c in run] == [(c.index, c.name) for c in expected]
