"""A proof that no motion joins a segment's start to its goal: a cut in joints 1 and 2.

A body carried by joints 1 and 2 alone (the base, and every module before joint 3) is placed
by ``(q_1, q_2)`` whatever the other joints do. Where such a body penetrates an obstacle, no
configuration with those two positions is valid, and a continuous motion projects onto a
continuous curve in the box of ``(q_1, q_2)``. So when every curve inside the box from where
the chain can reach the start target to where it can reach the goal target crosses such
positions, no path exists, for any planner and any budget.

The box is cut into cells of half-widths ``d_1, d_2`` around centres ``c`` (:data:`CELLS` a
side, cells refined in four where undecided, :data:`LEVELS` times). Of each cell:

* **blocked** when some early pair (an obstacle and a body carried by joints 1 and 2) has
  ``v(c) + W_1 d_1 + W_2 d_2 + margin < 0``: ``v`` its value at the centre (the collision
  model's, with the other joints anywhere: they do not move the body), ``W`` its sweep
  weights (:meth:`~synth.physics.collision.CollisionModel._sweep_weights`: along a straight
  line in joint space the distance changes by at most ``W . |dq|``), ``margin`` the pair's
  allowance for Coal's error (:attr:`~synth.physics.collision.CollisionModel.margins`). Every
  configuration of the closed cell is then in collision;
* **clear** when every early pair has ``v(c) - W_1 d_1 - W_2 d_2 - margin > 0``; neither:
  refined, and at the last level counted as passable (so the proof only gets weaker);
* **reaching** a target when the target, seen from joint 3's frame at ``c`` (the chain from
  joint 3 on holds the TCP), lies within the IK tolerance plus ``s_1 d_1 + s_2 d_2`` of the
  workspace bounds of the chain from joint 3 on (:class:`~synth.physics.workspace.
  WorkspaceBounds`, each gap 1-Lipschitz in the point): ``s_j`` bounds how fast the target
  moves in that frame as ``q_j`` moves: 1 for a prismatic joint, for a revolute one its
  distance from the joint's origin (for joint 2 at most its distance at ``c_1`` plus how far
  joint 2's origin moves over the cell). A cell that cannot reach a target holds no
  configuration at it.

The passable cells (all but the blocked ones) are drawn on the finest grid and joined when
they share a side or a corner (more than the closed cells' geometry needs: a conservative
choice); when no component holds both a cell reaching the start and one reaching the goal,
the segment is separated. Frames: positions [m] in the robot's base frame; joint positions
[rad | m].
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.collision import CollisionModel
from synth.physics.problem import Problem
from synth.physics.workspace import WorkspaceBounds

CELLS = 16
"""Cells per joint at the first level."""
LEVELS = 3
"""Refinements of undecided cells (the finest cells are 1 / (CELLS 2^LEVELS) of a range)."""


@dataclass(frozen=True)
class Separation:
    """Why no motion joins a segment's start to its goal.

    Attributes:
        start: The segment's start label (e.g. ``start``).
        goal: Its goal label.
        blockers: The early pairs that block cells, most cells first: (body, obstacle, cells).
        cells: Cells evaluated over all levels.
        reaching: Passable cells of the finest grid that reach the start and the goal.
        side: Cells per joint at the level that settled it.
    """

    start: str
    goal: str
    blockers: tuple[tuple[str, str, int], ...]
    cells: int
    reaching: tuple[int, int]
    side: int

    def describe(self) -> str:
        """The reason, e.g. 'no motion joins the start to the goal: ...'."""
        what = ", ".join(f"{body} hits {obstacle}" for body, obstacle, _ in self.blockers[:2])
        bound = (
            f"a bound over {self.cells} cells of joints 1 and 2's ranges, the finest "
            f"1/{self.side} of each"
        )
        start, goal = _the(self.start), _the(self.goal)
        for label, count in zip((start, goal), self.reaching, strict=True):
            if count == 0:
                return (
                    f"no configuration at {label} is free: wherever joints 1 and 2 let the "
                    f"chain reach it, {what}, whatever the other joints do ({bound})"
                )
        return (
            f"no motion joins {start} to {goal}: every way of joints 1 and 2 "
            f"from where the chain reaches one to where it reaches the other crosses "
            f"positions where {what}, whatever the other joints do ({bound})"
        )

    def to_json(self) -> dict[str, object]:
        return {
            "blockers": [list(b) for b in self.blockers],
            "cells": self.cells,
            "reaching": list(self.reaching),
            "side": self.side,
        }


def _the(label: str) -> str:
    """'the start', but 'goal 2 (place)'."""
    return f"the {label}" if label.isalpha() else label


@dataclass(frozen=True)
class _Cells:
    """Cells of one level: centres (2, K), half-widths (2,), integer positions (2, K) on the
    level's grid of ``side`` cells a joint."""

    centres: np.ndarray
    half: np.ndarray
    index: np.ndarray
    side: int

    @classmethod
    def first(cls, lower: np.ndarray, upper: np.ndarray) -> _Cells:
        """The first level's CELLS x CELLS cells of the box [lower, upper] (2,)."""
        half = (upper - lower) / (2.0 * CELLS)
        grid = np.arange(CELLS)
        index = np.stack([a.ravel() for a in np.meshgrid(grid, grid, indexing="ij")])
        return cls(lower[:, None] + (2.0 * index + 1.0) * half[:, None], half, index, CELLS)

    @property
    def size(self) -> int:
        return int(self.centres.shape[1])

    def split(self, keep: np.ndarray) -> _Cells:
        """The kept cells, each split in four: the first quarter of every kept cell, then the
        second, ... (offsets (0, 0), (0, 1), (1, 0), (1, 1) of :data:`_OFFSETS`)."""
        quarter = self.half / 2.0
        kept, index = self.centres[:, keep], self.index[:, keep]
        steps = (quarter[:, None] * (2.0 * _OFFSETS - 1.0))[:, :, None]  # (2, 4, 1)
        centres = (kept[:, None, :] + steps).reshape(2, -1)
        index = (2 * index[:, None, :] + _OFFSETS.astype(int)[:, :, None]).reshape(2, -1)
        return _Cells(centres, quarter, index, 2 * self.side)


_OFFSETS = np.array([[0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 0.0, 1.0]])
"""A cell's four quarters: (2, 4) offsets of joints 1 and 2, 0 for the lower half."""


def _joined(passable: np.ndarray, reach: np.ndarray) -> bool:
    """Whether a component of passable cells (sides and corners) holds a cell that reaches
    each target: passable (side, side), reach (2, side, side) on the finest grid."""
    from scipy import ndimage  # 0.6 s to import: when first needed (the stage's ``imports``)

    labels, _ = ndimage.label(passable, structure=np.ones((3, 3), dtype=int))
    return bool(np.intersect1d(labels[reach[0] & passable], labels[reach[1] & passable]).size)


def classify(
    model: CollisionModel, centres: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cells of joints 1 and 2 (centres (2, K), half-widths (2,)) against the early pairs
    (module docstring): (hit (K, E): the pair collides wherever the other joints are, for
    every configuration of the closed cell; clear (K,): no early pair can collide in the cell;
    the early pairs' indices in the model's pairs (E,))."""
    values, early = model.head_values(centres.T, 2)
    slack = model.weights[early, :2] @ half + model.margins[early]  # (E,)
    return values + slack[None] < 0.0, (values - slack[None] > 0.0).all(axis=1), early


def separation(problem: Problem, segment: int = 0) -> Separation | None:
    """The proof that no path joins segment ``segment``'s start target to its goal target
    (module docstring), or None when the cut in joints 1 and 2 does not show it. Level by
    level it stops as soon as the cells decided so far settle it: the clear cells alone join
    the targets (no proof), or even the undecided ones counted as passable do not (a proof)."""
    robot = problem.robot
    if robot.composition is None or robot.nq < 3:
        return None
    model = problem.collisions
    chain = ChainSpec.from_composition(robot.composition)
    ends = (problem.goals[segment], problem.goals[segment + 1])
    side = CELLS * 2**LEVELS
    targets = [(goal.target.position, goal.settings.tolerance) for goal in ends]
    reach = _reach_grid(chain, targets, side)
    settled = np.zeros((side, side), dtype=bool)  # the clear cells so far
    counts: Counter[int] = Counter()
    cells = _Cells.first(chain.lower[:2], chain.upper[:2])
    evaluated = 0
    for level in range(LEVELS + 1):
        hit, clear, early = classify(model, cells.centres, cells.half)
        if not early.size:
            return None
        evaluated += cells.size
        blocked = hit.any(axis=1)
        counts.update(early[np.argmax(hit[blocked], axis=1)].tolist())
        scale = side // cells.side
        _paint(settled, cells.index[:, clear], scale)
        if _joined(settled, reach):
            return None
        undecided = ~blocked & ~clear
        bound = settled.copy()
        _paint(bound, cells.index[:, undecided], scale)
        if not _joined(bound, reach):
            reaching = (int((reach[0] & bound).sum()), int((reach[1] & bound).sum()))
            blockers = _blockers(model, counts)
            labels = (ends[0].label, ends[1].label)
            return Separation(*labels, blockers, evaluated, reaching, cells.side)
        if level < LEVELS:
            cells = cells.split(undecided)
    return None


def _blockers(model: CollisionModel, counts: Counter[int]) -> tuple[tuple[str, str, int], ...]:
    """(body, obstacle, blocked cells) of the pairs that blocked cells, most cells first."""
    return tuple(
        (model.bodies[model.pairs[p][0]].label, model.obstacles[model.pairs[p][1]].name, n)
        for p, n in counts.most_common()
    )


def _reach_grid(chain: ChainSpec, targets: list[tuple[np.ndarray, float]], side: int) -> np.ndarray:
    """(2, side, side): the cells of the finest grid that may reach each target (point [m],
    base frame, and tolerance [m]) (:func:`reaches`). Level by
    level from CELLS a side, only cells that may reach either target are refined (a cell
    that cannot holds no sub-cell that can)."""
    test = Reach(chain)
    grid = np.zeros((2, side, side), dtype=bool)
    cells = _Cells.first(chain.lower[:2], chain.upper[:2])
    while True:
        found = test(targets, cells.centres, cells.half)
        if cells.side == side:
            for k in range(2):
                grid[k, cells.index[0, found[k]], cells.index[1, found[k]]] = True
            return grid
        cells = cells.split(np.asarray(found.any(axis=0)))


class Reach:
    """The reaching test of the module docstring for one chain of at least 3 joints."""

    def __init__(self, chain: ChainSpec):
        batch = ChainBatch.stack([chain])
        rest = ChainBatch(
            batch.R[2:], batch.p[2:], batch.prismatic[2:], batch.lower[2:], batch.upper[2:]
        )
        self.bounds = WorkspaceBounds.of(rest)  # of the chain from joint 3 on
        self.head = ChainBatch(  # the first two joints, up to joint 3's frame
            batch.R[:3], batch.p[:3], batch.prismatic[:2], batch.lower[:2], batch.upper[:2]
        )
        self.sliding = np.ascontiguousarray(chain.prismatic[:2], dtype=bool)
        bounds = self.bounds
        self._bounds = tuple(
            np.ascontiguousarray(b[..., 0], dtype=float)
            for b in (bounds.rho, bounds.z, bounds.r, bounds.box)
        )

    def __call__(
        self, targets: list[tuple[np.ndarray, float]], centres: np.ndarray, half: np.ndarray
    ) -> np.ndarray:
        """Per target (point [m], base frame; tolerance [m]) and cell of joints 1 and 2
        (centres (2, K), half-widths (2,)), whether a configuration in the cell may hold the
        TCP within the tolerance of the point, (targets, K): with ``s_1 = dist(target, axis
        1)`` (1 for a prismatic joint), ``s_2 = |target - joint 2's origin| + d_1 min(|joint
        2's origin - joint 1's|, s_1)`` at the centre (the distance over the cell: how far
        either moves relative to the other as q_1 moves, the origin at <= its distance from
        joint 1's, the target at <= s_1), the gap of the target (joint 3's frame) to the
        bounds of the chain after joint 2 within ``tolerance + s_1 d_1 + s_2 d_2``; one
        compiled pass over the cells (:func:`synth.physics.kernels.reach_cells`)."""
        from synth.physics import kernels

        R, p, origins, axes = self.head.pose(centres)  # joint 3's frame; joints 1 and 2
        gap, move = np.empty(centres.shape[1]), np.empty(centres.shape[1])
        out = []
        rho, z, r, box = self._bounds
        for point, tolerance in targets:
            kernels.reach_cells(
                half, R, p, origins, axes, self.sliding, point, rho, z, r, box, gap, move
            )
            out.append(gap <= tolerance + move)
        return np.array(out)


def _paint(grid: np.ndarray, index: np.ndarray, scale: int) -> None:
    """Mark the finest cells that the cells at ``index`` (2, K) of a coarser level cover."""
    step = np.arange(scale)
    rows = index[0][:, None, None] * scale + step[None, :, None]
    columns = index[1][:, None, None] * scale + step[None, None, :]
    grid[rows, columns] = True
