"""Collision model of a composition (Sec. III-C 1-4): Coal shapes in a Pinocchio geometry model.

Bodies, in chain order: the base and every link as a capsule around its cylinder's axis,
every joint as a sphere at its cylinder's centre, the end effector as a sphere at the TCP,
all of the module's radius. Obstacles are spheres. Pairs: every body with every obstacle,
and every two bodies that are not neighbours in the chain (self collision). Distances are
Coal's signed distances (negative: penetration depth) [m].

:meth:`CollisionModel.check_path` certifies a whole path, not just its samples. Along one
cubic segment all joints move monotonically and in the same proportion, so between two
samples the shapes of a pair move relative to each other by at most
``delta = sum_j |dq_j| R_j`` over the joints j that move one relative to the other (every
joint up to the body for a body-obstacle pair, the joints between the two bodies for a self
pair), ``R_j`` bounding the distance from joint j to the moving body. A sample interval is
free when every pair's clearance at both ends is at least its ``delta / 2``: a cheap test on
the closest pairs first, then pair by pair; intervals that fail are bisected until they
pass, or until a sample is in contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from synth.certify import certify
from synth.path import JointPath, sample_times
from synth.robot import Robot

ContactKind = Literal["end_effector", "joint", "link", "self"]


@dataclass(frozen=True)
class Obstacle:
    """A sphere in the robot's base frame (centre [m], radius [m])."""

    center: np.ndarray
    radius: float
    name: str


@dataclass(frozen=True)
class Body:
    """One collision body of the robot.

    Attributes:
        index: Position in :attr:`CollisionModel.bodies`.
        module: Position of its module in the composition (0 = base).
        kind: ``base``, ``joint``, ``link`` or ``end_effector``.
        shape: ``capsule`` or ``sphere``.
        radius: [m].
        length: Capsule axis length [m] (0 for spheres).
        label: Readable name, e.g. ``link 2 (L1)``.
    """

    index: int
    module: int
    kind: str
    shape: Literal["capsule", "sphere"]
    radius: float
    length: float
    label: str


@dataclass(frozen=True)
class Contact:
    """A collision, or the closest approach, of one pair.

    Attributes:
        kind: The paper's collision type: ``end_effector``, ``joint``, ``link`` (the base
            counts as a link) or ``self``.
        body: The robot body.
        other: The obstacle's name, or the other body's label for self collisions.
        clearance: Signed distance between the two shapes [m] (negative: penetration).
        obstacle: Index of the obstacle, or None for self collisions.
    """

    kind: ContactKind
    body: str
    other: str
    clearance: float
    obstacle: int | None

    def describe(self) -> str:
        """E.g. 'end effector (EE2) hits O1 (clearance -0.031 m)'."""
        verb = "hits" if self.clearance < 0 else "touches"
        return f"{self.body} {verb} {self.other} (clearance {self.clearance:.3f} m)"


@dataclass(frozen=True)
class PathCheck:
    """The outcome of checking a path.

    Attributes:
        free: True when the path is certified collision-free.
        contact: The first contact found, or None.
        t: Normalised time of the first contact (nan when free).
        q: Joint positions at the contact, or None.
        min_clearance: Smallest signed distance at the samples of dt [m] (and at the
            contact, when there is one).
        samples: Configurations whose distances were computed.
    """

    free: bool
    contact: Contact | None
    t: float
    q: np.ndarray | None
    min_clearance: float
    samples: int


class CollisionModel:
    """Coal shapes for one robot and a set of obstacles, with Pinocchio's geometry model.

    Two geometry models share the shapes: one with the body-obstacle pairs, one with the
    self-collision pairs, so that one call per model gives the closest pair of each kind.
    ``pairs`` lists all pairs, the body-obstacle ones first.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle]):
        if robot.composition is None:
            raise ValueError("the collision model needs a robot built from a composition")
        self.robot = robot
        self.obstacles = tuple(obstacles)
        model = robot.model
        shapes: list[tuple[str, int, int, pin.SE3, coal.CollisionGeometry]] = []
        bodies: list[Body] = []
        counters = {"joint": 0, "link": 0}
        for shape in robot.bodies:
            spec = robot.composition.modules[shape.module]
            if shape.kind in counters:
                counters[shape.kind] += 1
                label = f"{shape.kind} {counters[shape.kind]} ({spec.name})"
            else:
                label = f"{shape.kind.replace('_', ' ')} ({spec.name})"
            if shape.kind == "end_effector":  # a sphere at the TCP
                frame_id = robot.tcp_frame
                placement = model.frames[frame_id].placement
                geom: coal.CollisionGeometry = coal.Sphere(shape.radius)
                kind: Literal["capsule", "sphere"] = "sphere"
                length = 0.0
            else:
                frame_id = shape.frame_id
                placement = model.frames[frame_id].placement * pin.SE3(shape.T_frame_cylinder)
                if shape.kind == "joint":  # a sphere at the cylinder's centre
                    geom, kind, length = coal.Sphere(shape.radius), "sphere", 0.0
                else:
                    geom = coal.Capsule(shape.radius, shape.length)
                    kind, length = "capsule", shape.length
            bodies.append(
                Body(
                    len(bodies),
                    shape.module,
                    shape.kind,
                    kind,
                    shape.radius,
                    length,
                    label,
                )
            )
            shapes.append(
                (
                    f"body{len(bodies) - 1}",
                    model.frames[frame_id].parentJoint,
                    frame_id,
                    placement,
                    geom,
                )
            )
        self.bodies = tuple(bodies)
        n = len(bodies)
        obstacle_pairs = [(b, j) for b in range(n) for j in range(len(self.obstacles))]
        self_pairs = [(a, b) for a in range(n) for b in range(a + 2, n)]
        self.pairs: list[tuple[int, int]] = obstacle_pairs + [(a, -1 - b) for a, b in self_pairs]

        world = pin.GeometryModel()
        for args in shapes:
            world.addGeometryObject(pin.GeometryObject(*args))
        for j, obstacle in enumerate(self.obstacles):
            world.addGeometryObject(
                pin.GeometryObject(
                    f"obstacle{j}",
                    0,
                    0,
                    pin.SE3(np.eye(3), np.asarray(obstacle.center, dtype=float)),
                    coal.Sphere(obstacle.radius),
                )
            )
        for b, j in obstacle_pairs:
            world.addCollisionPair(pin.CollisionPair(b, n + j))
        own = pin.GeometryModel()
        for args in shapes:
            own.addGeometryObject(pin.GeometryObject(*args))
        for a, b in self_pairs:
            own.addCollisionPair(pin.CollisionPair(a, b))
        every = pin.GeometryModel(world)  # the same shapes with every pair, for the closest one
        for a, b in self_pairs:
            every.addCollisionPair(pin.CollisionPair(a, b))
        self._world, self._world_data = world, pin.GeometryData(world)
        self._own, self._own_data = own, pin.GeometryData(own)
        self._every, self._every_data = every, pin.GeometryData(every)
        self.n_obstacle_pairs = len(obstacle_pairs)
        self.weights = self._sweep_weights()

    def _sweep_weights(self) -> np.ndarray:
        """W (n_pairs, nq): a pair's shapes move relative to each other by <= W @ |dq| [m].

        Joint j moves a body carried beyond it by at most |dq_j| times the distance from the
        joint to the body (revolute), bounded by the module lengths from the joint's module to
        the body's plus the body's radius, or by |dq_j| (prismatic).
        """
        robot, composition = self.robot, self.robot.composition
        assert composition is not None
        reach = np.concatenate([[0.0], np.cumsum([m.length for m in composition.modules])])
        joint_module = np.array([k for k, m in enumerate(composition.modules) if m.joint])
        carrier = np.array([robot.model.frames[b.frame_id].parentJoint for b in robot.bodies])
        carrier[-1] = robot.model.frames[robot.tcp_frame].parentJoint  # the TCP sphere
        module = np.array([b.module for b in self.bodies])
        radius = np.array([b.radius for b in self.bodies])
        # R[b, j]: the distance bound from joint j to body b (used only where j moves b).
        R = reach[module + 1][:, None] - reach[joint_module][None, :] + radius[:, None]
        R = np.where(robot.prismatic[None, :], 1.0, R)
        pairs = np.array(self.pairs, dtype=int).reshape(-1, 2)
        moved = np.where(pairs[:, 1] >= 0, pairs[:, 0], -1 - pairs[:, 1])  # the body that moves
        first = np.where(pairs[:, 1] >= 0, 0, carrier[pairs[:, 0]])  # pin joint ids: q = id - 1
        j = np.arange(robot.nq)[None, :]
        acting = (j >= first[:, None]) & (j < carrier[moved][:, None])
        return np.where(acting, R[moved], 0.0)

    # ---------------------------------------------------------------- distances

    def clearances(self, q: npt.ArrayLike) -> tuple[float, int, float, int]:
        """(closest body-obstacle distance [m], its pair, closest self distance [m], its pair).

        Pairs index :attr:`pairs`; a distance is inf (pair -1) when there is no such pair.
        """
        model, data = self.robot.model, self.robot.data
        d_world, i_world, d_own, i_own = np.inf, -1, np.inf, -1
        q = np.asarray(q, dtype=float)
        if self.n_obstacle_pairs:
            i_world = pin.computeDistances(model, data, self._world, self._world_data, q)
            d_world = self._world_data.distanceResults[i_world].min_distance
        else:
            pin.forwardKinematics(model, data, q)
        if len(self.pairs) > self.n_obstacle_pairs:
            pin.updateGeometryPlacements(model, data, self._own, self._own_data)
            k = pin.computeDistances(self._own, self._own_data)
            d_own, i_own = self._own_data.distanceResults[k].min_distance, self.n_obstacle_pairs + k
        return d_world, i_world, d_own, i_own

    def closest_along(self, Q: np.ndarray) -> np.ndarray:
        """The smallest signed distance over all pairs [m] at each configuration of Q (m, nq),
        shape (m,) (inf without pairs): one Coal call per configuration, on all pairs."""
        if not self.pairs:
            return np.full(len(Q), np.inf)
        model, data, every, every_data = (
            self.robot.model,
            self.robot.data,
            self._every,
            self._every_data,
        )
        results = every_data.distanceResults
        out = np.empty(len(Q))
        for k, q in enumerate(Q):
            out[k] = results[pin.computeDistances(model, data, every, every_data, q)].min_distance
        return out

    def distances(self, q: npt.ArrayLike) -> np.ndarray:
        """Signed distance of every pair of :attr:`pairs` at q [m], shape (n_pairs,)."""
        return self._distances_at(np.asarray(q, dtype=float))

    def clearances_along(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest distances (m, 2) [obstacle, self] [m] and their pairs (m, 2) along Q (m, nq)."""
        values = [self.clearances(q) for q in Q]
        distances = np.array([(v[0], v[2]) for v in values]).reshape(-1, 2)
        pairs = np.array([(v[1], v[3]) for v in values], dtype=int).reshape(-1, 2)
        return distances, pairs

    def contact(self, pair: int, clearance: float) -> Contact:
        """The Contact of one pair of :attr:`pairs`."""
        b, other = self.pairs[pair]
        body = self.bodies[b]
        if other < 0:
            return Contact("self", body.label, self.bodies[-1 - other].label, clearance, None)
        kind: ContactKind = "link"  # the base counts as a link
        if body.kind == "end_effector":
            kind = "end_effector"
        elif body.kind == "joint":
            kind = "joint"
        obstacle = self.obstacles[other]
        return Contact(kind, body.label, obstacle.name or f"obstacle {other + 1}", clearance, other)

    def first_contact(self, q: npt.ArrayLike) -> Contact | None:
        """The closest pair at q when it is in contact (distance <= 0), else None."""
        d_world, i_world, d_own, i_own = self.clearances(q)
        if min(d_world, d_own) > 0.0:
            return None
        return self.contact(i_world, d_world) if d_world <= d_own else self.contact(i_own, d_own)

    def sweep(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Per pair, how far its shapes can move relative to each other from q0 to q1 along one
        cubic segment [m], shape (n_pairs,)."""
        return self.weights @ np.abs(q1 - q0)

    def _distances_at(self, q: np.ndarray) -> np.ndarray:
        self.clearances(q)
        return self._read_all()

    def _read_all(self) -> np.ndarray:
        return np.array(
            [r.min_distance for r in self._world_data.distanceResults]
            + [r.min_distance for r in self._own_data.distanceResults]
        )

    # ---------------------------------------------------------------- paths

    def check_path(self, path: JointPath, dt: float) -> PathCheck:
        """Certify a path collision-free (see the module docstring), or find its first contact.

        Args:
            path: The joint path.
            dt: Sample step in normalised time; the via points' times are added.
        """
        times = np.union1d(sample_times(dt), path.breaks)
        Q = path.at(times)
        D, pairs = self.clearances_along(Q)
        count = len(times)
        lowest = float(D.min())
        in_contact = np.flatnonzero(D.min(axis=1) <= 0.0)
        first_hit = int(in_contact[0]) if len(in_contact) else len(times)
        split = self.n_obstacle_pairs
        span = min(first_hit, len(times) - 1)
        need = (np.abs(np.diff(Q[: span + 1], axis=0)) @ self.weights.T) / 2.0  # (span, pairs)
        worst = np.stack(
            [need[:, :split].max(axis=1, initial=0.0), need[:, split:].max(axis=1, initial=0.0)],
            axis=1,
        )
        # The closest pairs of both ends clear the largest margin: the interval is free.
        cleared = np.all(D[:span] >= worst, axis=1) & np.all(D[1 : span + 1] >= worst, axis=1)
        full: dict[int, np.ndarray] = {}  # every pair's distance at a sample, when needed
        for k in (int(i) for i in np.flatnonzero(~cleared)):
            for j in (k, k + 1):
                if j not in full:
                    full[j] = self._distances_at(Q[j])
            ends = np.vstack([full[k], full[k + 1]])
            result = certify(
                path, times[k : k + 2], ends, self._evaluate, self._holds, self._violates
            )
            count += 2 + result.evaluations
            if not result.ok:
                assert result.values is not None and result.q is not None
                d = (
                    result.values
                    if result.end_values is None
                    else np.minimum(result.values, result.end_values)
                )
                pair = int(np.argmin(d))
                lowest = min(lowest, float(d[pair]))
                return PathCheck(
                    False, self.contact(pair, float(d[pair])), result.t, result.q, lowest, count
                )
        if first_hit < len(times):
            d = D[first_hit]
            which = int(np.argmin(d))
            contact = self.contact(int(pairs[first_hit, which]), float(d[which]))
            return PathCheck(False, contact, float(times[first_hit]), Q[first_hit], lowest, count)
        return PathCheck(True, None, np.nan, None, lowest, count)

    def _evaluate(self, Q: np.ndarray) -> np.ndarray:
        return np.array([self._distances_at(q) for q in Q]).reshape(len(Q), len(self.pairs))

    def _holds(self, d0: np.ndarray, d1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        return np.all(np.minimum(d0, d1) >= (np.abs(q1 - q0) @ self.weights.T) / 2.0, axis=1)

    @staticmethod
    def _violates(d: np.ndarray) -> np.ndarray:
        return d.min(axis=1, initial=np.inf) <= 0.0
