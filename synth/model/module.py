"""Module fragments: the value types of one robot module and the parser that validates them.

A module file is URDF XML inside a ``<module>`` root element (see ``modules_urdf/README.md``)::

    <module name="J1" kind="joint" in="in" out="out">
      <description>...</description>
      <connector name="proximal" frame="in" type="schunk" size="1" gender="f"/>  (optional)
      <connector name="distal" frame="out" type="schunk" size="1" gender="m"/>
      <link name="${prefix}in"/> ... <joint name="${prefix}joint" type="revolute"> ...
    </module>

Every link and joint name starts with ``${prefix}``, which assembly replaces by a unique prefix
per module of a composition. A module that declares connectors has one on its in frame and one
on its out frame (their poses are those frames); one that declares none gets the implicit
connectors of the paper's grammar (:func:`synth.model.connectors.paper_connectors`). A module
may hold several moving joints in series between its in and out frames.

The parser checks everything that Pinocchio and yourdfpy let through silently and raises one
:class:`~synth.exceptions.ModuleError` per problem, naming the file, the element and what is
valid.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Literal, cast, get_args

import numpy as np
from lxml import etree

from synth.exceptions import ModuleError
from synth.model import urdf_rules as rules
from synth.model.connectors import GENDERS, Connector, Gender, paper_connectors
from synth.model.files import MAX_MODULE_BYTES, decode_utf8, read_bytes
from synth.model.transforms import axis_transform, transform

Kind = Literal["base", "joint", "link", "end_effector"]
JointType = Literal["revolute", "prismatic"]

KINDS: tuple[Kind, ...] = get_args(Kind)
PREFIX = "${prefix}"
_DOF: dict[str, tuple[int, int]] = {  # (fewest, most) moving joints by kind
    "base": (0, 0),
    "joint": (1, rules.MAX_MODULE_JOINTS),
    "link": (0, 0),
    "end_effector": (0, rules.MAX_MODULE_JOINTS),
}
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_LOCAL = re.compile(r"[A-Za-z0-9_]+\Z")
_PLACEHOLDER = re.compile(r"\$\{([^}]*)\}")
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class JointSpec:
    """A moving joint of a module.

    Attributes:
        name: Joint name without the prefix.
        type: ``"revolute"`` (q in [rad], effort in [N m]) or ``"prismatic"`` (q in [m],
            effort in [N]).
        axis: Unit axis in the joint frame.
        lower: Lower position limit [rad] or [m].
        upper: Upper position limit [rad] or [m].
        effort: Maximum static torque [N m] or force [N] (the paper's tau_max).
        velocity: Velocity limit [rad/s] or [m/s] (kept for URDF consumers; not used).
    """

    name: str
    type: JointType
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class Cylinder:
    """The module's collision cylinder, along the z axis of its origin frame.

    Attributes:
        link: Name (without prefix) of the link that carries it.
        xyz: Origin of the cylinder's centre in the link frame [m].
        rpy: Orientation of the cylinder frame in the link frame [rad].
        radius: [m].
        length: [m].
    """

    link: str
    xyz: Vec3
    rpy: Vec3
    radius: float
    length: float

    @cached_property
    def T_link_cylinder(self) -> np.ndarray:
        """4x4 pose of the cylinder frame in the link frame."""
        return transform(self.xyz, self.rpy)


@dataclass(frozen=True, eq=False)
class ModuleSpec:
    """One validated module of a library.

    Attributes:
        name: Module name, e.g. ``"J1"``; no ``-`` (it separates names in a composition).
        kind: ``base``, ``joint``, ``link`` or ``end_effector``.
        path: The module file.
        description: One line for tables.
        in_link: Name (without prefix) of the proximal connector frame.
        out_link: Name (without prefix) of the distal connector frame; the TCP of an end
            effector.
        joints: The moving joints from the in frame to the out frame, proximal first (none
            for bases and links).
        collisions: The collision cylinders (exactly one in a module without connectors).
        mass: Total mass of the module's links [kg].
        length: Largest distance between the in and out frames over the joint range [m]
            (an upper bound for modules whose joint moves the out frame off a sphere); the
            module's term in the reach length of eq. (3).
        segments: The fixed 4x4 transforms between the joints: in frame -> joint 1 frame,
            joint 1 child -> joint 2 frame, ..., last joint's child -> out frame
            (``len(joints) + 1`` of them; one, in -> out, without a joint).
        template: The fragment's URDF elements with ``${prefix}`` placeholders.
        price: The module's price (the ``price`` attribute of ``<module>``, in the library's
            currency), or None when the file gives none.
        in_connector: The connector on the in frame.
        out_connector: The connector on the out frame.
        declares_connectors: False when the connectors are the paper grammar's implicit
            ones (the file declares none).

    Specs compare by identity: a library holds one spec per module.
    """

    name: str
    kind: Kind
    path: Path
    description: str
    in_link: str
    out_link: str
    joints: tuple[JointSpec, ...]
    collisions: tuple[Cylinder, ...]
    mass: float
    length: float
    segments: tuple[np.ndarray, ...] = field(repr=False)
    template: str = field(repr=False)
    price: float | None = None
    in_connector: Connector = field(default=Connector("in", "in", "", ()), repr=False)
    out_connector: Connector = field(default=Connector("out", "out", "", ()), repr=False)
    declares_connectors: bool = False

    @property
    def dof(self) -> int:
        """Degrees of freedom the module adds: its number of moving joints."""
        return len(self.joints)

    @property
    def joint(self) -> JointSpec | None:
        """The module's one moving joint, or None without one.

        Raises:
            ModuleError: The module holds several joints (use :attr:`joints`).
        """
        if len(self.joints) > 1:
            raise ModuleError(self.path, f"holds {len(self.joints)} moving joints; use .joints")
        return self.joints[0] if self.joints else None

    @property
    def collision(self) -> Cylinder:
        """The first collision cylinder (the only one of a module without connectors)."""
        return self.collisions[0]

    @property
    def T_in_joint(self) -> np.ndarray:
        """4x4 pose of the first joint's frame in the in frame (identity without a joint)."""
        return self.segments[0] if self.joints else np.eye(4)

    @property
    def T_joint_out(self) -> np.ndarray:
        """4x4 pose of the out frame in the last joint's child frame (in the in frame
        without a joint)."""
        return self.segments[-1]

    @property
    def nominal_length(self) -> float:
        """|p_in_out| at q = 0 (clipped into the joint ranges) [m]: Table I's length."""
        q = [min(max(0.0, j.lower), j.upper) for j in self.joints]
        return float(np.linalg.norm(self.T_in_out(q)[:3, 3]))

    @property
    def radius(self) -> float:
        """The largest radius of the module's collision cylinders [m] (0 without one)."""
        return max((c.radius for c in self.collisions), default=0.0)

    def T_in_out(self, q: float | Iterable[float] = 0.0) -> np.ndarray:
        """4x4 pose of the out frame in the in frame at joint positions q [rad] or [m]
        (one number for a module with one joint, one per joint otherwise)."""
        values = [float(q)] * len(self.joints) if isinstance(q, int | float) else list(q)
        if len(values) != len(self.joints):
            raise ValueError(f"{self.name} has {len(self.joints)} joints, got {len(values)} q")
        T = self.segments[0].copy()
        for joint, value, segment in zip(self.joints, values, self.segments[1:], strict=True):
            T = T @ axis_transform(joint.type, joint.axis, value) @ segment
        return T

    def urdf(self, prefix: str, *, shapes: bool = True, inertial: bool = True) -> str:
        """The fragment's URDF elements with ``${prefix}`` replaced; without ``shapes``, with
        no ``<visual>`` or ``<collision>`` elements (what a kinematic model reads); without
        ``inertial`` (and without shapes) also with no ``<inertial>`` elements (the joints,
        frames and limits alone)."""
        if shapes:
            template = self.template
        else:
            template = self._kinematic_template if inertial else self._skeleton_template
        return template.replace(PREFIX, prefix)

    @cached_property
    def _kinematic_template(self) -> str:
        """:attr:`template` without the links' visual and collision elements."""
        return self._without("link/visual", "link/collision")

    @cached_property
    def _skeleton_template(self) -> str:
        """:attr:`template` without the links' visual, collision and inertial elements."""
        return self._without("link/visual", "link/collision", "link/inertial")

    def _without(self, *paths: str) -> str:
        """:attr:`template` without the elements at ``paths`` and without the origins' zero
        attributes (``rpy="0 0 0"``, an origin of ``xyz="0 0 0"`` alone): urdfdom's defaults,
        the same model, and parsing them is a sixth of Pinocchio's time."""
        root = etree.fromstring(f"<fragment>{self.template}</fragment>")
        for element in [e for path in paths for e in root.findall(path)]:
            element.getparent().remove(element)
        for origin in root.iter("origin"):
            if _zeros(origin.get("rpy")):
                del origin.attrib["rpy"]
            if set(origin.attrib) <= {"xyz"} and _zeros(origin.get("xyz", "0 0 0")):
                origin.getparent().remove(origin)
        return "\n".join(_strip(etree.tostring(e, encoding="unicode")) for e in root)


# --------------------------------------------------------------------------- parsing


class _Reader:
    """Parses numbers and attributes of one module file, raising ModuleError with context."""

    def __init__(self, path: Path):
        self.path = path

    def fail(
        self, problem: str, element: etree._Element | None = None, where: str = ""
    ) -> ModuleError:
        line = element.sourceline if element is not None else None
        return ModuleError(self.path, problem, element=where or _describe(element), line=line)

    def attr(self, element: etree._Element, name: str, where: str = "") -> str:
        value = element.get(name)
        if value is None:
            raise self.fail(f"missing attribute '{name}'", element, where)
        return value

    def floats(
        self,
        element: etree._Element,
        name: str,
        count: int,
        *,
        where: str = "",
        default: str | None = None,
    ) -> tuple[float, ...]:
        text = element.get(name, default)
        if text is None:
            raise self.fail(f"missing attribute '{name}'", element, where)
        parts = rules.split_vector(text) if count > 1 else [text]
        if len(parts) != count:
            raise self.fail(
                f"'{name}' must hold {count} number(s), got {text!r:.60}", element, where
            )
        bound = rules.NUMBER_BOUNDS.get((str(element.tag), name))
        values = []
        for part in parts:
            value = rules.parse_number(part)
            if value is None and part.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
                value = math.inf
            if value is None:
                raise self.fail(
                    f"'{name}' must be an ASCII decimal number"
                    f"{' without spaces' if count == 1 else ''} (URDF), got {part!r:.40}",
                    element,
                    where,
                )
            if not math.isfinite(value):
                raise self.fail(
                    f"'{name}' must be a finite number, got {part!r:.40}", element, where
                )
            values.append(value)
        if bound is not None and count > 1:
            self.bounded(element, name, values, bound, where)
        return tuple(values)

    def bounded(
        self,
        element: etree._Element,
        name: str,
        values: Iterable[float],
        bound: tuple[float, float],
        where: str,
    ) -> None:
        for value in values:
            if not bound[0] <= value <= bound[1]:
                raise self.fail(
                    f"'{name}' must be in [{bound[0]:g}, {bound[1]:g}], got {value:g}",
                    element,
                    where,
                )

    def number(
        self,
        element: etree._Element,
        name: str,
        *,
        where: str = "",
        minimum: float | None = None,
        positive: bool = False,
    ) -> float:
        (value,) = self.floats(element, name, 1, where=where)
        if positive and value <= 0.0:
            raise self.fail(f"'{name}' must be > 0, got {value:g}", element, where)
        if minimum is not None and value < minimum:
            raise self.fail(f"'{name}' must be >= {minimum:g}, got {value:g}", element, where)
        bound = rules.NUMBER_BOUNDS.get((str(element.tag), name))
        if bound is not None:
            self.bounded(element, name, (value,), bound, where)
        return value

    def origin_values(self, parent: etree._Element, where: str) -> tuple[Vec3, Vec3]:
        """The ``xyz`` [m] and ``rpy`` [rad] of parent's ``<origin>`` (zeros when absent)."""
        element = parent.find("origin")
        if element is None:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        xyz = self.floats(element, "xyz", 3, where=f"{where} <origin>", default="0 0 0")
        rpy = self.floats(element, "rpy", 3, where=f"{where} <origin>", default="0 0 0")
        return (xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2])

    def origin(self, parent: etree._Element, where: str) -> np.ndarray:
        """4x4 transform of parent's ``<origin>``."""
        return transform(*self.origin_values(parent, where))


def _describe(element: etree._Element | None) -> str:
    if element is None:
        return ""
    name = element.get("name")
    return f'<{element.tag} name="{name}">' if name is not None else f"<{element.tag}>"


def _local(reader: _Reader, element: etree._Element, what: str) -> str:
    name = reader.attr(element, what)
    if not name.startswith(PREFIX) or len(name) == len(PREFIX):
        raise reader.fail(
            f"'{what}' must be '{PREFIX}' followed by a name (assembly replaces "
            f"the prefix to keep names unique), got {name!r}",
            element,
        )
    local = name[len(PREFIX) :]
    if not _LOCAL.match(local) or len(local) > rules.MAX_ELEMENT_NAME:
        raise reader.fail(
            f"'{what}' after '{PREFIX}' must be letters, digits or '_', at most "
            f"{rules.MAX_ELEMENT_NAME} characters, got {local!r:.60}",
            element,
        )
    return local


def parse_module(path: Path | str, text: str | bytes | None = None) -> ModuleSpec:
    """Parse and validate one module file.

    Args:
        path: The module file; read unless ``text`` is given.
        text: The file's content, to parse without reading ``path``.

    Raises:
        ModuleError: On the first problem found, naming the file, element and what is valid.
    """
    path = Path(path)
    reader = _Reader(path)
    if text is None:
        text = read_bytes(
            path, MAX_MODULE_BYTES, lambda problem: ModuleError(path, f"the module file {problem}")
        )
    data = text.encode() if isinstance(text, str) else text
    decode_utf8(data, lambda problem: ModuleError(path, f"the module file {problem}"))
    root = _parse_xml(path, data)
    if root.tag != "module":
        raise reader.fail(f"the root element must be <module>, got <{root.tag}>", root)
    for match in _PLACEHOLDER.finditer(etree.tostring(root, encoding="unicode")):
        if match.group(0) != PREFIX:
            raise reader.fail(
                f"unknown placeholder {match.group(0)!r}; the only one is '{PREFIX}'", root
            )
    _check_vocabulary(reader, root)
    name = reader.attr(root, "name")
    if not _NAME.match(name) or len(name) > rules.MAX_MODULE_NAME:
        raise reader.fail(
            f"module name {name!r:.40} must be a letter followed by letters, digits "
            f"or '_' ('-' separates the modules of a composition), at most "
            f"{rules.MAX_MODULE_NAME} characters",
            root,
        )
    kind = reader.attr(root, "kind")
    if kind not in KINDS:
        raise reader.fail(f"unknown kind {kind!r}; valid kinds: {', '.join(KINDS)}", root)
    in_link = reader.attr(root, "in")
    out_link = reader.attr(root, "out")
    price = None if root.get("price") is None else reader.number(root, "price", minimum=0.0)

    links: dict[str, etree._Element] = {}
    joints: dict[str, etree._Element] = {}
    description = ""
    body: list[etree._Element] = []
    declared: list[etree._Element] = []
    for child in root:
        if not isinstance(child.tag, str):  # comments, processing instructions
            continue
        if child.tag == "description":
            description = " ".join((child.text or "").split())
            continue
        if child.tag == "connector":
            declared.append(child)
            continue
        if child.tag == "material":
            raise reader.fail(
                "a top-level <material> would be defined once per module of a composition; "
                "define the material inside the <visual> that uses it",
                child,
            )
        if child.tag not in ("link", "joint"):
            raise reader.fail(
                f"unknown element <{child.tag}>; a module holds <description>, <connector>, "
                "<link> and <joint>",
                child,
            )
        body.append(child)
        local = _local(reader, child, "name")
        table = links if child.tag == "link" else joints
        if local in table:
            raise reader.fail(f"duplicate {child.tag} name {PREFIX}{local}", child)
        table[local] = child

    for frame, which in ((in_link, "in"), (out_link, "out")):
        if frame not in links:
            raise reader.fail(
                f"the '{which}' frame {frame!r} is not a link of the module; "
                f"links: {', '.join(links) or 'none'}",
                root,
            )

    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    moving: list[JointSpec] = []
    for jname, element in joints.items():
        where = _describe(element)
        jtype = reader.attr(element, "type")
        if jtype not in ("fixed", "revolute", "prismatic"):
            raise reader.fail(
                f"joint type {jtype!r} is not supported; valid types: fixed, "
                "revolute, prismatic (give continuous joints finite limits)",
                element,
            )
        ends = []
        for tag in ("parent", "child"):
            end = element.find(tag)
            if end is None:
                raise reader.fail(f"missing <{tag} link=...>", element)
            link = _local(reader, end, "link")
            if link not in links:
                raise reader.fail(
                    f"<{tag}> names link {PREFIX}{link}, which the module does not define",
                    end,
                    f"{where} <{tag}>",
                )
            ends.append(link)
        parent, child_link = ends
        if child_link in parent_of:
            raise reader.fail(
                f"link {PREFIX}{child_link} has two parents "
                f"({PREFIX}{parent_of[child_link][0]} and {PREFIX}{jname}); "
                "a module is a tree",
                element,
            )
        parent_of[child_link] = (jname, parent)
        reader.origin(element, where)
        if jtype == "fixed":
            continue
        axis_el = element.find("axis")
        if axis_el is None:
            raise reader.fail(
                "a moving joint needs an explicit <axis xyz=...> (unit vector)", element
            )
        axis = reader.floats(axis_el, "xyz", 3, where=f"{where} <axis>")
        norm = math.sqrt(sum(a * a for a in axis))
        if norm < 1e-12:
            raise reader.fail(
                "the axis is zero; give a unit vector such as '0 0 1'", axis_el, f"{where} <axis>"
            )
        if abs(norm - 1.0) > 1e-6:
            raise reader.fail(
                f"the axis has norm {norm:g}; give a unit vector", axis_el, f"{where} <axis>"
            )
        limit = element.find("limit")
        if limit is None:
            raise reader.fail("a moving joint needs <limit lower upper effort velocity>", element)
        lw = f"{where} <limit>"
        lower = reader.number(limit, "lower", where=lw)
        upper = reader.number(limit, "upper", where=lw)
        low, high = rules.LIMIT_BOUNDS[jtype]
        for value, which in ((lower, "lower"), (upper, "upper")):
            if not low <= value <= high:
                raise reader.fail(
                    f"'{which}' of a {jtype} joint must be in [{low:g}, {high:g}], got {value:g}",
                    limit,
                    lw,
                )
        if not lower < upper:
            raise reader.fail(f"lower ({lower:g}) must be < upper ({upper:g})", limit, lw)
        effort = reader.number(limit, "effort", where=lw, positive=True)
        velocity = reader.number(limit, "velocity", where=lw, positive=True)
        moving.append(
            JointSpec(
                jname,
                cast(JointType, jtype),
                (axis[0], axis[1], axis[2]),
                lower,
                upper,
                effort,
                velocity,
            )
        )

    if in_link in parent_of:
        raise reader.fail(
            f"the in frame {PREFIX}{in_link} must be the module's root, but joint "
            f"{PREFIX}{parent_of[in_link][0]} is its parent",
            links[in_link],
        )
    _check_tree(reader, links, parent_of, in_link)

    path_joints: list[str] = []  # joints from in to out, proximal first
    cursor = out_link
    while cursor != in_link:
        jname, cursor = parent_of[cursor]
        path_joints.insert(0, jname)
    by_name = {j.name: j for j in moving}
    off = [j.name for j in moving if j.name not in path_joints]
    if off:
        raise reader.fail(
            f"moving joint {PREFIX}{off[0]} is not between the in and out frames", joints[off[0]]
        )
    fewest, most = _DOF[kind]
    if not fewest <= len(moving) <= most:
        valid = str(fewest) if fewest == most else f"{fewest} to {most}"
        raise reader.fail(
            f"a {kind} module has {valid} moving joint(s), this one has {len(moving)}", root
        )

    segments: list[np.ndarray] = []
    ordered: list[JointSpec] = []
    T = np.eye(4)
    for jname in path_joints:
        element = joints[jname]
        T = T @ reader.origin(element, _describe(element))
        if jname in by_name:
            segments.append(T)
            ordered.append(by_name[jname])
            T = np.eye(4)
    segments.append(T)

    mass = 0.0
    cylinders: list[Cylinder] = []
    for lname, element in links.items():
        mass += _check_link(reader, lname, element, cylinders)
    if declared:
        in_connector, out_connector = _connectors(reader, declared, in_link, out_link)
        if kind == "end_effector" and not cylinders:
            raise reader.fail(
                "an end effector needs at least one <collision> cylinder (the payload "
                "sphere at the TCP takes its radius)",
                root,
            )
    else:
        in_connector, out_connector = paper_connectors(kind, in_link, out_link)
        if len(cylinders) != 1:
            raise reader.fail(
                f"a module without connectors needs exactly one <collision> cylinder (the "
                f"collision stage checks it as the module's collision shape), found "
                f"{len(cylinders)}",
                root,
            )

    length = _reach_length(segments, ordered)
    template = "\n".join(_strip(etree.tostring(e, encoding="unicode")) for e in body)
    return ModuleSpec(
        name=name,
        kind=cast(Kind, kind),
        path=path,
        description=description,
        in_link=in_link,
        out_link=out_link,
        joints=tuple(ordered),
        collisions=tuple(cylinders),
        mass=mass,
        length=length,
        segments=tuple(segments),
        template=template,
        price=price,
        in_connector=in_connector,
        out_connector=out_connector,
        declares_connectors=bool(declared),
    )


def _connectors(
    reader: _Reader, declared: list[etree._Element], in_link: str, out_link: str
) -> tuple[Connector, Connector]:
    """The (in, out) connectors a module declares: one on each of its in and out frames."""
    found: dict[str, Connector] = {}
    for element in declared:
        name = reader.attr(element, "name")
        if not _LOCAL.match(name) or len(name) > rules.MAX_ELEMENT_NAME:
            raise reader.fail(
                f"connector name must be letters, digits or '_', at most "
                f"{rules.MAX_ELEMENT_NAME} characters, got {name!r:.60}",
                element,
            )
        frame = reader.attr(element, "frame")
        if frame not in (in_link, out_link):
            raise reader.fail(
                f"'frame' must be the module's in frame {in_link!r} or out frame "
                f"{out_link!r}, got {frame!r:.60}",
                element,
            )
        if frame in found:
            raise reader.fail(f"a second connector on frame {frame!r}; give one each", element)
        ctype = reader.attr(element, "type")
        if not _LOCAL.match(ctype) or len(ctype) > rules.MAX_ELEMENT_NAME:
            raise reader.fail(
                f"connector type must be letters, digits or '_', got {ctype!r:.60}", element
            )
        text = element.get("size", "")
        count = len(rules.split_vector(text))
        if count > rules.MAX_CONNECTOR_SIZES:
            raise reader.fail(
                f"'size' holds at most {rules.MAX_CONNECTOR_SIZES} numbers, got {count}", element
            )
        size = reader.floats(element, "size", count) if count else ()
        gender = element.get("gender", "h")
        if gender not in GENDERS:
            raise reader.fail(
                f"'gender' must be m (male), f (female) or h (hermaphroditic), got {gender!r:.20}",
                element,
            )
        found[frame] = Connector(name, frame, ctype, tuple(size), cast(Gender, gender))
    missing = [f for f in (in_link, out_link) if f not in found]
    if missing:
        raise reader.fail(
            f"no connector on frame {missing[0]!r}; a module that declares connectors "
            "declares one on its in frame and one on its out frame",
            declared[0],
        )
    return found[in_link], found[out_link]


def _parse_xml(path: Path, data: bytes) -> etree._Element:
    """The root of a fragment, refusing DTDs, entities and processing instructions."""
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False
    )
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as e:
        raise ModuleError(path, f"malformed XML: {e.msg}", line=e.lineno) from e
    tree = root.getroottree()
    if (tree.docinfo.encoding or "UTF-8").upper() not in ("UTF-8", "UTF8"):
        raise ModuleError(
            path, f"declares encoding {tree.docinfo.encoding!r}; module files are UTF-8", line=1
        )
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        line = data[: max(data.find(b"<!DOCTYPE"), 0)].count(b"\n") + 1
        raise ModuleError(
            path,
            "a DOCTYPE (DTD, entities) is not allowed in a module file; write values out",
            line=line,
        )
    node: etree._Element | None = root.getprevious()
    while node is not None:
        if isinstance(node, etree._ProcessingInstruction):
            raise ModuleError(path, "processing instructions are not allowed", line=node.sourceline)
        node = node.getprevious()
    for element in root.iter():
        if isinstance(element, etree._ProcessingInstruction):
            raise ModuleError(
                path, "processing instructions are not allowed", line=element.sourceline
            )
        if isinstance(element, etree._Entity):
            raise ModuleError(path, "entity references are not allowed", line=element.sourceline)
    return root


def _check_vocabulary(reader: _Reader, root: etree._Element) -> None:
    """Refuse unknown, namespaced or refused elements and attributes; check every number."""
    _check_attributes(reader, root, rules.MODULE_ATTRIBUTES)
    for child in root:
        if not isinstance(child.tag, str):
            continue
        if child.tag in rules.TOP_ATTRIBUTES:
            _check_attributes(reader, child, rules.TOP_ATTRIBUTES[child.tag])
            _check_children(reader, child)
        elif child.tag == "description":
            _check_attributes(reader, child, frozenset())
            if len(child):
                raise reader.fail("<description> holds text only", child)
        elif child.tag == "connector":
            _check_attributes(reader, child, rules.CONNECTOR_ATTRIBUTES)
            if len(child):
                raise reader.fail("<connector> holds attributes only", child)
        elif "{" in child.tag:
            raise reader.fail(
                f"namespaced element {child.tag} (e.g. XInclude) is not allowed", child
            )


def _check_children(reader: _Reader, element: etree._Element) -> None:
    allowed = rules.ELEMENTS.get(str(element.tag), {})
    for child in element:
        if not isinstance(child.tag, str):  # comments
            continue
        tag = child.tag
        if tag in rules.REFUSED:
            raise reader.fail(rules.REFUSED[tag], child)
        if tag not in allowed:
            valid = ", ".join(f"<{t}>" for t in allowed) or "nothing"
            raise reader.fail(f"unknown element <{tag}> in <{element.tag}>; valid: {valid}", child)
        _check_attributes(reader, child, allowed[tag])
        for attribute in child.attrib:
            key = (tag, str(attribute))
            if key in rules.NUMBER_BOUNDS or key in (("limit", "lower"), ("limit", "upper")):
                size = rules.VECTOR_SIZES.get(key, 1)
                if size == 1:
                    reader.number(
                        child,
                        str(attribute),
                        positive=key in rules.POSITIVE,
                        minimum=0.0 if key in rules.NON_NEGATIVE else None,
                    )
                else:
                    reader.floats(child, str(attribute), size)
        _check_children(reader, child)


def _check_attributes(reader: _Reader, element: etree._Element, allowed: frozenset[str]) -> None:
    for attribute in element.attrib:
        if attribute not in allowed:
            valid = ", ".join(sorted(allowed)) or "none"
            raise reader.fail(
                f"unknown attribute {str(attribute)!r:.60} of <{element.tag}>; valid: {valid}",
                element,
            )


def _check_tree(
    reader: _Reader,
    links: dict[str, etree._Element],
    parent_of: dict[str, tuple[str, str]],
    in_link: str,
) -> None:
    """Every link reaches the in frame through its parents, without cycles (linear time)."""
    rooted = {in_link}
    for link in links:
        trail: list[str] = []
        on_trail: set[str] = set()
        cursor = link
        while cursor not in rooted:
            if cursor in on_trail:
                raise reader.fail(
                    f"the joints form a cycle through link {PREFIX}{cursor}", links[cursor]
                )
            if cursor not in parent_of:
                raise reader.fail(
                    f"link {PREFIX}{link} is not connected to the in frame {PREFIX}{in_link}",
                    links[link],
                )
            trail.append(cursor)
            on_trail.add(cursor)
            cursor = parent_of[cursor][1]
        rooted.update(trail)


def _zeros(text: str | None) -> bool:
    """True for three numbers that are all +0.0 (what urdfdom assumes for an absent origin)."""
    if text is None:
        return False
    values = [float(t) for t in text.split()]
    return len(values) == 3 and all(v == 0.0 and math.copysign(1.0, v) > 0 for v in values)


def _strip(xml: str) -> str:
    return "\n".join(line.rstrip() for line in xml.strip().splitlines())


def _check_link(
    reader: _Reader, lname: str, element: etree._Element, cylinders: list[Cylinder]
) -> float:
    """Validate a link's visuals, collisions and inertial; return its mass [kg]."""
    where = _describe(element)
    for tag in ("visual", "collision"):
        for shape in element.findall(tag):
            sw = f"{where} <{tag}>"
            xyz, rpy = reader.origin_values(shape, sw)
            geometry = shape.find("geometry")
            if geometry is None or len(geometry) != 1:
                raise reader.fail("needs one <geometry> with one shape", shape, sw)
            (geom,) = geometry
            gw = f"{sw} <{geom.tag}>"
            if geom.tag == "cylinder":
                radius = reader.number(geom, "radius", where=gw, positive=True)
                length = reader.number(geom, "length", where=gw, positive=True)
                if tag == "collision":
                    cylinders.append(Cylinder(lname, xyz, rpy, radius, length))
            elif tag == "collision":
                raise reader.fail(
                    f"collision geometry must be a <cylinder> (got <{geom.tag}>); "
                    "<capsule> is not standard URDF",
                    geom,
                    gw,
                )
            elif geom.tag == "sphere":
                reader.number(geom, "radius", where=gw, positive=True)
            elif geom.tag == "box":
                size = reader.floats(geom, "size", 3, where=gw)
                if min(size) <= 0:
                    raise reader.fail("box sizes must be > 0", geom, gw)
            elif geom.tag == "mesh":
                reader.attr(geom, "filename", gw)
                if geom.get("scale") is not None:
                    reader.floats(geom, "scale", 3, where=gw)
            else:
                raise reader.fail(
                    f"unknown geometry <{geom.tag}>; valid: box, cylinder, sphere, mesh", geom, gw
                )
    inertial = element.find("inertial")
    if inertial is None:
        return 0.0
    iw = f"{where} <inertial>"
    reader.origin(inertial, iw)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise reader.fail("missing <mass value=...>", inertial, iw)
    mass = reader.number(mass_el, "value", where=f"{iw} <mass>", minimum=0.0)
    inertia = inertial.find("inertia")
    if inertia is None:
        raise reader.fail("missing <inertia ixx ixy ixz iyy iyz izz>", inertial, iw)
    ew = f"{iw} <inertia>"
    v = {k: reader.number(inertia, k, where=ew) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    for k in ("ixx", "iyy", "izz"):
        if v[k] < 0:
            raise reader.fail(f"'{k}' must be >= 0, got {v[k]:g}", inertia, ew)
    matrix = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(matrix)
    scale = max(1e-12, float(np.max(np.abs(moments))))
    if moments[0] < -1e-9 * scale:
        raise reader.fail(
            f"the inertia matrix is not positive semi-definite (principal moments "
            f"{', '.join(f'{m:.4g}' for m in moments)})",
            inertia,
            ew,
        )
    a, b, c = moments
    if a + b < c - 1e-6 * scale:
        raise reader.fail(
            f"the principal moments {a:.4g}, {b:.4g}, {c:.4g} break the triangle "
            "inequality (no rigid body has them)",
            inertia,
            ew,
        )
    return mass


def _reach_length(segments: list[np.ndarray], joints: list[JointSpec]) -> float:
    """Upper bound of |p_in_out| over the joint ranges [m] (exact for the paper's modules).

    Without a joint, |p_in_out|; with one, the distance to the joint plus the largest distance
    from it to the out frame; with several, the sum of the segments' lengths plus each
    prismatic joint's largest travel (the triangle inequality).
    """
    norms = [float(np.linalg.norm(T[:3, 3])) for T in segments]
    if len(joints) != 1:
        return sum(norms) + sum(
            max(abs(j.lower), abs(j.upper)) for j in joints if j.type == "prismatic"
        )
    (joint,) = joints
    if joint.type == "revolute":
        return norms[0] + norms[1]
    axis = np.asarray(joint.axis)
    far = max(
        float(np.linalg.norm(segments[1][:3, 3] + axis * q)) for q in (joint.lower, joint.upper)
    )
    return norms[0] + far


def natural_key(name: str) -> tuple[object, ...]:
    """Sort key that orders ``J2`` before ``J10``."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def sort_modules(specs: Iterable[ModuleSpec]) -> list[ModuleSpec]:
    """Modules in library order: by kind (base, joint, link, end effector), then natural name."""
    return sorted(specs, key=lambda s: (KINDS.index(s.kind), natural_key(s.name)))
