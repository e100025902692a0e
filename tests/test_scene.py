"""The 3D scene of a results folder: body poses, closest pairs, paths, rankings, failures."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from synth.io.results import Record, read_records, read_summary, read_survivor
from synth.io.scene import (
    RobotScene,
    World,
    failure,
    ranked_survivors,
    stored_paths,
)
from synth.physics.path import JointPath


def test_motion_matches_pinocchio_and_coal(small_results):
    summary = read_summary(small_results)
    name = summary["survivors"][0]
    scene = RobotScene(small_results, name, summary=summary)
    document = read_survivor(small_results, name)
    motion = scene.motion(document["path"]["waypoints"], "path")
    assert np.allclose(motion.q, document["path"]["q"])
    T = np.asarray(document["T_world_base"])
    tcp = np.array([T[:3, :3] @ scene.robot.tcp_position(q) + T[:3, 3] for q in motion.q])
    assert np.allclose(motion.tcp, tcp, atol=1e-12)
    # the clearances of the closed forms equal Coal's closest pairs at every sample
    coal, pairs = scene.collisions.clearances_along(motion.q)
    assert np.allclose(motion.clearance, coal[:, 0], atol=1e-9)
    assert np.allclose(motion.self_clearance, coal[:, 1], atol=1e-9)
    assert np.all(scene.collisions.closest_along(motion.q) <= motion.clearance + 1e-12)
    assert np.array_equal(motion.pair, pairs[:, 0])  # the same body-obstacle pair as Coal's
    # the closest points lie on the two shapes' surfaces, as far apart as the clearance
    gap = np.linalg.norm(motion.closest[:, 1] - motion.closest[:, 0], axis=1)
    assert np.allclose(gap, np.abs(motion.clearance), atol=1e-9)
    assert motion.segments.shape == (len(motion.times), len(scene.bodies), 2, 3)


def test_stored_paths_of_both_planners(small_results):
    summary = read_summary(small_results)
    both = [
        n
        for n in summary["survivors"]
        if read_survivor(small_results, n).get("obstacles:rrt", {}).get("passed")
    ]
    assert both, "the fixture has survivors that TS-RRT solved too"
    paths = stored_paths(read_survivor(small_results, both[0]))
    assert list(paths) == ["obstacles", "obstacles:rrt"]
    failed = [n for n in summary["survivors"] if n not in both]
    assert list(stored_paths(read_survivor(small_results, failed[0]))) == ["obstacles"]


def test_ranking_is_used_when_present():
    summary = {"survivors": ["A", "B", "C"]}
    assert [r["name"] for r in ranked_survivors(summary)] == ["A", "B", "C"]
    assert "rank" not in ranked_survivors(summary)[0]
    ranked = {**summary, "ranking": [{"name": "C", "cost": 1.0}, {"name": "A", "cost": 2.0}]}
    rows = ranked_survivors(ranked)
    assert [(r["name"], r["rank"]) for r in rows] == [("C", 1), ("A", 2)]
    assert ranked_survivors({**summary, "ranking": {"ranked": ["B"]}})[0]["name"] == "B"


def test_world_reads_orientation_and_floor(small_results):
    summary = json.loads((small_results / "summary.json").read_text())
    world = World.of(summary)
    assert world.floor is None and [t.name for t in world.targets] == ["start", "goal"]
    assert world.targets[0].rotation is None and world.obstacles[0].name == "ball"
    summary["task"]["goal"]["rpy"] = [0.0, 0.0, np.pi / 2]
    summary["task"]["floor"] = {"height": -0.1}
    world = World.of(summary)
    assert world.floor is not None and world.floor.height == -0.1
    assert np.allclose(world.targets[1].rotation @ [1, 0, 0], [0, 1, 0])


def _rejected(folder, stage):
    return [r for r in read_records(folder, passed=False) if r.stage == stage]


def test_failure_of_a_start_in_collision(small_results):
    summary = read_summary(small_results)
    record = next(
        r
        for r in _rejected(small_results, "obstacles")
        if re.search(r"collides|hits ball", r.reason)
    )
    scene = RobotScene(small_results, record.name, summary=summary)
    found = failure(scene, record)
    d, _, pair = scene.closest_pairs(found.q[None])
    assert d[0] < 0 and found.obstacle == 0
    body, other = scene.collisions.pairs[int(pair[0])]
    assert found.highlight == (body,) and other == 0
    assert scene.collisions.first_contact(found.q) is not None


def test_failure_of_a_path_into_the_ball(small_results):
    """A record whose obstacle-free path ends in the ball shows the deepest contact on that
    path, with the body at fault and the ball."""
    summary = read_summary(small_results)
    name = summary["survivors"][0]
    document = read_survivor(small_results, name)
    scene = RobotScene(small_results, name, summary=summary)
    robot = scene.robot
    rng = np.random.default_rng(1)
    into = next(
        q
        for q in rng.uniform(robot.lower, robot.upper, size=(2000, robot.nq))
        if (c := scene.collisions.first_contact(q)) is not None and c.obstacle == 0
    )
    record = Record(
        document["index"],
        name,
        document["dof"],
        "obstacles",
        False,
        "obstacles: (made up for the test)",
        {"path_waypoints": [document["q_start"], into.tolist()]},
    )
    found = failure(scene, record)
    assert "deepest contact" in found.what and found.obstacle == 0
    contact = scene.collisions.first_contact(found.q)
    assert contact is not None and contact.obstacle == 0
    # No sample of the path (Coal, one configuration at a time) goes deeper.
    dt = float(summary["task"]["dt"])
    _, Q = JointPath(np.asarray(record.data["path_waypoints"])).sample(dt)
    hits = [c.clearance for q in Q if (c := scene.collisions.first_contact(q)) is not None]
    assert contact.clearance <= min(hits) + 1e-9
    assert [scene.bodies[i].label for i in found.highlight] == [contact.body]


def test_failure_of_a_static_rejection(small_results):
    summary = read_summary(small_results)
    record = _rejected(small_results, "static")[0]
    scene = RobotScene(small_results, record.name, summary=summary)
    found = failure(scene, record)
    R = scene.world.T_world_base[:3, :3]
    tau = scene.robot.static_torques(found.q, R.T @ np.asarray(summary["task"]["force"]))
    ratio = np.abs(tau) / scene.robot.effort
    assert ratio.max() > 1.0  # the least loaded solution at that end does not hold
    joint = int(np.argmax(ratio))  # the joint modules carry the first moving joints, in order
    assert scene.bodies[found.highlight[0]].label.startswith(f"joint {joint + 1} (")


@pytest.mark.parametrize("stage", ["kinematics", "reach"])
def test_failure_without_a_configuration(small_results, stage):
    records = _rejected(small_results, stage)
    if not records:
        pytest.skip(f"the fixture has no {stage} rejection")
    record = records[0]
    scene = RobotScene(small_results, record.name)
    found = failure(scene, record)
    assert scene.robot.within_limits(found.q) and found.reason == record.reason


def test_read_record_by_name(small_results):
    from synth.io.results import read_record

    first = next(read_records(small_results))
    assert read_record(small_results, first.name) == first
    assert read_record(small_results, "B-J9-EE1") is None
