"""Import of Timor / CoBRA module sets (``modules.json``) as synth module fragments.

A Timor module is bodies (mass, inertia about the centre of mass ``r_com``, visual and
collision geometry, connectors with a pose, type, size and gender) joined by joints
(``poseParent``, motion about or along z, ``poseChild``). Two connectors mate with a rotation
of pi about x between their frames; synth's in frame is the in connector's frame turned by
that rotation (its z axis points into the module, along the chain) and its out frame is the
out connector's frame, so attaching in to out with the identity reproduces Timor's assembly.

Each module becomes one fragment: a link per body (its frame the body's frame, or for a body
after a joint the joint's frame, ``poseChild`` folded into the body's contents), the ``in``
and ``out`` links, joints with their limits, visuals as they are (meshes by relative path),
and collision cylinders that contain every collision shape (:mod:`synth.model.meshes`;
spheres and boxes by their enclosing cylinder). Kinds follow Timor's classification (a
``base`` connector: base; an ``eef`` connector: end effector; joints: joint; else link).

Every fact synth cannot represent (a gear ratio, a motor inertia, an acceleration limit, a
passive joint, a branching module, the set's collision-ignoring rule, ...) is a problem line
naming the module and the field; :func:`import_modules` raises them all at once unless the
caller names the field in ``drop``, and the dropped facts are listed in the kit's
``IMPORT.md``. Numbers are rounded to 12 decimals (Timor's ``6.1e-17`` for a zero of
``cos(pi/2)`` becomes 0), below every tolerance synth uses.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import KitImportError
from synth.model.connectors import BASE_TYPE, EEF_TYPE
from synth.model.meshes import MeshReadError, enclosing_cylinder, mesh_pieces
from synth.model.urdf_rules import MAX_MODULE_NAME

MAX_JSON_BYTES = 16 << 20
DROPPABLE = {
    "gearRatio": "the joint's gear ratio (URDF has no transmission in a module)",
    "motorInertia": "the rotor inertia (URDF has none)",
    "limits.acceleration": "the acceleration limit (URDF has none)",
    "ignore_collisions": "the set's rule for body pairs not checked (synth checks bodies of "
    "modules at least two apart)",
    "header": "authorship and dates beyond the module's description",
}
"""Fields that can be left out on request (``synth import-modules --drop FIELD``)."""
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_ROT_X_PI = np.diag([1.0, -1.0, -1.0, 1.0])
_KNOWN = {
    "top": {"modules", "ignore_collisions"},
    "module": {"header", "bodies", "joints"},
    "header": {"ID", "name", "date", "author", "email", "affiliation", "cost"},
    "body": {"ID", "mass", "inertia", "r_com", "connectors", "visual", "collision"},
    "connector": {"ID", "pose", "gender", "type", "size"},
    "joint": {
        "ID",
        "parent",
        "child",
        "type",
        "passive",
        "poseParent",
        "poseChild",
        "limits",
        "gearRatio",
        "motorInertia",
        "frictionCoulomb",
        "frictionViscous",
    },
    "limits": {"positionLower", "positionUpper", "peakTorque", "velocity", "acceleration"},
    "geometry": {"type", "parameters", "pose"},
}


@dataclass(frozen=True)
class Fragment:
    """One imported module.

    Attributes:
        name: The synth module name (Timor's name, or its ID when the name is not one).
        kind: base, joint, link or end_effector.
        xml: The module file's text.
        meshes: The mesh files its visuals name, relative to the source's folder.
        collision_notes: How each collision shape became cylinders, one line each.
    """

    name: str
    kind: str
    xml: str
    meshes: tuple[str, ...] = ()
    collision_notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class ImportResult:
    """A converted module set.

    Attributes:
        source: The ``modules.json`` file.
        fragments: The modules, in the file's order.
        dropped: The facts left out on request (one line each, naming module and field).
        adjusted: The values changed on request (infinite limits capped, inertias balanced).
    """

    source: Path
    fragments: tuple[Fragment, ...]
    dropped: tuple[str, ...] = ()
    adjusted: tuple[str, ...] = ()


@dataclass
class _Problems:
    source: Path
    drop: frozenset[str]
    errors: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)

    def fact(self, where: str, key: str, text: str) -> None:
        """A fact that cannot be represented: dropped when asked for, else an error."""
        line = f"{self.source}: {where}: {key}: {text}"
        if key in self.drop:
            self.dropped.append(line)
        else:
            hint = f"; pass --drop {key} to import without it" if key in DROPPABLE else ""
            self.errors.append(line + hint)

    def error(self, where: str, key: str, text: str) -> None:
        self.errors.append(f"{self.source}: {where}: {key}: {text}")


def import_modules(
    source: Path | str,
    *,
    drop: Iterable[str] = (),
    cap_infinite: float | None = None,
    balance_inertia: bool = False,
    min_moving_mass: float | None = None,
) -> ImportResult:
    """Convert a Timor/CoBRA ``modules.json`` into synth fragments.

    Args:
        source: The module set; mesh paths in it are relative to its folder.
        drop: Fields (keys of :data:`DROPPABLE`) whose facts may be left out.
        cap_infinite: The value [N m | N, rad/s | m/s] that replaces an infinite
            ``peakTorque`` or ``velocity``; None makes them errors.
        balance_inertia: Raise the two smaller principal moments of an inertia that breaks
            the triangle inequality (no rigid body has it) until it holds; False makes it an
            error.
        min_moving_mass: The mass [kg] given to a massless body that a joint moves (with the
            inertia of a solid sphere of 1 cm radius; MuJoCo refuses moving bodies without
            mass); None keeps them massless.

    Raises:
        KitImportError: Every fact that cannot be represented (and is not dropped), and
            every malformed entry, one line each.
    """
    source = Path(source)
    unknown = sorted(set(drop) - set(DROPPABLE))
    if unknown:
        raise KitImportError(
            [f"--drop {unknown[0]}: unknown field; droppable: {', '.join(DROPPABLE)}"]
        )
    problems = _Problems(source, frozenset(drop))
    data = _read_json(source)
    modules = data.get("modules") if isinstance(data, dict) else None
    if not isinstance(modules, list):
        raise KitImportError(
            [f"{source}: modules: a module set is an object with a list 'modules'"]
        )
    for key in sorted(set(data) - _KNOWN["top"]):
        problems.error("(top level)", key, "unknown key; known: modules, ignore_collisions")
    if data.get("ignore_collisions") not in (None, "", []):
        problems.fact(
            "(top level)",
            "ignore_collisions",
            f"{data['ignore_collisions']!r} "
            + ("has no counterpart: synth checks the bodies of modules at least two apart"),
        )
    adjusted: list[str] = []
    fragments: list[Fragment] = []
    names: dict[str, str] = {}
    for position, module in enumerate(modules):
        converter = _Module(source, module, position, problems, adjusted)
        converter.cap, converter.balance = cap_infinite, balance_inertia
        converter.min_mass = min_moving_mass
        fragment = converter.convert()
        if fragment is None:
            continue
        if fragment.name in names:
            problems.error(
                converter.where,
                "header.name",
                (f"module name {fragment.name!r} is taken by module {names[fragment.name]}"),
            )
            continue
        names[fragment.name] = converter.where
        fragments.append(fragment)
    if problems.errors:
        raise KitImportError(problems.errors)
    return ImportResult(source, tuple(fragments), tuple(problems.dropped), tuple(adjusted))


def _read_json(source: Path) -> Any:
    try:
        size = source.stat().st_size
        if size > MAX_JSON_BYTES:
            raise KitImportError([f"{source}: is {size} bytes; at most {MAX_JSON_BYTES}"])
        return json.loads(source.read_text(encoding="utf-8"))
    except OSError as e:
        raise KitImportError([f"{source}: cannot be read: {e.strerror}"]) from e
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise KitImportError([f"{source}: not a JSON file ({e})"]) from e


class _Module:
    """The conversion of one Timor module (problems go to the shared list)."""

    def __init__(
        self,
        source: Path,
        data: Any,
        position: int,
        problems: _Problems,
        adjusted: list[str],
    ):
        self.source, self.data, self.problems, self.adjusted = source, data, problems, adjusted
        self.cap: float | None = None
        self.balance = False
        self.min_mass: float | None = None
        header = data.get("header", {}) if isinstance(data, dict) else {}
        self.id = str(header.get("ID", position)) if isinstance(header, dict) else str(position)
        label = header.get("name", "") if isinstance(header, dict) else ""
        self.where = f"module {label or self.id} (ID {self.id})"
        self.meshes: list[str] = []
        self.notes: list[str] = []

    # ------------------------------------------------------------------ checks

    def fail(self, key: str, text: str) -> None:
        self.problems.error(self.where, key, text)

    def known(self, what: str, entry: Any, prefix: str) -> bool:
        if not isinstance(entry, dict):
            self.fail(prefix, f"must be an object, got {type(entry).__name__}")
            return False
        for key in sorted(set(entry) - _KNOWN[what]):
            self.fail(
                f"{prefix}.{key}", f"unknown {what} field; known: {', '.join(sorted(_KNOWN[what]))}"
            )
        return True

    def number(self, value: Any, key: str, *, finite: bool = True) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, f"must be a number, got {value!r:.40}")
            return None
        if finite and not math.isfinite(value):
            self.fail(key, f"must be finite, got {value}")
            return None
        return float(value)

    def matrix(self, value: Any, key: str) -> np.ndarray | None:
        try:
            T = np.array(value, dtype=float)
        except (TypeError, ValueError):
            T = np.zeros(0)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            self.fail(key, "must be a finite 4x4 homogeneous transform")
            return None
        R = T[:3, :3]
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            self.fail(key, "its rotation part is not a rotation (orthonormal, det +1)")
            return None
        if np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-12:
            self.fail(key, "its last row must be 0 0 0 1")
            return None
        return T

    # ------------------------------------------------------------------ module

    def convert(self) -> Fragment | None:
        data = self.data
        if not self.known("module", data, "module"):
            return None
        errors_before = len(self.problems.errors)
        header = data.get("header", {})
        self.known("header", header, "header")
        name = self._name(header)
        bodies = data.get("bodies", [])
        joints = data.get("joints", [])
        if not isinstance(bodies, list) or not bodies:
            self.fail("bodies", "a module needs at least one body")
            return None
        if not isinstance(joints, list):
            self.fail("joints", "must be a list")
            return None
        connectors = self._connectors(bodies)
        kind = self._kind(connectors, joints)
        ends = self._ends(kind, connectors)
        if ends is None or name is None or len(self.problems.errors) > errors_before:
            return None
        tree = self._tree(bodies, joints, ends[0][0])
        if tree is None or len(self.problems.errors) > errors_before:
            return None
        xml = self._xml(name, kind, header, bodies, tree, ends)
        if len(self.problems.errors) > errors_before:
            return None
        return Fragment(name, kind, xml, tuple(self.meshes), tuple(self.notes))

    def _name(self, header: dict[str, Any]) -> str | None:
        for key in ("name", "ID"):
            value = str(header.get(key, ""))
            if _NAME.match(value) and len(value) <= MAX_MODULE_NAME:
                return value
        self.fail(
            "header.name",
            (
                f"neither the name {header.get('name')!r} nor the ID {header.get('ID')!r} is a "
                "synth module name (a letter, then letters, digits or '_', at most "
                f"{MAX_MODULE_NAME})"
            ),
        )
        return None

    def _connectors(self, bodies: list[Any]) -> list[tuple[int, dict[str, Any]]]:
        found = []
        for b, body in enumerate(bodies):
            if not self.known("body", body, f"bodies[{b}]"):
                continue
            for c, connector in enumerate(body.get("connectors", [])):
                if self.known("connector", connector, f"bodies[{b}].connectors[{c}]"):
                    found.append((b, connector))
        return found

    def _kind(self, connectors: list[tuple[int, dict[str, Any]]], joints: list[Any]) -> str:
        types = [c.get("type", "") for _, c in connectors]
        if BASE_TYPE in types:
            return "base"
        if EEF_TYPE in types:
            return "end_effector"
        return (
            "joint"
            if any(isinstance(j, dict) and j.get("type") != "fixed" for j in joints)
            else "link"
        )

    def _ends(
        self, kind: str, connectors: list[tuple[int, dict[str, Any]]]
    ) -> tuple[tuple[int, dict[str, Any]], tuple[int, dict[str, Any]]] | None:
        """(in, out) connectors with their body indices."""
        if len(connectors) != 2:
            self.fail(
                "connectors",
                (
                    f"{len(connectors)} connectors; synth builds serial chains of modules with two "
                    "(an in and an out connector), branching modules are not supported"
                ),
            )
            return None
        first, second = connectors
        special = {"base": BASE_TYPE, "end_effector": EEF_TYPE}.get(kind)
        if special is not None:
            ours = [c for c in connectors if c[1].get("type") == special]
            if len(ours) != 1:
                self.fail("connectors", f"two connectors of type {special!r}")
                return None
            other = second if ours[0] is first else first
            return (ours[0], other) if kind == "base" else (other, ours[0])
        genders = (first[1].get("gender", "h"), second[1].get("gender", "h"))
        if sorted(genders) == ["f", "m"]:
            return (first, second) if genders[0] == "f" else (second, first)
        self.fail(
            "connectors",
            (
                f"genders {genders[0]!r} and {genders[1]!r}: synth takes the female connector as "
                "the in (proximal) one and cannot tell them apart"
            ),
        )
        return None

    def _tree(
        self, bodies: list[Any], joints: list[Any], root: int
    ) -> list[tuple[int, int, dict[str, Any]]] | None:
        """The joints as (parent body, child body, joint) in order from the in body."""
        index = {str(b.get("ID")): i for i, b in enumerate(bodies) if isinstance(b, dict)}
        edges = []
        for k, joint in enumerate(joints):
            if not self.known("joint", joint, f"joints[{k}]"):
                continue
            parent, child = (index.get(str(joint.get(e))) for e in ("parent", "child"))
            if parent is None or child is None:
                self.fail(f"joints[{k}] ({joint.get('ID')})", "parent and child must name bodies")
                continue
            edges.append((parent, child, joint))
        order: list[tuple[int, int, dict[str, Any]]] = []
        reached = {root}
        while True:
            grown = [e for e in edges if e[0] in reached and e[1] not in reached]
            if not grown:
                break
            for e in grown:
                if e[1] in reached:
                    continue
                reached.add(e[1])
                order.append(e)
        for parent, child, joint in edges:
            if (parent, child, joint) not in order:
                self.fail(
                    f"joints.{joint.get('ID')}",
                    (
                        "its parent body is not on the way from the in connector (a reversed or "
                        "closed-loop joint is not supported)"
                    ),
                )
        for b in range(len(bodies)):
            if b not in reached:
                self.fail(f"bodies.{bodies[b].get('ID')}", "not joined to the in connector's body")
        return order

    # ------------------------------------------------------------------ URDF

    def _xml(
        self,
        name: str,
        kind: str,
        header: dict[str, Any],
        bodies: list[Any],
        tree: list[tuple[int, int, dict[str, Any]]],
        ends: tuple[tuple[int, dict[str, Any]], tuple[int, dict[str, Any]]],
    ) -> str:
        links = [_local(str(b.get("ID")), f"body{i}") for i, b in enumerate(bodies)]
        offset = {ends[0][0]: np.eye(4)}  # body -> T_link_body
        lines: list[str] = []
        (b_in, c_in), (b_out, c_out) = ends
        T_in = self.matrix(c_in.get("pose"), f"connectors.{c_in.get('ID')}.pose")
        T_out = self.matrix(c_out.get("pose"), f"connectors.{c_out.get('ID')}.pose")
        if T_in is None or T_out is None:
            return ""
        joint_lines = []
        for parent, child, joint in tree:
            where = f"joints.{joint.get('ID')}"
            T_parent = self.matrix(
                joint.get("poseParent", np.eye(4).tolist()), f"{where}.poseParent"
            )
            T_child = self.matrix(joint.get("poseChild", np.eye(4).tolist()), f"{where}.poseChild")
            if T_parent is None or T_child is None:
                return ""
            offset[child] = T_child
            joint_lines.append(
                self._joint(joint, where, links[parent], links[child], offset[parent] @ T_parent)
            )
        moved = {child for _, child, joint in tree if joint.get("type") != "fixed"}
        for b, body in enumerate(bodies):
            where = f"bodies.{body.get('ID')}"
            if b in moved and self.min_mass is not None and body.get("mass", 0.0) == 0:
                body = {**body, "mass": self.min_mass, "r_com": [0.0, 0.0, 0.0]}
                body["inertia"] = (np.eye(3) * 0.4 * self.min_mass * 0.01**2).tolist()
                self.adjusted.append(
                    f"{self.source}: {self.where}: {where}.mass: 0 -> {self.min_mass:g} kg, "
                    "a moving body (--min-moving-mass)"
                )
            lines.append(self._link(body, links[b], offset.get(b, np.eye(4)), where))
        in_origin = np.linalg.inv(T_in @ _ROT_X_PI)  # the in link is the fragment's root
        out_origin = offset[b_out] @ T_out
        lines.append('  <link name="${prefix}in"/>')
        lines.append('  <link name="${prefix}out"/>')
        lines.append(_fixed("in_joint", "in", links[b_in], in_origin))
        lines.extend(joint_lines)
        lines.append(_fixed("out_joint", links[b_out], "out", out_origin))
        price = header.get("cost")
        price_attr = ""
        if price is not None:
            value = self.number(price, "header.cost")
            if value is not None and value < 0:
                self.fail("header.cost", f"must be >= 0, got {value:g}")
            elif value is not None:
                price_attr = f' price="{_num(value)}"'
        head = [
            f'<module name="{name}" kind="{kind}" in="in" out="out"{price_attr}>',
            f"  <description>{_escape(self._description(header))}</description>",
            _connector(c_in, "in"),
            _connector(c_out, "out"),
        ]
        return "\n".join([*head, *lines, "</module>", ""])

    def _description(self, header: dict[str, Any]) -> str:
        parts = [f"Timor module {header.get('name', '')} (ID {self.id})"]
        extra = [
            f"{key} {', '.join(v) if isinstance(v, list) else v}"
            for key in ("author", "affiliation", "date", "email")
            if (v := header.get(key))
        ]
        if extra and "header" in self.problems.drop:
            self.problems.fact(self.where, "header", "; ".join(extra))
        elif extra:
            parts.append("; ".join(extra))
        return "; ".join(parts) + f"; imported from {self.source.name}"

    def _link(self, body: dict[str, Any], link: str, T_link_body: np.ndarray, where: str) -> str:
        out = [f'  <link name="${{prefix}}{link}">']
        mass = self.number(body.get("mass", 0.0), f"{where}.mass")
        inertia = np.array(body.get("inertia", np.zeros((3, 3)).tolist()), dtype=float)
        com = np.array(body.get("r_com", [0.0, 0.0, 0.0]), dtype=float)
        if inertia.shape != (3, 3) or com.shape != (3,):
            self.fail(f"{where}.inertia", "inertia must be 3x3 and r_com 3 numbers")
        elif mass is not None and (mass > 0 or np.any(inertia != 0)):
            inertia = self._inertia(inertia, f"{where}.inertia")
            T = T_link_body.copy()
            T[:3, 3] = T_link_body[:3, :3] @ com + T_link_body[:3, 3]
            i = inertia
            out += [
                "    <inertial>",
                f"      {_origin(T)}",
                f'      <mass value="{_num(mass)}"/>',
                f'      <inertia ixx="{_num(i[0, 0])}" ixy="{_num(i[0, 1])}" ixz="{_num(i[0, 2])}"'
                f' iyy="{_num(i[1, 1])}" iyz="{_num(i[1, 2])}" izz="{_num(i[2, 2])}"/>',
                "    </inertial>",
            ]
        for g, geometry in enumerate(body.get("visual", [])):
            shape = self._visual(geometry, f"{where}.visual[{g}]")
            if shape is not None:
                pose = self.matrix(
                    geometry.get("pose", np.eye(4).tolist()), f"{where}.visual[{g}].pose"
                )
                if pose is not None:
                    out += [
                        "    <visual>",
                        f"      {_origin(T_link_body @ pose)}",
                        f"      <geometry>{shape}</geometry>",
                        "    </visual>",
                    ]
        for g, geometry in enumerate(body.get("collision", [])):
            for T, radius, length in self._collision(geometry, f"{where}.collision[{g}]"):
                out += [
                    "    <collision>",
                    f"      {_origin(T_link_body @ T)}",
                    f'      <geometry><cylinder radius="{_num(radius)}" length="{_num(length)}"/>'
                    "</geometry>",
                    "    </collision>",
                ]
        out.append("  </link>")
        return "\n".join(out)

    def _inertia(self, inertia: np.ndarray, key: str) -> np.ndarray:
        """The inertia about the centre of mass, checked as the module parser does (and
        balanced on request)."""
        if np.abs(inertia - inertia.T).max() > 1e-12:
            self.fail(key, "the inertia matrix is not symmetric")
            return inertia
        moments, axes = np.linalg.eigh(inertia)
        a, b, c = moments
        scale = max(1e-12, float(np.abs(moments).max()))
        if a < -1e-9 * scale:
            self.fail(
                key, f"not positive semi-definite (principal moments {a:.4g}, {b:.4g}, {c:.4g})"
            )
            return inertia
        if a + b >= c - 1e-6 * scale:
            return inertia
        if not self.balance:
            self.fail(
                key,
                (
                    f"the principal moments {a:.4g}, {b:.4g}, {c:.4g} break the triangle "
                    "inequality (no rigid body has them); pass --balance-inertia to raise the "
                    "two smaller ones"
                ),
            )
            return inertia
        factor = c / (a + b)
        balanced = np.array([a * factor, b * factor, c])
        self.adjusted.append(
            f"{self.source}: {self.where}: {key}: principal moments {a:.6g}, {b:.6g}, {c:.6g} "
            f"-> {balanced[0]:.6g}, {balanced[1]:.6g}, {c:.6g} (--balance-inertia)"
        )
        return axes @ np.diag(balanced) @ axes.T

    def _parameters(self, geometry: Any, where: str, keys: tuple[str, ...]) -> list[float] | None:
        if not self.known("geometry", geometry, where):
            return None
        params = geometry.get("parameters", {})
        values = []
        for key in keys:
            value = self.number(
                params.get(key) if isinstance(params, dict) else None, f"{where}.parameters.{key}"
            )
            if value is None:
                return None
            values.append(value)
        return values

    def _visual(self, geometry: Any, where: str) -> str | None:
        kind = geometry.get("type") if isinstance(geometry, dict) else None
        if kind == "mesh":
            file = self._mesh_file(geometry, where)
            if file is None:
                return None
            scale = geometry.get("parameters", {}).get("scale", [1.0, 1.0, 1.0])
            self.meshes.append(file)
            return f'<mesh filename="{_escape(file)}" scale="{" ".join(_num(s) for s in scale)}"/>'
        shapes = {
            "cylinder": (("r", "z"), '<cylinder radius="{0}" length="{1}"/>'),
            "sphere": (("r",), '<sphere radius="{0}"/>'),
            "box": (("x", "y", "z"), '<box size="{0} {1} {2}"/>'),
        }
        if kind not in shapes:
            self.fail(
                f"{where}.type", f"geometry {kind!r}; importable: box, cylinder, sphere, mesh"
            )
            return None
        keys, template = shapes[kind]
        values = self._parameters(geometry, where, keys)
        return None if values is None else template.format(*(_num(v) for v in values))

    def _mesh_file(self, geometry: dict[str, Any], where: str) -> str | None:
        file = geometry.get("parameters", {}).get("file")
        if not isinstance(file, str) or not file:
            self.fail(f"{where}.parameters.file", "a mesh needs a file")
            return None
        relative = Path(file)
        if relative.is_absolute() or ".." in relative.parts or "://" in file:
            self.fail(
                f"{where}.parameters.file",
                (f"{file!r}: mesh paths must be relative and inside the module set's folder"),
            )
            return None
        if not (self.source.parent / relative).is_file():
            self.fail(
                f"{where}.parameters.file", f"{file!r}: no such file beside {self.source.name}"
            )
            return None
        return relative.as_posix()

    def _collision(self, geometry: Any, where: str) -> list[tuple[np.ndarray, float, float]]:
        """Cylinders (pose in the body frame, radius, length) that contain the shape."""
        kind = geometry.get("type") if isinstance(geometry, dict) else None
        T = self.matrix(geometry.get("pose", np.eye(4).tolist()), f"{where}.pose") if kind else None
        if kind is None or T is None:
            self.fail(f"{where}.type", "a collision geometry needs a type and a pose")
            return []
        if kind == "cylinder":
            values = self._parameters(geometry, where, ("r", "z"))
            return [] if values is None else [(T, values[0], values[1])]
        if kind == "sphere":
            values = self._parameters(geometry, where, ("r",))
            if values is None:
                return []
            self.notes.append(
                f"{where}: sphere r {values[0]:g} -> cylinder r {values[0]:g}, "
                f"length {2 * values[0]:g}"
            )
            return [(T, values[0], 2 * values[0])]
        if kind == "box":
            values = self._parameters(geometry, where, ("x", "y", "z"))
            if values is None:
                return []
            axis = int(np.argmax(values))
            others = [v for k, v in enumerate(values) if k != axis]
            radius = math.hypot(*others) / 2
            turn = np.eye(4)
            e = np.eye(3)
            turn[:3, :3] = np.stack([e[(axis + 1) % 3], e[(axis + 2) % 3], e[axis]], axis=1)
            self.notes.append(
                f"{where}: box {values} -> cylinder r {radius:.4g}, length {values[axis]:g}"
            )
            return [(T @ turn, radius, values[axis])]
        if kind == "mesh":
            file = self._mesh_file(geometry, where)
            if file is None:
                return []
            scale = np.array(geometry.get("parameters", {}).get("scale", [1.0, 1.0, 1.0]), float)
            try:
                pieces = mesh_pieces(self.source.parent / file)
            except MeshReadError as e:
                self.fail(f"{where}.parameters.file", str(e))
                return []
            cylinders = []
            for points in pieces:
                c = enclosing_cylinder(points * scale)
                cylinders.append((T @ c.T_frame_cylinder, c.radius, c.length))
            self.notes.append(
                f"{where}: mesh {file} ({len(pieces)} convex piece(s)) -> "
                f"{len(cylinders)} enclosing cylinder(s)"
            )
            return cylinders
        self.fail(f"{where}.type", f"geometry {kind!r}; importable: box, cylinder, sphere, mesh")
        return []

    def _joint(
        self, joint: dict[str, Any], where: str, parent: str, child: str, origin: np.ndarray
    ) -> str:
        jtype = joint.get("type")
        name = _local(str(joint.get("ID")), "joint")
        head = f'  <joint name="${{prefix}}{name}" type="TYPE">'
        ends = f'<parent link="${{prefix}}{parent}"/><child link="${{prefix}}{child}"/>'
        if jtype == "fixed":
            return head.replace("TYPE", "fixed") + f"{_origin(origin)}{ends}</joint>"
        if jtype not in ("revolute", "prismatic"):
            self.fail(f"{where}.type", f"{jtype!r}; importable: revolute, prismatic, fixed")
            return ""
        if joint.get("passive") not in (None, False, "false", "False"):
            self.fail(f"{where}.passive", "a passive joint has no counterpart in synth")
            return ""
        limits = joint.get("limits", {})
        if not isinstance(limits, dict):
            self.fail(f"{where}.limits", "must be an object")
            return ""
        for key in sorted(set(limits) - _KNOWN["limits"]):
            self.fail(f"{where}.limits.{key}", "unknown limit")
        lower = self.number(limits.get("positionLower"), f"{where}.limits.positionLower")
        upper = self.number(limits.get("positionUpper"), f"{where}.limits.positionUpper")
        effort = self._capped(limits.get("peakTorque"), f"{where}.limits.peakTorque")
        velocity = self._capped(limits.get("velocity"), f"{where}.limits.velocity")
        acceleration = limits.get("acceleration")
        if acceleration is not None and acceleration != math.inf:
            self.problems.fact(
                self.where, "limits.acceleration", f"{where}: {acceleration} [rad/s^2 | m/s^2]"
            )
        gear = joint.get("gearRatio", 1.0)
        if gear not in (None, 1, 1.0):
            self.problems.fact(self.where, "gearRatio", f"{where}: {gear}")
        rotor = joint.get("motorInertia", 0.0)
        if rotor not in (None, 0, 0.0):
            self.problems.fact(self.where, "motorInertia", f"{where}: {rotor} [kg m^2]")
        friction = self.number(joint.get("frictionCoulomb", 0.0), f"{where}.frictionCoulomb")
        damping = self.number(joint.get("frictionViscous", 0.0), f"{where}.frictionViscous")
        if (
            lower is None
            or upper is None
            or effort is None
            or velocity is None
            or friction is None
            or damping is None
        ):
            return ""
        dynamics = (
            f'<dynamics damping="{_num(damping)}" friction="{_num(friction)}"/>'
            if damping or friction
            else ""
        )
        return (
            head.replace("TYPE", jtype) + f'{_origin(origin)}{ends}<axis xyz="0 0 1"/>'
            f'<limit lower="{_num(lower)}" upper="{_num(upper)}" effort="{_num(effort)}" '
            f'velocity="{_num(velocity)}"/>{dynamics}</joint>'
        )

    def _capped(self, value: Any, key: str) -> float | None:
        if value == math.inf and self.cap is not None:
            self.adjusted.append(f"{self.source}: {self.where}: {key}: inf -> {self.cap:g}")
            return self.cap
        if value == math.inf:
            self.fail(
                key,
                (
                    "infinite; synth needs a finite limit (pass --cap-infinite VALUE to replace "
                    "infinite efforts and velocities)"
                ),
            )
            return None
        number = self.number(value, key)
        if number is not None and number <= 0:
            self.fail(key, f"must be > 0, got {number:g}")
            return None
        return number


# ---------------------------------------------------------------------- text


def _num(value: float) -> str:
    """A number rounded to 12 decimals, in the shortest text that reads back equal."""
    v = round(float(value), 12)
    return "0" if v == 0 else repr(v)


def _escape(text: str) -> str:
    return (
        text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    )


def _local(identifier: str, fallback: str) -> str:
    cleaned = re.sub(r"[^A-Za-z0-9_]", "_", identifier)[:48]
    return cleaned or fallback


def rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw [rad] of a rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) > 1e-9:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0


def _origin(T: np.ndarray) -> str:
    snapped = np.round(T, 12)
    rpy = rpy_of(snapped[:3, :3])
    xyz = " ".join(_num(v) for v in snapped[:3, 3])
    angles = " ".join("0" if abs(v) < 1e-12 else repr(v) for v in rpy)
    return f'<origin xyz="{xyz}" rpy="{angles}"/>'


def _fixed(name: str, parent: str, child: str, origin: np.ndarray) -> str:
    return (
        f'  <joint name="${{prefix}}{name}" type="fixed">{_origin(origin)}'
        f'<parent link="${{prefix}}{parent}"/><child link="${{prefix}}{child}"/></joint>'
    )


def _connector(connector: dict[str, Any], frame: str) -> str:
    size = connector.get("size", [])
    sizes = size if isinstance(size, list) else [size]
    ctype = re.sub(r"[^A-Za-z0-9_]", "_", str(connector.get("type", "default"))) or "default"
    gender = {"male": "m", "female": "f", "hermaphroditic": "h"}.get(
        str(connector.get("gender", "h")), str(connector.get("gender", "h"))
    )
    return (
        f'  <connector name="{_local(str(connector.get("ID")), frame)}" frame="{frame}" '
        f'type="{ctype}" size="{" ".join(_num(s) for s in sizes)}" gender="{gender}"/>'
    )


# ---------------------------------------------------------------------- writing


def write_kit(
    result: ImportResult,
    folder: Path | str,
    *,
    meshes: str = "copy",
    max_consecutive_links: int = 1,
    max_modules: int | None = None,
) -> list[Path]:
    """Write the fragments, ``library.toml`` and ``IMPORT.md`` into ``folder``.

    Args:
        result: The converted set.
        folder: The kit's folder (created; existing module files of the same names are
            replaced).
        meshes: ``"copy"`` (mesh files copied under the same relative paths) or
            ``"relative"`` (left in place, named by a path relative to ``folder``).
        max_consecutive_links: The ``[composition]`` rule written to ``library.toml`` (the
            chains' length must be bounded; edit it to taste).
        max_modules: The most modules in a composition, written when given.

    Returns:
        The files written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    base = result.source.parent
    for fragment in result.fragments:
        xml = fragment.xml
        for mesh in fragment.meshes:
            if meshes == "copy":
                target = folder / mesh
                target.parent.mkdir(parents=True, exist_ok=True)
                if not target.exists() or target.read_bytes() != (base / mesh).read_bytes():
                    shutil.copyfile(base / mesh, target)
                    written.append(target)
            else:
                moved = Path(os.path.relpath((base / mesh).resolve(), folder.resolve())).as_posix()
                xml = xml.replace(f'filename="{_escape(mesh)}"', f'filename="{_escape(moved)}"')
        path = folder / f"{fragment.name}.xml"
        path.write_text(xml, encoding="utf-8")
        written.append(path)
    settings = folder / "library.toml"
    settings.write_text(
        f"# Written by synth import-modules from {result.source.name}; edit the rules to taste.\n"
        "[composition]\n"
        f"max_consecutive_links = {max_consecutive_links}  # link modules in a row\n"
        + (
            ""
            if max_modules is None
            else f"max_modules = {max_modules}  # base and end effector included\n"
        ),
        encoding="utf-8",
    )
    report = folder / "IMPORT.md"
    report.write_text(_report(result, meshes), encoding="utf-8")
    return [*written, settings, report]


def _report(result: ImportResult, meshes: str) -> str:
    digest = hashlib.sha256(result.source.read_bytes()).hexdigest()
    lines = [
        f"# Imported from `{result.source.name}`",
        "",
        f"sha256 `{digest}`; {len(result.fragments)} modules; meshes {meshes}.",
        "",
        "| module | kind | meshes |",
        "|---|---|---|",
        *(f"| {f.name} | {f.kind} | {', '.join(f.meshes) or '-'} |" for f in result.fragments),
        "",
        "## Collision geometry",
        "",
        "Each collision shape became cylinders that contain it (synth's collision model):",
        "",
        *(f"- {f.name}: {note}" for f in result.fragments for note in f.collision_notes),
        "",
        "## Facts left out on request (--drop)",
        "",
        *([f"- {line}" for line in result.dropped] or ["none"]),
        "",
        "## Values adjusted on request (--cap-infinite, --balance-inertia, --min-moving-mass)",
        "",
        *([f"- {line}" for line in result.adjusted] or ["none"]),
        "",
    ]
    return "\n".join(lines)
