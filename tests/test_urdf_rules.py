"""Module numbers: what synth accepts, urdfdom (through Pinocchio) reads as the same value."""

from __future__ import annotations

import pinocchio as pin
import pytest

from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.urdf_rules import parse_number

ACCEPTED = ["80", "80.", "80.0", "+80", "8e1", "8E+1", "800e-1", ".8e2", "080", "80.000001"]
REFUSED_BY_BOTH = ["80 ", " 80 ", "8_0", "\u0668\u0660", "\uff18\uff10", "0x50", "eighty", "8,0"]


def _effort(library, text: str) -> float | None:
    urdf = assemble_urdf(Enumeration(library, 1, 2).parse("B-J1-L1-EE1"))
    try:
        model = pin.buildModelFromXML(urdf.replace('effort="80"', f'effort="{text}"'))
    except (RuntimeError, ValueError):
        return None
    return float(model.effortLimit[0])


@pytest.mark.parametrize("text", ACCEPTED)
def test_accepted_numbers_read_the_same_in_urdfdom(library, text):
    value = parse_number(text)
    assert value is not None and _effort(library, text) == value


@pytest.mark.parametrize("text", REFUSED_BY_BOTH)
def test_numbers_urdfdom_refuses_are_refused(library, text):
    assert parse_number(text) is None and _effort(library, text) is None


def test_a_leading_space_is_refused_though_urdfdom_reads_it(library):
    # urdfdom's strToDouble skips leading white space and fails on trailing: synth refuses
    # both, so that a scalar attribute means the same to every reader.
    assert _effort(library, " 80") == 80.0 and parse_number(" 80") is None
