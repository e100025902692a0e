"""Fixtures shared by the tests."""

from __future__ import annotations

import pytest

from synth.library import ModuleLibrary
from tests.utils import paper_library


@pytest.fixture(scope="session")
def library() -> ModuleLibrary:
    return paper_library()
