"""The folders are layers: no import of synth's own modules runs back up (``docs/design.md``)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import synth

ROOT = Path(synth.__file__).parent
BASE = {"exceptions", "_version"}
ALLOWED = {
    "model": BASE | {"model"},
    "physics": BASE | {"model", "physics"},
    "planning": BASE | {"model", "physics", "planning"},
    "io": BASE | {"model", "physics", "io"},
    "funnel": BASE | {"model", "physics", "planning", "io", "funnel"},
}


def _layer(module: str) -> str:
    """'synth.physics.ik' -> 'physics'; 'synth.exceptions' -> 'exceptions'."""
    parts = module.split(".")
    assert parts[0] == "synth", module
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path) -> set[str]:
    """The synth modules a file imports, at the top or inside functions."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("synth"):
            assert node.level == 0, f"{path}: relative import"
            names = [f"{node.module}.{a.name}" for a in node.names]
            found.update(names if node.module == "synth" else [node.module])
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("synth"))
    return found


def _layered_files() -> list[Path]:
    return sorted(p for layer in ALLOWED for p in (ROOT / layer).rglob("*.py"))


@pytest.mark.parametrize("path", _layered_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_import_runs_back_up(path: Path) -> None:
    layer = path.relative_to(ROOT).parts[0]
    wrong = sorted(m for m in _imports(path) if _layer(m) not in ALLOWED[layer])
    assert not wrong, f"synth/{path.relative_to(ROOT)} ({layer}) imports {wrong}"


def test_every_module_sits_in_a_layer() -> None:
    """Only the faces (cli, the package) and the base (exceptions, version) stay at the top."""
    top = sorted(p.stem for p in ROOT.glob("*.py"))
    assert top == ["__init__", "_version", "cli", "exceptions"]


def test_the_check_sees_a_violation(tmp_path: Path) -> None:
    """The import scan finds an upward import, also one inside a function."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from synth.funnel.synthesis import synthesize\n")
    assert _layer(next(iter(_imports(bad)))) == "funnel"
