"""A seeded corpus of hostile inputs, generated from the valid ones.

Each :class:`Case` is a ``synth`` command line and what its one error line must name. Four
families: task files (mutations of the built-in task), module libraries (mutations of the
paper library's fragments), CLI calls, and damaged results folders. Every case is hostile:
synth must refuse it with one line (exit 1; click's usage errors exit 2), start no run, and
never print a traceback.
"""

from __future__ import annotations

import codecs
import json
import math
import os
import random
import re
import shutil
import sqlite3
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from synth.model.library import shipped_libraries_root
from synth.model.limits import task_bound
from synth.model.task import default_task_text

PAPER = shipped_libraries_root() / "paper"


@dataclass(frozen=True)
class Case:
    """One hostile input.

    Attributes:
        family: ``task``, ``module``, ``cli`` or ``results``.
        label: What was done, for the test id.
        build: Writes the case's files under a folder and returns the command's arguments.
        names: Substrings the error line must hold (the file, the field or element).
        report: True when the command may answer with a tampering report (``synth check``:
            several ``tampered:`` lines) instead of one error line.
    """

    family: str
    label: str
    build: Callable[[Path], list[str]]
    names: tuple[str, ...]
    report: bool = False


# --------------------------------------------------------------------------- TOML writing


class Raw(str):
    """A TOML value written as is (a literal Python cannot produce, e.g. 5000 digits)."""


def _value(v: Any) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def to_toml(data: dict[str, Any]) -> str:
    """TOML text of a task-shaped mapping (tables, arrays of tables, inline values)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not _is_table(v)]
    for k, v in data.items():
        if isinstance(v, dict) and not isinstance(v, Raw):
            lines.append(f"[{_key(k)}]")
            lines += [f"{_key(a)} = {_value(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for table in v:
                lines.append(f"[[{_key(k)}]]")
                lines += [f"{_key(a)} = {_value(b)}" for a, b in table.items()]
    return "\n".join(lines) + "\n"


def _is_table(v: Any) -> bool:
    return (isinstance(v, dict) and not isinstance(v, Raw)) or (
        isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
    )


# --------------------------------------------------------------------------- tasks


def _leaves(
    data: Any, at: str = "", path: tuple[Any, ...] = ()
) -> Iterator[tuple[str, tuple[Any, ...]]]:
    """(dotted field name, key path) of every number of a task mapping."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, f"{at}.{k}" if at else k, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, f"{at}[{i}]", (*path, i))
    elif isinstance(data, int | float) and not isinstance(data, bool):
        yield at, path


def _set(data: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


ALWAYS_HOSTILE = [
    math.nan,
    math.inf,
    -math.inf,
    "ten",
    True,
    [1, 2],
    {"a": 1},
    1e308,
    -1e308,
    2**70,
    -(2**70),
    Raw("1" + "0" * 5000),
]


def _out_of_bound(field: str) -> list[Any]:
    bound = task_bound(field)
    if bound is None:
        return []
    values: list[Any] = []
    integral = float(bound.low).is_integer() and float(bound.high).is_integer()
    if field.split(".")[-1] in ("tolerance", "orientation_tolerance"):
        return [0.05, 10.0, 5e-324, 0.0, -1e-3]
    if integral and bound.high >= 1 and bound.low >= 0:
        values += [int(bound.high) * 10 + 1, int(bound.low) - 1]
    else:
        width = bound.high - bound.low
        values += [bound.high + max(width, 1.0), bound.low - max(width, 1.0)]
        if bound.low > 0:
            values += [bound.low / 1e5, 5e-324]
    return values


def _write(folder: Path, name: str, text: str | bytes) -> Path:
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _task_run(content: Callable[[], str | bytes], name: str = "task.toml"):
    def build(folder: Path) -> list[str]:
        path = _write(folder, name, content())
        return ["run", str(path), "--out", str(folder / "out"), "-q", "-w", "1"]

    return build


def task_cases(rng: random.Random) -> list[Case]:
    base = tomllib.loads(default_task_text())
    cases = []
    for field, path in _leaves(base):
        for value in [*ALWAYS_HOSTILE, *_out_of_bound(field)]:
            data = json.loads(json.dumps(base))
            _set(data, path, value)
            text = to_toml(data)
            label = f"{field}={_value(value)[:20]}"
            # A value beyond Python's int digits limit stops the TOML parser itself.
            names = ("task.toml",) if isinstance(value, Raw) else ("task.toml", f"{field}:")
            cases.append(Case("task", label, _task_run(lambda t=text: t), names))

    def structural(label: str, change: Callable[[dict[str, Any]], None], *names: str) -> None:
        data = json.loads(json.dumps(base))
        change(data)
        text = to_toml(data)
        cases.append(Case("task", label, _task_run(lambda: text), ("task.toml", *names)))

    for table in ("base", "start", "goal", "payload", "path", "dof", "ik", "planner"):
        structural(f"{table}.unknown", lambda d, t=table: d[t].update(bogus=1), f"{table}.bogus")
        structural(f"{table}=3", lambda d, t=table: d.update({t: 3}), f"{table}:")
        structural(f"{table}.unicode-key", lambda d, t=table: d[t].update({"é\n": 1}), f"{table}.")
    for key in ("start", "goal"):
        structural(f"no {key}", lambda d, k=key: d.pop(k), f"{key}:")
        structural(f"no {key}.position", lambda d, k=key: d[k].pop("position"), f"{key}.position")
    structural("name=3", lambda d: d.update(name=3), "name:")
    structural("name long", lambda d: d.update(name="x" * 5000), "name:")
    structural("name newline", lambda d: d.update(name="a\nb"), "name:")
    structural("method junk", lambda d: d["planner"].update(method="astar"), "planner.method")
    structural("method number", lambda d: d["planner"].update(method=3), "planner.method")
    structural("gravity flag", lambda d: d["payload"].update(module_gravity=1), "module_gravity")
    structural("obstacles table", lambda d: d.update(obstacles=Raw("{ a = 1 }")), "obstacles:")
    structural("obstacle type", lambda d: d["obstacles"][0].update(type="cone"), "obstacles[0]")
    structural("obstacle box no size", lambda d: d["obstacles"][0].update(type="box"), "[0].")
    structural(
        "obstacle box zero",
        lambda d: (
            d["obstacles"][0].update(type="box", size=[0, 1, 1], radius=None)
            or d["obstacles"][0].pop("radius")
        ),
        "obstacles[0].size",
    )
    structural(
        "obstacles 1001",
        lambda d: d.update(
            obstacles=[{"center": [9.0, 9.0, float(i)], "radius": 0.01} for i in range(1001)]
        ),
        "obstacles:",
    )
    structural("start=goal", lambda d: d["goal"].update(position=d["start"]["position"]), "goal.")
    structural(
        "goal at base",
        lambda d: d["goal"].update(position=d["base"]["position"]),
        "goal.position",
    )
    structural(
        "start at base",
        lambda d: d["start"].update(position=[1e-4, 0.0, 0.0]),
        "start.position",
    )
    structural(
        "obstacle holds base",
        lambda d: d["obstacles"][0].update(center=[0.1, 0.0, 0.0], radius=0.3),
        "obstacles[0]",
    )
    structural(
        "start in obstacle",
        lambda d: d["obstacles"][0].update(center=d["start"]["position"]),
        "start.position",
    )
    structural("dof max<min", lambda d: d["dof"].update(min=5, max=3), "dof.max")
    for dof in (12, 20, 99):
        structural(f"dof max {dof}", lambda d, m=dof: d["dof"].update(max=m), "dof.max")
    structural(
        "samples",
        lambda d: (d["path"].update(dt=1e-4), d["planner"].update(check_factor=100)),
        "check_factor",
    )
    structural("dt 5e-324", lambda d: d["path"].update(dt=5e-324), "path.dt")
    structural("nested", lambda d: d.update(name=Raw("[" * 900 + "]" * 900)), "task.toml")
    structural("tolerance flag", lambda d: d["ik"].update(large_tolerance=1), "large_tolerance")

    text = default_task_text()
    encoded = {
        "utf-16": text.encode("utf-16"),
        "utf-16-le-bom": codecs.BOM_UTF16_LE + text.encode("utf-16-le"),
        "latin-1": text.replace("paper", "papér").encode("latin-1"),
        "nul": text.replace("paper", "pa\0per").encode(),
        "binary": bytes(rng.randrange(256) for _ in range(4000)),
        "too-big": (text + "#" * (1 << 20)).encode(),
        "empty": b"",
        "toml-error": text.replace("[start]", "[start").encode(),
        "truncated": text[: text.index("1.5, 1.5")].encode(),
        "digits": (text + "\nx = " + "9" * 5000 + "\n").encode(),
        "deep": (text + "\nx = " + "[" * 900 + "]" * 900 + "\n").encode(),
    }
    for label, data in encoded.items():
        names = ("task.toml",) if label != "empty" else ("task.toml", "is required")
        cases.append(Case("task", f"file {label}", _task_run(lambda d=data: d), names))

    def special(label: str, make: Callable[[Path], str]) -> Case:
        def build(folder: Path) -> list[str]:
            return ["run", make(folder), "--out", str(folder / "out"), "-q"]

        return Case("task", label, build, ("task",))

    def fifo(folder: Path) -> str:
        path = folder / "task.toml"
        os.mkfifo(path)
        return str(path)

    def directory(folder: Path) -> str:
        (folder / "task.toml").mkdir()
        return str(folder / "task.toml")

    def dev_zero(folder: Path) -> str:
        del folder
        return "/dev/zero"

    def missing(folder: Path) -> str:
        return str(folder / "nothing" / "task.toml")

    cases += [
        special("fifo", fifo),
        special("directory", directory),
        special("/dev/zero", dev_zero),
        special("missing", missing),
    ]
    return cases


# --------------------------------------------------------------------------- modules

NUMBER_POISON = [
    "8_0",
    "\uff18\uff10",  # full-width 80
    "\u0668\u0660",  # Arabic-Indic 80
    " 80 ",
    "80 ",
    " 80",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0x50",
    "",
    "eighty",
    "1,5",
    "+-1",
    "1e",
    "\u0661",  # Arabic-Indic 1
]


def _library_case(
    label: str, file: str, text: str | bytes | None, names: tuple[str, ...], extra: str = ""
) -> Case:
    def build(folder: Path) -> list[str]:
        library = folder / "lib"
        shutil.copytree(PAPER, library)
        if text is not None:
            _write(library, file, text)
        if extra:
            _write(library, extra, (PAPER / "J1.xml").read_text())
        return ["run", "--library", str(library), "--out", str(folder / "out"), "-q", "-w", "1"]

    return Case("module", label, build, names)


_ATTRIBUTE = re.compile(r'(\b[a-z_]+)="([^"$]*)"')
_NUMERIC = {
    "xyz",
    "rpy",
    "lower",
    "upper",
    "effort",
    "velocity",
    "radius",
    "length",
    "value",
    "ixx",
    "ixy",
    "ixz",
    "iyy",
    "iyz",
    "izz",
    "rgba",
    "size",
}


def module_cases(rng: random.Random) -> list[Case]:
    cases = []
    for path in sorted(PAPER.glob("*.xml")):
        text = path.read_text()
        matches = [m for m in _ATTRIBUTE.finditer(text) if m.group(1) in _NUMERIC]
        for m in matches:
            line = text[: m.start()].count("\n") + 1
            parts = m.group(2).split()
            for poison in rng.sample(NUMBER_POISON, 2):
                i = rng.randrange(len(parts))
                if len(parts) > 1 and poison.strip() != poison:
                    continue  # spaces around a vector's numbers are valid
                new = " ".join([*parts[:i], poison, *parts[i + 1 :]]) if len(parts) > 1 else poison
                mutated = text[: m.start(2)] + new + text[m.end(2) :]
                label = f"{path.name}:{line} {m.group(1)}={new!r}"
                cases.append(
                    _library_case(label, path.name, mutated, (f"{path.name}:{line}", m.group(1)))
                )
    j1 = (PAPER / "J1.xml").read_text()
    header = '<?xml version="1.0"?>'

    def j1_case(label: str, mutated: str, *names: str) -> None:
        cases.append(_library_case(label, "J1.xml", mutated, ("J1.xml", *names)))

    j1_case(
        "internal entity",
        j1.replace(header, header + '\n<!DOCTYPE m [<!ENTITY e "80">]>').replace(
            'effort="80"', 'effort="&e;"'
        ),
        "DOCTYPE",
    )
    j1_case(
        "XXE",
        j1.replace(
            header, header + '\n<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        ).replace("Revolute joint", "&x;"),
        "DOCTYPE",
    )
    j1_case(
        "external DTD",
        j1.replace(header, header + '\n<!DOCTYPE module SYSTEM "http://example.com/m.dtd">'),
        "DOCTYPE",
    )
    j1_case(
        "XInclude",
        j1.replace(
            '<link name="${prefix}out"/>',
            '<link name="${prefix}out"/>\n<xi:include xmlns:xi="http://www.w3.org/2001/XInclude"'
            ' href="/etc/passwd" parse="text"/>',
        ),
        "XInclude",
    )
    j1_case("PI", j1.replace('<link name="${prefix}out"/>', "<?evil x?>"), "processing")
    j1_case("PI before root", j1.replace(header, header + "\n<?xml-stylesheet href='a'?>"), "proc")
    j1_case(
        "mimic",
        j1.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 1"/><mimic joint="x"/>'),
        "mimic",
    )
    j1_case(
        "top material",
        j1.replace(
            '<link name="${prefix}out"/>', '<link name="${prefix}out"/><material name="m"/>'
        ),
        "<material",
    )
    j1_case("unknown element", j1.replace("<axis ", "<axle "), "<axle>")
    j1_case("unknown attribute", j1.replace("<axis ", '<axis foo="1" '), "foo")
    j1_case("unknown module attr", j1.replace('kind="joint"', 'kind="joint" cost="3"'), "cost")
    j1_case("name 300", j1.replace('name="J1"', f'name="J{"x" * 300}"'), "module name")
    j1_case("name slash", j1.replace('name="J1"', 'name="J/1"'), "module name")
    j1_case("name unicode", j1.replace('name="J1"', 'name="Jé"'), "module name")
    j1_case("link name long", j1.replace("${prefix}rotor", "${prefix}" + "r" * 100), "'name'")
    j1_case("radius 1e308", j1.replace('radius="0.1"', 'radius="1e308"'), "radius")
    j1_case("rgba nan", j1.replace('rgba="0.95 0.55 0.1 1"', 'rgba="nan 0 0 1"'), "rgba")
    j1_case("rgba 2", j1.replace('rgba="0.95 0.55 0.1 1"', 'rgba="2 0 0 1"'), "rgba")
    j1_case("inertia 1e308", j1.replace('izz="0.01"', 'izz="1e308"'), "izz")
    j1_case(
        "limits 1e308",
        j1.replace('lower="-3.141592653589793"', 'lower="-1e308"').replace(
            'upper="3.141592653589793"', 'upper="1e308"'
        ),
        "lower",
    )
    j1_case("continuous", j1.replace('type="revolute"', 'type="continuous"'), "continuous")
    j1_case("no limit", re.sub(r"<limit [^>]*/>", "", j1), "<limit")
    j1_case(
        "cycle", j1.replace('<child link="${prefix}out"/>', '<child link="${prefix}in"/>'), "in"
    )
    j1_case("utf-16", j1, "J1.xml")
    cases[-1] = _library_case("utf-16", "J1.xml", j1.encode("utf-16"), ("J1.xml",))
    cases.append(_library_case("too big", "J1.xml", j1 + "<!--" + "x" * (1 << 20) + "-->", ("J1",)))
    cases.append(_library_case("empty", "J1.xml", b"", ("J1.xml", "malformed")))
    cases.append(_library_case("J3.XML", "J3.XML", j1.replace("J1", "J3"), ("J3.XML", ".xml")))
    cases.append(_library_case("duplicate", "J9.xml", j1, ("J9.xml", "J1")))
    return cases


# --------------------------------------------------------------------------- CLI calls


def cli_cases() -> list[Case]:
    def fixed(args: list[str], *names: str, label: str = "") -> Case:
        return Case("cli", label or " ".join(args)[:60], lambda folder: _subst(args, folder), names)

    cases = [
        fixed(["export", "--dir", "{f}/d", "--indices", r], "--indices")
        for r in ("1:200000000", "0:5", "5:1", "-3:4", "a:b", "1:2:3", "1:" + "9" * 400, ":")
    ]
    cases += [
        fixed(["export", "--dir", "{f}/d", "--indices", "1:100001", "--max-dof", "99"], "at most"),
        fixed(["export", "B-J1-L1-EE1", "-o", "{f}/missing/x.urdf"], "missing/x.urdf"),
        fixed(["export", "B-J1-L1-EE1", "-o", "/dev/full"], "/dev/full"),
        fixed(["export", "B-J1-L1-EE9", "-o", "{f}/x.urdf"], "EE9"),
        fixed(["export", "B-" + "J1-" * 5000 + "EE1", "--dir", "{f}/d"], "error"),
        fixed(["task", "--write", "{f}/missing/t.toml"], "missing/t.toml"),
        fixed(["task", "--write", "/dev/full"], "/dev/full"),
        fixed(["count", "--library", "{f}/nothing"], "nothing"),
        fixed(["count", "--library", "/dev/null"], "/dev/null"),
        fixed(["run", "--planner", "astar", "--out", "{f}/o"], "--planner"),
        fixed(["run", "--out", "{f}/o", "--library", "{f}/none"], "none"),
        fixed(["explain", "{f}/none", "B-J1-L1-EE1"], "none"),
        fixed(["check", "{f}/none"], "none"),
        fixed(["check", "/dev/null"], "/dev/null"),
        fixed(["plot", "{f}/none", "-o", "{f}/x.png"], "none"),
    ]
    for option in ("--max-dof", "--min-dof"):
        for value in ("0", "10**18", str(10**18), "-1", "x", "100"):
            cases.append(fixed(["count", option, value], option, label=f"count {option} {value}"))
    for value in ("0", "-2", "x"):
        cases.append(fixed(["run", "--workers", value, "--out", "{f}/o"], "--workers"))
    for value in ("-1", "x"):
        cases.append(fixed(["list", "--limit", value], "--limit"))

    def out_case(label: str, make: Callable[[Path], str], *names: str) -> Case:
        def build(folder: Path) -> list[str]:
            return ["run", "--out", make(folder), "-q", "-w", "1"]

        return Case("cli", f"--out {label}", build, names)

    def own_folder(folder: Path) -> str:
        (folder / "mine").mkdir()
        (folder / "mine" / "compositions.sqlite").write_text("mine")
        return str(folder / "mine")

    def a_file(folder: Path) -> str:
        return str(_write(folder, "file.txt", "mine"))

    def a_fifo(folder: Path) -> str:
        os.mkfifo(folder / "fifo")
        return str(folder / "fifo")

    def a_link(folder: Path) -> str:
        (folder / "target").mkdir()
        (folder / "link").symlink_to(folder / "target")
        return str(folder / "link")

    def under_a_file(folder: Path) -> str:
        return str(_write(folder, "file.txt", "mine") / "sub")

    def empty_name(folder: Path) -> str:
        _write(folder, "mine.txt", "mine")
        os.chdir(folder)
        return ""

    cases += [
        out_case("own folder", own_folder, "not made by synth"),
        out_case("file", a_file, "file.txt", "not a folder"),
        out_case("/dev/null", lambda f: "/dev/null", "/dev/null"),
        out_case("fifo", a_fifo, "fifo"),
        out_case("symlink", a_link, "link"),
        out_case("under a file", under_a_file, "file.txt"),
        out_case("''", empty_name, "--out ''"),
    ]
    return cases


def _subst(args: list[str], folder: Path) -> list[str]:
    return [a.replace("{f}", str(folder)) for a in args]


# --------------------------------------------------------------------------- results folders


def results_cases(source: Path, rng: random.Random) -> list[Case]:
    """Damaged copies of a real results folder ``source``, each read by a command."""
    summary = json.loads((source / "summary.json").read_text())
    survivor = summary["survivors"][0]
    size = (source / "compositions.sqlite").stat().st_size

    def case(
        label: str,
        damage: Callable[[Path], None],
        names: tuple[str, ...],
        report: bool = False,
        commands: tuple[str, ...] = ("explain", "check", "plot"),
    ) -> None:
        for command in commands:

            def build(folder: Path, command: str = command) -> list[str]:
                out = folder / "results"
                shutil.copytree(source, out)
                damage(out)
                if command == "explain":
                    return ["explain", str(out), survivor]
                if command == "plot":
                    return ["plot", str(out), "-o", str(folder / "f.png")]
                if command == "plot-name":
                    return ["plot", str(out), survivor, "-o", str(folder / "f.png")]
                return ["check", str(out)]

            cases.append(Case("results", f"{label} | {command}", build, names, report))

    cases: list[Case] = []
    for cut in [*sorted(rng.sample(range(1, size), 6)), 0]:
        case(
            f"sqlite cut {cut}",
            lambda out, c=cut: (out / "compositions.sqlite").write_bytes(
                (out / "compositions.sqlite").read_bytes()[:c]
            ),
            ("compositions.sqlite",),
            commands=STORE_READERS,
        )
    case(
        "sqlite garbage",
        lambda out: (out / "compositions.sqlite").write_bytes(os.urandom(8192)),
        ("compositions.sqlite",),
        commands=STORE_READERS,
    )
    case(
        "sqlite other",
        lambda out: _other_database(out / "compositions.sqlite"),
        ("compositions.sqlite", "not a synth store"),
        commands=STORE_READERS,
    )
    case(
        "sqlite folder",
        lambda out: _replace_by_folder(out / "compositions.sqlite"),
        ("sqlite",),
        commands=STORE_READERS,
    )
    for label, content in {
        "[]": "[]",
        "null": "null",
        "string": '"x"',
        "{}": "{}",
        "invalid": "{",
        "deep": "[" * 100000 + "]" * 100000,
        "utf-16": json.dumps(summary).encode("utf-16"),
        "format 2": json.dumps({**summary, "format": 2}),
    }.items():
        case(
            f"summary {label}",
            lambda out, c=content: _write(out, "summary.json", c),
            ("summary.json",),
        )
    for key in ("task", "library", "total", "stages", "survivors", "interrupted"):
        case(
            f"summary no {key}",
            lambda out, k=key: _edit(out / "summary.json", lambda s: s.pop(k)),
            ("summary.json", key),
        )
        case(
            f"summary {key} wrong type",
            lambda out, k=key: _edit(out / "summary.json", lambda s: s.update({k: "?"})),
            ("summary.json", key),
        )
    for key in ("dt", "planner", "start", "obstacles", "force"):
        case(
            f"summary no task.{key}",
            lambda out, k=key: _edit(out / "summary.json", lambda s: s["task"].pop(k)),
            ("summary.json", f"task.{key}"),
        )
    case("summary folder", lambda out: _replace_by_folder(out / "summary.json"), ("summary.json",))
    case("no summary", lambda out: (out / "summary.json").unlink(), ("summary.json",))
    case(
        "no store",
        lambda out: (out / "compositions.sqlite").unlink(),
        ("compositions.sqlite",),
        commands=STORE_READERS,
    )
    survivor_json = f"survivors/{survivor}.json"
    for label, content in {"[]": "[]", "cut": "{", "empty": "{}"}.items():
        case(
            f"survivor {label}",
            lambda out, c=content: _write(out / "survivors", f"{survivor}.json", c),
            (survivor_json,),
            report=True,
            commands=("check", "plot-name"),
        )
    case(
        "survivor check_factor 0",
        lambda out: _edit(
            out / "summary.json", lambda s: s["task"]["planner"].update(check_factor=0)
        ),
        ("check_factor",),
        report=True,
        commands=("check",),
    )
    return cases


STORE_READERS = ("explain", "check")  # plot draws from summary.json and the survivor files


def _edit(path: Path, change: Callable[[dict[str, Any]], Any]) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def _other_database(path: Path) -> None:
    path.unlink()
    connection = sqlite3.connect(path)
    connection.execute("CREATE TABLE t (x)")
    connection.commit()
    connection.close()


def _replace_by_folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


def corpus(results_source: Path | None, seed: int = 13) -> list[Case]:
    """The whole corpus, seeded."""
    rng = random.Random(seed)
    cases = task_cases(rng) + module_cases(rng) + cli_cases()
    if results_source is not None:
        cases += results_cases(results_source, rng)
    return cases
