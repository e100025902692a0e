"""synth view's scene, without a browser: the server's GUI state for survivors and rejections."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from synth.io.results import read_records, read_summary, read_survivor

pytest.importorskip("viser", reason="synth view needs viser: pip install '.[view]'")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def viewer(small_results):
    from synth.io.view import serve

    v = serve(small_results, port=_free_port())
    yield v
    v.server.stop()


def test_view_offers_survivors_and_both_planners(viewer, small_results):
    summary = read_summary(small_results)
    order = (
        [r["name"] for r in summary["ranking"]] if summary.get("ranking") else summary["survivors"]
    )
    assert viewer.names == order
    both = next(
        n
        for n in summary["survivors"]
        if read_survivor(small_results, n).get("obstacles:rrt", {}).get("passed")
    )
    viewer.show(both)
    assert viewer._planner.options == ("proposed planner", "TS-RRT")
    viewer._planner.value = "TS-RRT"
    viewer._time.value = 1.0
    viewer._at(1.0)
    motion = viewer._current
    assert motion is not None and motion.planner == "obstacles:rrt"
    assert f"**{motion.clearance[-1]:.3f} m**" in viewer._info.content
    goal = np.asarray(summary["task"]["goal"]["position"])
    assert np.linalg.norm(motion.tcp[-1] - goal) < 1e-3


def test_view_shows_a_rejection_with_its_reason(viewer, small_results):
    record = next(r for r in read_records(small_results, passed=False) if r.stage == "static")
    viewer.show(record.name)
    assert record.reason in viewer._info.content and "in red: joint" in viewer._info.content
    assert viewer._overlays, "the joint at fault is drawn"
