"""The public API: every exported name exists; the package has no import-time side effects."""

from __future__ import annotations

import subprocess
import sys

import synth


def test_all_names_exist_and_are_sorted():
    assert synth.__all__ == sorted(synth.__all__)
    for name in synth.__all__:
        assert hasattr(synth, name), name
    assert synth.__version__.count(".") == 2


def test_exceptions_share_one_root():
    for name in (
        "ModuleError",
        "LibraryError",
        "CompositionError",
        "TaskError",
        "ModelError",
        "ResultsError",
        "MissingExtraError",
        "VerificationError",
    ):
        assert issubclass(getattr(synth, name), synth.SynthError)


def test_import_writes_nothing(tmp_path):
    code = "import synth, synth.cli, os; print(sorted(os.listdir('.')))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"
