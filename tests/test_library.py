"""Libraries: the shipped one loads; folders of modules load; library-level errors are clear."""

from __future__ import annotations

import shutil

import pytest

from synth.exceptions import LibraryError, ModuleError
from synth.model.library import load_library
from tests.utils import PAPER, small_library


def test_shipped_library_loads_in_kind_order(library):
    assert library.name == "paper"
    assert [m.name for m in library.bases] == ["B"]
    assert [m.name for m in library.joints] == ["J1", "J2"]
    assert [m.name for m in library.links] == ["L1", "L2", "L3"]
    assert [m.name for m in library.end_effectors] == ["EE1", "EE2"]


def test_user_folder_loads(tmp_path):
    lib = small_library(tmp_path / "mine", ("B", "J1", "L2", "EE1"))
    assert lib.name == "mine"
    assert list(lib.modules) == ["B", "J1", "L2", "EE1"]


def test_missing_folder(tmp_path):
    with pytest.raises(LibraryError, match="not a folder"):
        load_library(tmp_path / "nowhere")


def test_empty_folder(tmp_path):
    with pytest.raises(LibraryError, match="holds no module files"):
        load_library(tmp_path)


def test_missing_kind(tmp_path):
    with pytest.raises(LibraryError, match="no end_effector module"):
        small_library(tmp_path, ("B", "J1", "L1"))


def test_duplicate_module_names(tmp_path):
    small_library(tmp_path, ("B", "J1", "L1", "EE1"))
    shutil.copy(PAPER / "J1.xml", tmp_path / "J1_copy.xml")
    with pytest.raises(LibraryError, match=r"'J1' is already defined by"):
        load_library(tmp_path)


def test_bad_module_file_in_folder(tmp_path):
    small_library(tmp_path, ("B", "J1", "L1", "EE1"))
    (tmp_path / "L1.xml").write_text("<module")
    with pytest.raises(ModuleError, match=r"L1\.xml.*malformed XML"):
        load_library(tmp_path)


def test_unknown_module_lookup(library):
    with pytest.raises(LibraryError, match=r"unknown module 'J9'.*J1, J2"):
        library["J9"]


def test_module_readme_table_is_generated_from_the_library(library):
    import importlib.util
    from pathlib import Path

    from synth.io.library_table import module_table_markdown

    script = Path(__file__).resolve().parent.parent / "scripts" / "gen_module_table.py"
    spec = importlib.util.spec_from_file_location("gen_module_table", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    readme = (script.parent.parent / "modules_urdf" / "README.md").read_text()
    assert module.render(readme, module_table_markdown(library)) == readme
