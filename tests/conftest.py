"""Fixtures shared by the tests."""

from __future__ import annotations

import pytest

from synth.model.library import ModuleLibrary
from tests.utils import paper_library


@pytest.fixture(scope="session")
def library() -> ModuleLibrary:
    return paper_library()


@pytest.fixture(scope="session")
def ranked_run(tmp_path_factory: pytest.TempPathFactory, library: ModuleLibrary):
    """The exhaustive funnel of a small task with ten survivors (the paper's library up to
    4 DOF, 20 N, the proposed planner), with a results folder."""
    from dataclasses import replace

    from synth.funnel.synthesis import synthesize
    from tests.utils import small_task

    task = small_task(**{"force = [0.0, 0.0, -80.0]": "force = [0.0, 0.0, -20.0]"})
    task = replace(task, planner=replace(task.planner, method="proposed"))
    out = tmp_path_factory.mktemp("ranked") / "results"
    return synthesize(task, library, workers=1, out=out)


@pytest.fixture(scope="session")
def small_results(tmp_path_factory: pytest.TempPathFactory):
    """A results folder of the small task (survivors with both planners' paths, rejections at
    every stage), for the scene, report and browser tests."""
    from synth.funnel.synthesis import synthesize
    from tests.utils import small_library, small_task

    root = tmp_path_factory.mktemp("small_results")
    library = small_library(root / "lib", ("B", "J1", "J2", "L1", "L3", "EE1", "EE2"))
    task = small_task(
        **{
            "rrt_max_nodes = 150": "rrt_max_nodes = 250",
            "rrt_max_samples = 600": "rrt_max_samples = 700",
        }
    )
    synthesize(task, library, workers=2, out=root / "results")
    return root / "results"
