"""The module table of a library (like the paper's Table I), as text or Markdown."""

from __future__ import annotations

from synth.io.report import format_table
from synth.model.library import ModuleLibrary
from synth.model.module import ModuleSpec

HEADER = [
    "module",
    "kind",
    "length [m]",
    "reach [m]",
    "diameter [m]",
    "joint",
    "max tau/force",
    "limits",
    "mass [kg]",
    "price",
]


def module_row(spec: ModuleSpec) -> list[str]:
    """One row: name, kind, length (q = 0), reach length (eq. 3's term), diameter, joint type,
    effort, limits, mass, price."""
    columns: list[list[str]] = []
    for joint in spec.joints:  # a module with several joints lists them with " + "
        if joint.type == "revolute":
            columns.append(
                ["revolute", f"{joint.effort:g} N m", f"[{joint.lower:.4g}, {joint.upper:.4g}] rad"]
            )
        else:
            columns.append(
                ["prismatic", f"{joint.effort:g} N", f"[{joint.lower:g}, {joint.upper:g}] m"]
            )
    kinematics = [" + ".join(c) for c in zip(*columns, strict=True)] if columns else ["-"] * 3
    return [
        spec.name,
        spec.kind.replace("_", " "),
        f"{spec.nominal_length:.4g}",
        f"{spec.length:.4g}",
        f"{2 * spec.radius:.4g}",
        *kinematics,
        f"{spec.mass:.4g}",
        "-" if spec.price is None else f"{spec.price:g}",
    ]


def header(library: ModuleLibrary) -> list[str]:
    """The table's header, the price column in the library's currency."""
    unit = f"price [{library.currency}]" if library.currency else "price"
    return [*HEADER[:-1], unit]


def module_table(library: ModuleLibrary) -> str:
    """Plain-text table of the library's modules."""
    title = f"library {library.name!r} ({library.path}), {len(library)} modules"
    return title + "\n" + format_table(header(library), [module_row(m) for m in library])


def module_table_markdown(library: ModuleLibrary) -> str:
    """Markdown table of the library's modules, with each module's description."""
    names = [*header(library), "description"]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for spec in library:
        lines.append("| " + " | ".join([*module_row(spec), spec.description]) + " |")
    return "\n".join(lines)
