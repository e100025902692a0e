"""Module files: every shipped module parses; every malformed case gives its one clear error."""

from __future__ import annotations

import numpy as np
import pytest

from synth.exceptions import ModuleError
from synth.model.module import parse_module
from tests.utils import PAPER

J1 = (PAPER / "J1.xml").read_text()
L1 = (PAPER / "L1.xml").read_text()


def test_every_shipped_module_parses(library):
    assert [m.name for m in library] == ["B", "J1", "J2", "L1", "L2", "L3", "EE1", "EE2"]
    for spec in library:
        assert spec.path.exists()
        assert "${prefix}" in spec.template
        assert spec.radius == pytest.approx(0.1)


def test_table_i_values(library):
    """Lengths, limits and efforts as in the seed paper's Table I."""
    expected = {"L1": 0.75, "L2": 0.75, "L3": 0.75, "J1": 0.25, "J2": 0.25, "EE1": 0.2, "EE2": 0.2}
    for name, length in expected.items():
        assert library[name].nominal_length == pytest.approx(length)
    assert library["J2"].length == pytest.approx(0.45)  # prismatic at its maximum (eq. 3)
    assert library["EE2"].length == pytest.approx(0.3)
    j1, j2, ee1, ee2 = (library[n].joint for n in ("J1", "J2", "EE1", "EE2"))
    assert (j1.type, j1.effort, j1.lower, j1.upper) == ("revolute", 80, -np.pi, np.pi)
    assert (j2.type, j2.effort, j2.lower, j2.upper) == ("prismatic", 75, 0.0, 0.2)
    assert (ee1.type, ee1.effort) == ("revolute", 75)
    assert (ee2.type, ee2.effort, ee2.upper) == ("prismatic", 70, 0.1)


def test_inertias_are_solid_cylinders(library):
    """The documented inertias equal m (3 r^2 + h^2) / 12 and m r^2 / 2 of each cylinder."""
    from lxml import etree

    for spec in library:
        root = etree.fromstring(spec.path.read_bytes())
        for link in root.iter("link"):
            inertial = link.find("inertial")
            if inertial is None:
                continue
            m = float(inertial.find("mass").get("value"))
            cylinder = link.find("visual/geometry/cylinder")
            r, h = float(cylinder.get("radius")), float(cylinder.get("length"))
            inertia = inertial.find("inertia")
            assert float(inertia.get("ixx")) == pytest.approx(
                m * (3 * r * r + h * h) / 12, rel=1e-5
            )
            assert float(inertia.get("izz")) == pytest.approx(m * r * r / 2, rel=1e-5)


def _dh_roles(T: np.ndarray) -> dict[str, float]:
    """a (along the common normal), alpha, and the offsets along z_in and z_out of a link."""
    z_in, z_out, p = np.array([0.0, 0.0, 1.0]), T[:3, 2], T[:3, 3]
    alpha = float(np.degrees(np.arccos(np.clip(z_in @ z_out, -1, 1))))
    return {
        "alpha": alpha,
        "along_z_in": float(p @ z_in),
        "along_z_out": float(p @ z_out),
        "along_y_in": float(p[1]),
        "length": float(np.linalg.norm(p)),
    }


def test_link_dh_roles_match_design(library):
    """L1: 0.75 m along the incoming y, out z along it (|alpha| 90); L2: straight (alpha 0);
    L3: 0.75 m along the incoming z, then a 90 deg twist."""
    l1, l2, l3 = (_dh_roles(library[n].T_in_out()) for n in ("L1", "L2", "L3"))
    assert l1["alpha"] == pytest.approx(90)
    assert l1["along_y_in"] == pytest.approx(0.75) and l1["along_z_in"] == pytest.approx(0)
    assert l1["along_z_out"] == pytest.approx(0.75)  # the chain continues along the link
    assert l2["alpha"] == pytest.approx(0) and l2["along_z_in"] == pytest.approx(0.75)
    assert l3["alpha"] == pytest.approx(90) and l3["along_z_in"] == pytest.approx(0.75)
    assert l3["along_z_out"] == pytest.approx(0)  # the next joint turns across the link
    for roles in (l1, l2, l3):
        assert roles["length"] == pytest.approx(0.75)


@pytest.mark.parametrize(
    ("text", "element", "phrase"),
    [
        (J1.replace("</module>", ""), "", "malformed XML"),
        (J1.replace('kind="joint"', 'kind="gripper"'), "<module", "unknown kind 'gripper'"),
        (J1.replace('in="in"', 'in="base_flange"'), "<module", "'in' frame 'base_flange'"),
        (J1.replace(' out="out"', ""), "<module", "missing attribute 'out'"),
        (
            J1.replace(
                '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="80" '
                'velocity="2.0"/>',
                "",
            ),
            '<joint name="${prefix}joint">',
            "needs <limit",
        ),
        (
            J1.replace(
                'lower="-3.141592653589793" upper="3.141592653589793"', 'lower="1.0" upper="0.5"'
            ),
            "<limit>",
            "lower (1) must be < upper (0.5)",
        ),
        (J1.replace('effort="80"', 'effort="nan"'), "<limit>", "'effort' must be a finite number"),
        (J1.replace('effort="80"', 'effort="inf"'), "<limit>", "'effort' must be a finite number"),
        (
            J1.replace('xyz="0 0 0.25" rpy="0 0 0"', 'xyz="0 0 NaN" rpy="0 0 0"'),
            "<origin>",
            "'xyz' must be a finite number",
        ),
        (J1.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'), "<axis>", "axis is zero"),
        (J1.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0.5"/>'), "<axis>", "norm 0.5"),
        (
            J1.replace('<mass value="2.0"/>', '<mass value="-2.0"/>'),
            "<mass>",
            "'value' must be >= 0",
        ),
        (J1.replace('izz="0.01"', 'izz="-0.01"'), "<inertia>", "'izz' must be >= 0"),
        (J1.replace('ixy="0"', 'ixy="0.5"'), "<inertia>", "not positive semi-definite"),
        (
            J1.replace(
                '<link name="${prefix}out"/>',
                '<link name="${prefix}out"/>\n<link name="${prefix}rotor"/>',
            ),
            "<link",
            "duplicate link name",
        ),
        (J1.replace('type="revolute"', 'type="continuous"'), "<joint", "not supported"),
        (J1.replace('name="${prefix}rotor"', 'name="rotor"', 1), "<link", "must be '${prefix}'"),
        (J1.replace("${prefix}in", "${prefx}in", 1), "<module", "unknown placeholder"),
        (
            J1.replace(
                '<cylinder radius="0.1" length="0.25"/></geometry>\n    </collision>',
                '<box size="0.1 0.1 0.1"/></geometry>\n    </collision>',
            ),
            "<collision>",
            "must be a <cylinder>",
        ),
        (J1.replace('type="fixed"', 'type="prismatic"'), "<joint", "needs an explicit <axis"),
        (
            L1.replace('kind="link"', 'kind="joint"'),
            "<module",
            "has 1 to 4 moving joint(s), this one has 0",
        ),
        (
            J1.replace('<child link="${prefix}out"/>', '<child link="${prefix}elsewhere"/>'),
            "<child>",
            "does not define",
        ),
    ],
)
def test_malformed_module_gives_one_clear_error(tmp_path, text, element, phrase):
    path = tmp_path / "J1.xml"
    path.write_text(text)
    with pytest.raises(ModuleError) as info:
        parse_module(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert phrase in message, message
    assert element in message, message
    assert "\n" not in message


def test_error_names_the_line(tmp_path):
    path = tmp_path / "J1.xml"
    path.write_text(J1.replace('effort="80"', 'effort="-80"'))
    with pytest.raises(ModuleError) as info:
        parse_module(path)
    line = next(i for i, text in enumerate(J1.splitlines(), 1) if 'effort="80"' in text)
    assert info.value.line == line
    assert f"J1.xml:{line}:" in str(info.value)


def test_dtd_entities_are_refused(tmp_path):
    evil = J1.replace(
        '<?xml version="1.0"?>',
        '<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    ).replace("Revolute joint", "&x;")
    path = tmp_path / "J1.xml"
    path.write_text(evil)
    with pytest.raises(ModuleError, match="DOCTYPE") as info:
        parse_module(path)
    assert info.value.line == 2 and "root:" not in str(info.value)
