"""What a module fragment may contain: the URDF vocabulary, strict numbers and their bounds.

A fragment passes into every composition's URDF unchanged, and both Pinocchio (urdfdom) and
ROS consumers read it, so synth accepts only what it can check and what every consumer reads
the same way:

* no DOCTYPE (so no entities, internal or external), no processing instructions, no
  namespaced elements or attributes (so no XInclude);
* every element and attribute is known URDF; those synth does not interpret (``<dynamics>``,
  ``<calibration>``, ``<safety_controller>``, visual materials) are checked and passed through
  unchanged; ``<mimic>`` is refused (Pinocchio ignores it, ROS honours it);
* numbers are ASCII decimals (``80``, ``-0.5``, ``1e-3``): ``float()`` also takes ``8_0``,
  Arabic-Indic and full-width digits and surrounding spaces, which urdfdom refuses or reads
  otherwise. A scalar attribute is one number without spaces; a vector's numbers are
  separated by ASCII spaces, tabs or newlines;
* every number within a bound (``NUMBER_BOUNDS``) that keeps the geometry, the IK and the
  collision model within double precision and finite work.
"""

from __future__ import annotations

import math
import re

NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
SEPARATORS = re.compile(r"[ \t\r\n]+")

MAX_MODULE_NAME = 16  # characters: a 6-DOF composition's file name stays far below 255 bytes
MAX_ELEMENT_NAME = 64  # characters of a link or joint name
MAX_MODULE_FILES = 256

MODULE_ATTRIBUTES: frozenset[str] = frozenset({"name", "kind", "in", "out", "price"})
"""Attributes of the ``<module>`` root element."""

ELEMENTS: dict[str, dict[str, frozenset[str]]] = {
    # parent tag -> {child tag: its attributes}
    "link": {
        "visual": frozenset({"name"}),
        "collision": frozenset({"name"}),
        "inertial": frozenset(),
    },
    "visual": {
        "origin": frozenset({"xyz", "rpy"}),
        "geometry": frozenset(),
        "material": frozenset({"name"}),
    },
    "collision": {"origin": frozenset({"xyz", "rpy"}), "geometry": frozenset()},
    "geometry": {
        "box": frozenset({"size"}),
        "cylinder": frozenset({"radius", "length"}),
        "sphere": frozenset({"radius"}),
        "mesh": frozenset({"filename", "scale"}),
    },
    "material": {"color": frozenset({"rgba"}), "texture": frozenset({"filename"})},
    "inertial": {
        "origin": frozenset({"xyz", "rpy"}),
        "mass": frozenset({"value"}),
        "inertia": frozenset({"ixx", "ixy", "ixz", "iyy", "iyz", "izz"}),
    },
    "joint": {
        "origin": frozenset({"xyz", "rpy"}),
        "parent": frozenset({"link"}),
        "child": frozenset({"link"}),
        "axis": frozenset({"xyz"}),
        "limit": frozenset({"lower", "upper", "effort", "velocity"}),
        "dynamics": frozenset({"damping", "friction"}),
        "calibration": frozenset({"rising", "falling", "reference_position"}),
        "safety_controller": frozenset(
            {"soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"}
        ),
    },
}
"""The URDF elements a fragment may hold under each element, with their attributes."""

TOP_ATTRIBUTES = {"link": frozenset({"name"}), "joint": frozenset({"name", "type"})}

CONNECTOR_ATTRIBUTES: frozenset[str] = frozenset({"name", "frame", "type", "size", "gender"})
"""Attributes of a ``<connector>`` (synth's element, removed from the assembled URDF)."""
MAX_CONNECTOR_SIZES = 8  # numbers in a connector's ``size``
MAX_MODULE_JOINTS = 4
"""Most moving joints in one module (Schunk's Powerball modules hold two)."""

REFUSED = {
    "mimic": "<mimic> is not supported: Pinocchio ignores it and ROS honours it, so the two "
    "would disagree on the robot; give each joint its own module",
    "transmission": "<transmission> is not supported in a module",
    "gazebo": "<gazebo> is not supported in a module",
}

_POSITION = 100.0  # [m]
_ANGLE = 4 * math.pi  # [rad]
NUMBER_BOUNDS: dict[tuple[str, str], tuple[float, float]] = {
    ("origin", "xyz"): (-_POSITION, _POSITION),
    ("origin", "rpy"): (-_ANGLE, _ANGLE),
    ("axis", "xyz"): (-1.0, 1.0),
    ("module", "price"): (0.0, 1e12),  # in the library's currency
    ("limit", "effort"): (0.0, 1e6),  # [N m] or [N]
    ("limit", "velocity"): (0.0, 1e4),  # [rad/s] or [m/s]
    ("box", "size"): (0.0, 2 * _POSITION),
    ("cylinder", "radius"): (0.0, 10.0),
    ("cylinder", "length"): (0.0, 2 * _POSITION),
    ("sphere", "radius"): (0.0, 10.0),
    ("mesh", "scale"): (-1e3, 1e3),
    ("color", "rgba"): (0.0, 1.0),
    ("mass", "value"): (0.0, 1e4),  # [kg]
    **{("inertia", k): (-1e4, 1e4) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    ("connector", "size"): (-1e6, 1e6),
    ("dynamics", "damping"): (0.0, 1e6),
    ("dynamics", "friction"): (0.0, 1e6),
    **{("calibration", k): (-1e3, 1e3) for k in ("rising", "falling", "reference_position")},
    **{
        ("safety_controller", k): (-1e6, 1e6)
        for k in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")
    },
}
"""Bounds of the numbers of a fragment, by (element, attribute)."""

POSITIVE = frozenset(
    {
        ("limit", "effort"),
        ("limit", "velocity"),
        ("cylinder", "radius"),
        ("cylinder", "length"),
        ("sphere", "radius"),
    }
)
"""Numbers that must be > 0 (checked before their bound, for a plainer message)."""
NON_NEGATIVE = frozenset({("mass", "value")})

LIMIT_BOUNDS = {"revolute": (-_ANGLE, _ANGLE), "prismatic": (-10.0, 10.0)}
"""Bounds of a moving joint's lower and upper limits [rad] or [m], by joint type."""

VECTOR_SIZES: dict[tuple[str, str], int] = {
    ("origin", "xyz"): 3,
    ("origin", "rpy"): 3,
    ("axis", "xyz"): 3,
    ("box", "size"): 3,
    ("mesh", "scale"): 3,
    ("color", "rgba"): 4,
}
"""Attributes that hold several numbers; every other numeric attribute holds one."""


def parse_number(text: str) -> float | None:
    """The value of an ASCII decimal without spaces, or None when ``text`` is not one."""
    if not NUMBER.match(text):
        return None
    return float(text)


def split_vector(text: str) -> list[str]:
    """The parts of a vector attribute, split on ASCII whitespace."""
    stripped = text.strip(" \t\r\n")
    return SEPARATORS.split(stripped) if stripped else []
