"""The seed paper's task: N, the length test, and an independent re-check of every survivor."""

from __future__ import annotations

from dataclasses import replace

import pytest

from synth.funnel import Context, ReachStage
from synth.funnel.stage import Candidate
from synth.funnel.synthesis import synthesize
from synth.io.recheck import recheck_results
from synth.model.composition import Enumeration
from synth.model.task import Task


def test_length_test_leaves_18576(library):
    task = Task.default()
    enumeration = Enumeration(library, task.min_dof, task.max_dof)
    assert len(enumeration) == 18660
    verdicts = ReachStage().evaluate([Candidate(c) for c in enumeration], task, Context())
    assert sum(v.passed for v in verdicts) == 18576


@pytest.mark.slow
def test_paper_funnel_survivors_pass_the_recheck(library, tmp_path):
    """Up to the proposed planner (TS-RRT left to the benchmark): counts never increase and
    every survivor passes the yourdfpy re-check."""
    task = Task.default()
    task = replace(task, planner=replace(task.planner, method="proposed"))
    result = synthesize(task, library, out=tmp_path)
    counts = [s.remaining for s in result.stages]
    assert [s.name for s in result.stages] == ["reach", "kinematics", "static", "path", "obstacles"]
    assert counts[0] == 18576 and counts == sorted(counts, reverse=True)
    assert result.survivors
    reports = recheck_results(tmp_path)
    assert len(reports) == len(result.survivors)
    assert all(r.ok for r in reports), [r.describe() for r in reports if not r.ok][:3]
