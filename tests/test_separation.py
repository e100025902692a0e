"""The cut in joints 1 and 2 (planning/separation.py): its pieces against independent
computations (Coal, Pinocchio's FK), and its verdicts on the paper's task."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth.funnel import Candidate, Context, KinematicsStage, PathStage, StaticStage
from synth.funnel.obstacles import ObstaclesStage
from synth.model.composition import Enumeration
from synth.model.shapes import Box
from synth.model.task import Task
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.problem import Problem
from synth.planning.separation import Reach, classify, separation

CUT = "B-J1-L3-J2-L2-J1-L1-J1-L1-EE1"
"""A paper-task rejection whose link 2 must cross O1 (the 10x reference never solved it)."""
NO_START = "B-J1-L3-J2-L2-J1-L3-J1-L1-EE1"
"""One whose every configuration at the start has link 2 in O1."""
NO_VALID_START = "B-J1-L2-J1-L1-J1-L2-J2-L3-J1-L1-EE1"
"""One whose start configurations all collide, though the cut does not show it."""
SURVIVORS = ("B-J1-L2-J2-L1-J1-L3-J1-L1-EE2", "B-J1-L1-J1-L3-J2-L2-J1-L1-EE2")


def _problem(library, name: str, task: Task | None = None) -> Problem:
    composition = Enumeration(library).parse(name)
    return Context().problem(composition, task or Task.default())


def _in_cells(rng, problem: Problem, centres: np.ndarray, half: np.ndarray) -> np.ndarray:
    """One configuration per cell (2, K): joints 1 and 2 inside it, the others anywhere."""
    robot = problem.robot
    Q = rng.uniform(robot.lower, robot.upper, size=(centres.shape[1], robot.nq))
    Q[:, :2] = (centres + rng.uniform(-1.0, 1.0, centres.shape) * half[:, None]).T
    return Q


@pytest.mark.parametrize("boxes", [False, True])
def test_head_values_equal_coal(library, boxes):
    task = Task.default()
    if boxes:  # Coal at every configuration instead of the closed forms
        box = Box((0.6, -0.6, 0.9), (0.4, 0.4, 0.4), name="B1")
        task = replace(task, obstacles=(*task.obstacles, box))
    rng = np.random.default_rng(3)
    for name in (CUT, *SURVIVORS):
        model = _problem(library, name, task).collisions
        Q = rng.uniform(model.robot.lower, model.robot.upper, size=(40, model.robot.nq))
        values, pairs = model.head_values(Q[:, :2], 2)
        Q[:, 2:] = 0.0
        expected = np.array([model.distances(q)[pairs] for q in Q])
        # Coal's GJK starts from its last query, so a box pair's value moves by up to about
        # 1e-6 m with the order of queries (well inside the 1 mm margin of GJK pairs)
        np.testing.assert_allclose(values, expected, atol=1e-5 if boxes else 1e-12)
        carried = [model.weights[p, 2:].any() for p in range(model.n_obstacle_pairs)]
        assert sorted(pairs.tolist()) == [p for p, c in enumerate(carried) if not c]
        assert len(pairs) > 0


def test_reach_holds_every_position_the_chain_reaches(library):
    """Wherever joints 1 and 2 are, the TCP's position at any configuration (Pinocchio's FK)
    passes the test of every cell around them, with no tolerance."""
    rng = np.random.default_rng(5)
    enumeration = Enumeration(library)
    for k in rng.choice(np.arange(1, len(enumeration) + 1), size=12, replace=False):
        composition = enumeration.at(int(k))
        chain = ChainSpec.from_composition(composition)
        if chain.n < 3:
            continue
        problem = Context().problem(composition, Task.default())
        robot = problem.robot
        test = Reach(chain)
        for _ in range(20):
            q = rng.uniform(robot.lower, robot.upper)
            half = (robot.upper[:2] - robot.lower[:2]) * rng.uniform(1e-3, 0.1)
            centre = q[:2] + rng.uniform(-1.0, 1.0, 2) * half
            found = test([(robot.tcp_position(q), 0.0)], centre[:, None], half)
            assert found[0, 0], (composition.name, q)


def _reach_reference(test: Reach, point: np.ndarray, centres: np.ndarray, half: np.ndarray):
    """The numpy expressions that :func:`synth.physics.kernels.reach_cells` replaced: (gap,
    move) of one target at each cell."""
    R3, p3, origins, axes = test.head.pose(centres)
    sliding = test.sliding
    hop = np.sqrt(((origins[1] - origins[0]) ** 2).sum(axis=0))
    w = np.einsum("jik,jk->ik", R3, point[:, None] - p3)
    v = point[:, None] - origins[0]
    along = (v * axes[0]).sum(axis=0)
    s1 = 1.0 if sliding[0] else np.sqrt(np.maximum((v * v).sum(axis=0) - along**2, 0.0))
    drift = half[0] * (1.0 if sliding[0] else np.minimum(hop, s1))
    to_2 = np.sqrt(((point[:, None] - origins[1]) ** 2).sum(axis=0))
    s2 = 1.0 if sliding[1] else to_2 + drift
    move = s1 * half[0] + s2 * half[1]
    return test.bounds.gaps_in_joint_frame(w[:, :, None])[:, 0], np.broadcast_to(move, w[0].shape)


def test_reach_kernel_equals_the_numpy_expressions_bit_for_bit(library):
    """The compiled reaching test's gaps and moves are the numpy expressions' bit for bit,
    on chains with prismatic joints among their first two too (the Timor kits')."""
    from synth.physics import kernels

    rng = np.random.default_rng(11)
    enumeration = Enumeration(library)
    chains = [
        ChainSpec.from_composition(enumeration.at(int(k)))
        for k in rng.choice(np.arange(1, len(enumeration) + 1), size=40, replace=False)
    ]
    chains = [c for c in chains if c.n >= 3]
    chains.append(replace(chains[0], prismatic=np.array([True, False, *chains[0].prismatic[2:]])))
    chains.append(replace(chains[1], prismatic=np.array([False, True, *chains[1].prismatic[2:]])))
    kinds = set()
    for chain in chains:
        test = Reach(chain)
        centres = rng.uniform(chain.lower[:2], chain.upper[:2], size=(300, 2)).T
        half = (chain.upper[:2] - chain.lower[:2]) * rng.uniform(1e-3, 0.1)
        point = rng.uniform(-2.5, 2.5, 3)
        if len(kinds) < 2:  # a position the chain reaches: gaps of 0 near it
            q = rng.uniform(chain.lower, chain.upper)[:, None]
            point = ChainBatch.stack([chain]).forward(q)[0][:, 0]
            centres[:, :10] = q[:2]
        R, p, origins, axes = test.head.pose(centres)
        gap, move = np.empty(300), np.empty(300)
        kernels.reach_cells(
            half, R, p, origins, axes, test.sliding, point, *test._bounds, gap, move
        )
        expected_gap, expected_move = _reach_reference(test, point, centres, half)
        assert gap.tobytes() == expected_gap.tobytes()
        assert move.tobytes() == expected_move.tobytes()
        kinds |= {bool(g) for g in gap > 0.0}
    assert kinds == {True, False}  # targets inside some cells' bounds and outside others'


def test_blocked_cells_collide_and_clear_ones_do_not(library):
    rng = np.random.default_rng(7)
    problem = _problem(library, CUT)
    model = problem.collisions
    lower, upper = problem.robot.lower[:2], problem.robot.upper[:2]
    half = (upper - lower) / 64.0
    centres = rng.uniform(lower, upper, size=(400, 2)).T
    hit, clear, early = classify(model, centres, half)
    assert hit.any() and clear.any()  # both kinds occur, so both checks below bite
    for _ in range(5):
        Q = _in_cells(rng, problem, centres, half)
        values = np.array([model.distances(q)[early] for q in Q])
        assert (values[hit] < 0.0).all()
        assert (values[clear] > 0.0).all()


def test_the_paper_task_cut(library):
    cut = separation(_problem(library, CUT))
    assert cut is not None
    assert cut.blockers[0][1] == "O1" and "L2" in cut.blockers[0][0]
    assert all(count > 0 for count in cut.reaching)
    assert cut.describe().startswith("no motion joins the start to the goal: ")
    assert cut.side in (16, 32, 64, 128) and f"the finest 1/{cut.side} of each" in cut.describe()
    assert separation(_problem(library, NO_START)) is not None
    empty = replace(cut, reaching=(0, cut.reaching[1]))
    assert empty.describe().startswith("no configuration at the start is free: wherever")
    for name in SURVIVORS:  # a certified path exists: the cut must not claim one does not
        assert separation(_problem(library, name)) is None


def test_the_cascade_rejects_a_cut_composition_without_searching(library):
    task = Task.default()
    candidate = Candidate(Enumeration(library).parse(CUT))
    context = Context()
    for stage in (KinematicsStage(), StaticStage(), PathStage()):
        (verdict,) = stage.evaluate([candidate], task, context)
        assert verdict.passed, verdict.reason
        candidate = verdict.candidate
    (verdict,) = ObstaclesStage("cascade").evaluate([candidate], task, context)
    assert not verdict.passed
    assert "rrtconnect: no motion joins the start to the goal" in verdict.reason
    proposed, rrtconnect = verdict.candidate.data["obstacles"]["steps"]
    assert proposed["planner"] == "proposed" and not proposed["ok"]
    assert rrtconnect["separation"]["blockers"][0][1] == "O1"
    assert "starts" not in rrtconnect  # no start or goal set was searched


def test_without_the_cut_the_sets_are_searched(library):
    """``planner.cut = false`` (the recall script's reference): RRTConnect plans, from the
    searched sets, and finds no path either."""
    task = Task.default()
    task = replace(task, planner=replace(task.planner, cut=False, budget=2000))
    candidate = Candidate(Enumeration(library).parse(CUT))
    context = Context()
    for stage in (KinematicsStage(), StaticStage(), PathStage()):
        (verdict,) = stage.evaluate([candidate], task, context)
        candidate = verdict.candidate
    (verdict,) = ObstaclesStage("cascade").evaluate([candidate], task, context)
    assert not verdict.passed
    rrtconnect = verdict.candidate.data["obstacles"]["steps"][1]
    assert "separation" not in rrtconnect and rrtconnect["starts"][0] > 0
    assert "found no path within 2000 evaluations" in rrtconnect["reason"]


def test_no_goal_set_is_searched_where_no_start_is_valid(library):
    """A composition whose every start configuration has link 2 in O1, though joints 1 and 2
    do not cut the start off: the record names the start set alone, and ``synth explain``'s
    line says so."""
    from synth.io.results import _cascade_step

    task = Task.default()
    context = Context()
    candidate = Candidate(Enumeration(library).parse(NO_VALID_START))
    for stage in (KinematicsStage(), StaticStage(), PathStage()):
        (verdict,) = stage.evaluate([candidate], task, context)
        assert verdict.passed, verdict.reason
        candidate = verdict.candidate
    (verdict,) = ObstaclesStage("cascade").evaluate([candidate], task, context)
    assert not verdict.passed
    assert "rrtconnect: every start configuration fails: 0 of " in verdict.reason
    rrtconnect = verdict.candidate.data["obstacles"]["steps"][1]
    assert rrtconnect["starts"][0] > 0 and rrtconnect["starts"][1] == 0
    assert "goals" not in rrtconnect
    line = _cascade_step(2, rrtconnect)
    assert f"0 of {rrtconnect['starts'][0]} starts valid" in line and "goals" not in line
