"""Collision model of a composition (Sec. III-C 1-4): Coal shapes in a Pinocchio geometry model.

Bodies, in chain order: every module's own URDF collision cylinder, exactly as the
composition's URDF has it (Coal ``Cylinder``: same radius, length and pose as the
``<collision>`` element, on the same link), and, last, the paper's end effector: a sphere of
the end-effector module's radius at the TCP (the payload). The union covers every collision
shape of the exported URDF. Obstacles are the task's spheres, boxes, cylinders and capsules as
the Coal shapes of the same name and size, and its floor as a Coal ``Halfspace``. Pairs: every
body with every obstacle (but the base's bodies with the floor: the base stands on it), and
every two bodies whose modules are at least two apart in the chain (self collision;
neighbouring modules overlap at their connector, so they are not paired). Values [m]: for
a body-obstacle pair Coal's signed distance (negative: penetration depth); for a self pair a
lower bound on the distance (below).

The paper's collision types label the contacts: a body of the end-effector module (its
cylinder or the TCP sphere) is an ``end_effector`` collision, a joint module's a ``joint``
one, the base's or a link's a ``link`` one; two bodies, ``self``.

Coal's distance between a sphere and a cylinder is closed form (measured equal to the
point-to-solid-cylinder formula to 2e-15 m outside the cylinder), and so are the TCP sphere's
distances to every obstacle shape and every body's to the floor: those decisions are exact.
A cylinder against a box, a cylinder or a capsule obstacle runs GJK (in 5,000 random pairs
of each, Coal exceeded the separating-axis bound along its own witness direction by at most
0.29 mm), so those pairs carry :data:`SELF_MARGIN` as self pairs do. Between
two cylinders it runs GJK, about ten times a capsule pair's cost, and can overestimate: in
two seeded runs of about 40,000 random pairs each, Coal's distance exceeded the
separating-axis lower bound along its own witness direction by at most 0.92 mm (median
5e-7 m; ``scripts/bench_collision.py``). So
self pairs are screened with the capsules that enclose the cylinders (a lower bound, closed
form), and only those within :data:`REFINE` get the cylinders' distance less
:data:`SELF_MARGIN`.

:meth:`CollisionModel.check_path` certifies a whole path, not just its samples. Along one
cubic segment all joints move monotonically and in the same proportion, so between two
samples the shapes of a pair move relative to each other by at most
``delta = sum_j |dq_j| R_j`` (see :meth:`CollisionModel._sweep_weights`). A sample interval
is free when every pair's value at both ends is at least its ``delta / 2`` plus its margin
(:attr:`CollisionModel.margins`: SELF_MARGIN for two cylinders, so that the true distance
stays above Coal's error, and the fine re-check's lower bounds stay positive): a cheap test
on the closest pairs first, then pair by pair; intervals that fail are bisected until they
pass, or until a sample is in contact.

Along a path the values come from closed forms over all samples at once
(:meth:`CollisionModel.values_along`, :meth:`CollisionModel.clearances_along`,
:mod:`synth.physics.proximity`), with Coal for the samples those do not settle; one
configuration at a time (:meth:`CollisionModel.clearances`, :meth:`CollisionModel.distances`)
they come from Coal.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import ModuleType
from typing import Any, Literal

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from synth.model.shapes import Box, Cylinder, Floor, Shape, Sphere
from synth.physics.certify import certify_intervals
from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.path import JointPath
from synth.physics.proximity import BatchedShapes
from synth.physics.robot import Robot

ContactKind = Literal["end_effector", "joint", "link", "self"]

SELF_MARGIN = 1e-3
"""[m] Coal's GJK distance between two cylinders less this is taken as a lower bound on
their distance: more than the largest gap measured between Coal's distance and a proven
lower bound (0.92 mm in two runs of about 40,000 random pairs,
``scripts/bench_collision.py``; an empirical figure, not a proof)."""

REFINE = 0.02
"""[m] Self pairs whose enclosing capsules are closer than this get the cylinders' distance."""

SURE = 1e-7
"""[m] :meth:`CollisionModel.free_prefix` calls a configuration free when its closed-form values
all exceed this: Coal's agree with them to 3e-16 m (:mod:`synth.physics.proximity`), so its
values there are all above 0."""


_MIN_DISTANCE = operator.attrgetter("min_distance")
"""A Coal ``DistanceResult``'s distance [m]."""


@functools.cache
def _kernels() -> ModuleType:
    """:mod:`synth.physics.kernels`, imported when first needed (it compiles or loads its
    kernels), then at the cost of a call."""
    from synth.physics import kernels

    return kernels


GJK_SHAPES = frozenset({"box", "cylinder", "capsule"})
"""Obstacle shapes whose distance to a cylinder Coal computes by GJK (see the module docstring)."""


@dataclass(frozen=True)
class Obstacle:
    """An obstacle in the robot's base frame.

    Attributes:
        center: Origin of the obstacle's frame [m]: a shape's centre; for the floor, the point
            of its plane under the base.
        radius: A sphere's radius [m]; for another shape, the radius of the smallest ball about
            its centre that holds it (inf for the floor).
        name: Its name in reasons.
        solid: The task's shape (its dimensions; its world pose is not used here) or the
            floor; None: a sphere of ``radius``.
        rotation: R_base_obstacle (3, 3): the shape's axes (the floor's z is its normal).
    """

    center: np.ndarray
    radius: float
    name: str
    solid: Shape | Floor | None = None
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def kind(self) -> str:
        """``sphere``, ``box``, ``cylinder``, ``capsule`` or ``floor``."""
        if isinstance(self.solid, Floor):
            return "floor"
        return "sphere" if self.solid is None else self.solid.shape

    def distance(self, p: npt.ArrayLike) -> np.ndarray:
        """Signed distance [m] from points p (M, 3), base frame, to the obstacle (M,)."""
        local = (np.atleast_2d(np.asarray(p, dtype=float)) - self.center) @ self.rotation
        if self.solid is None:
            return np.linalg.norm(local, axis=1) - self.radius
        return self.solid.local_distance(local)

    def geometry(self) -> coal.CollisionGeometry:
        """The Coal shape, in the obstacle's frame."""
        solid = self.solid
        if isinstance(solid, Floor):
            return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)  # the solid below z = 0
        if solid is None or isinstance(solid, Sphere):
            return coal.Sphere(self.radius)
        if isinstance(solid, Box):
            return coal.Box(*solid.size)
        if isinstance(solid, Cylinder):
            return coal.Cylinder(solid.radius, solid.length)
        return coal.Capsule(solid.radius, solid.length)


def base_obstacles(
    shapes: Sequence[Shape], floor: Floor | None, T_world_base: np.ndarray
) -> list[Obstacle]:
    """A task's obstacles and floor (world frame) in the robot's base frame."""
    R, t = T_world_base[:3, :3], T_world_base[:3, 3]
    obstacles = []
    for i, solid in enumerate(shapes):
        center = R.T @ (np.asarray(solid.center, dtype=float) - t)
        rotation = R.T @ solid.rotation
        name = solid.name or f"obstacle {i + 1}"
        obstacles.append(Obstacle(center, solid.bounding_radius, name, solid, rotation))
    if floor is not None:
        under = np.array([t[0], t[1], floor.height])
        obstacles.append(Obstacle(R.T @ (under - t), math.inf, "the floor", floor, R.T))
    return obstacles


@dataclass(frozen=True)
class Body:
    """One collision body of the robot.

    Attributes:
        index: Position in :attr:`CollisionModel.bodies`.
        module: Position of its module in the composition (0 = base).
        kind: ``base``, ``joint``, ``link`` or ``end_effector`` (the module's kind).
        shape: ``cylinder`` (a module's URDF collision cylinder) or ``sphere`` (the TCP).
        radius: [m].
        length: Cylinder length [m] (0 for the sphere).
        label: Readable name, e.g. ``link 2 (L1)``, ``TCP (EE2)``.
        urdf_link: The URDF link whose ``<collision>`` this is (``tcp`` for the TCP sphere).
    """

    index: int
    module: int
    kind: str
    shape: Literal["cylinder", "sphere"]
    radius: float
    length: float
    label: str
    urdf_link: str = ""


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
        shapes, capsules, bodies = self._robot_shapes()
        self.bodies = tuple(bodies)
        n, k = len(bodies), len(self.obstacles)
        module = np.array([b.module for b in bodies])
        floors = np.array([o.kind == "floor" for o in self.obstacles], dtype=bool)
        # Row-major order (body, then obstacle; first body, then second), as setCollisionPairs
        # adds them: the base stands on the floor; neighbouring modules are not paired (the
        # bodies go in chain order, so a pair two modules apart has its first body first).
        with_obstacle = ~(floors[None, :] & (module == 0)[:, None])
        own_map = module[None, :] - module[:, None] >= 2
        pair_body, pair_obstacle = np.nonzero(with_obstacle)
        first, second = np.nonzero(own_map)
        obstacle_pairs = list(zip(pair_body.tolist(), pair_obstacle.tolist(), strict=True))
        self_pairs = list(zip(first.tolist(), second.tolist(), strict=True))
        self.pairs: list[tuple[int, int]] = obstacle_pairs + [(a, -1 - b) for a, b in self_pairs]
        cylinders = np.array([b.shape == "cylinder" for b in bodies], dtype=bool)
        self._self_margin = np.where(cylinders[first] & cylinders[second], SELF_MARGIN, 0.0)
        gjk = np.array([o.kind in GJK_SHAPES for o in self.obstacles], dtype=bool)
        self._obstacle_margin = np.where(
            cylinders[pair_body] & gjk[pair_obstacle], SELF_MARGIN, 0.0
        )
        self.margins = np.concatenate([self._obstacle_margin, self._self_margin])
        """Per pair of :attr:`pairs` [m]: what a certified interval keeps beyond its sweep,
        so that the true distance between samples stays above Coal's GJK error."""

        world = pin.GeometryModel()
        for shape in shapes:
            world.addGeometryObject(shape)
        for j, obstacle in enumerate(self.obstacles):
            world.addGeometryObject(
                pin.GeometryObject(
                    f"obstacle{j}",
                    0,
                    0,
                    pin.SE3(obstacle.rotation, np.asarray(obstacle.center, dtype=float)),
                    obstacle.geometry(),
                )
            )
        world_map = np.zeros((n + k, n + k), dtype=bool)
        world_map[pair_body, n + pair_obstacle] = True
        world.setCollisionPairs(world_map)
        own = pin.GeometryModel()
        for capsule in capsules:
            own.addGeometryObject(capsule)
        own.setCollisionPairs(own_map)
        self._world, self._world_data = world, pin.GeometryData(world)
        self._own, self._own_data = own, pin.GeometryData(own)
        # The results' Python objects, taken once: they refer to the data's own results
        # (updated in place by every computeDistances), and indexing distanceResults anew
        # costs about 2 us a read against 0.3 us.
        self._world_results = list(self._world_data.distanceResults)
        self._own_results = list(self._own_data.distanceResults)
        self._shapes, self._self_pairs = shapes, self_pairs
        self._self_values: np.ndarray | None = None  # refined self values at the last q
        self._heads: dict[int, _Head] = {}  # head_values' models, by joint count
        self._last_along: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self.n_obstacle_pairs = len(obstacle_pairs)
        carrier = np.array([g.parentJoint for g in shapes])
        moved = np.concatenate([pair_body, second])  # a pair's body that moves
        acted = np.concatenate([np.zeros(len(pair_body), dtype=int), carrier[first]])
        self.weights = self._sweep_weights(carrier, moved, acted)
        self.closed_form = all(o.kind == "sphere" for o in self.obstacles)
        """Sphere obstacles only: values along paths from the batched closed forms
        (:mod:`synth.physics.proximity`), else from Coal at each configuration."""

    @cached_property
    def _exact(self) -> pin.GeometryModel:
        """The self pairs on the cylinders themselves (built when first refined)."""
        exact = pin.GeometryModel()
        for shape in self._shapes:
            exact.addGeometryObject(shape)
        for a, b in self._self_pairs:
            exact.addCollisionPair(pin.CollisionPair(a, b))
        return exact

    @cached_property
    def _exact_data(self) -> pin.GeometryData:
        return pin.GeometryData(self._exact)

    @cached_property
    def _exact_results(self) -> list[coal.DistanceResult]:
        return list(self._exact_data.distanceResults)

    @cached_property
    def _batched(self) -> tuple[ChainBatch, BatchedShapes]:
        """The chain and the shapes for :meth:`values_along`: each body's pose in the child
        frame of its carrier joint (rigid, so taken once, at the configuration nearest 0)."""
        robot = self.robot
        assert robot.composition is not None
        chain = ChainBatch.stack([ChainSpec.from_composition(robot.composition)])
        q = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
        pin.forwardKinematics(robot.model, robot.data, q)
        rotations, origins = chain.frames(q[:, None])
        n = len(self.bodies)
        joints = [g.parentJoint for g in self._shapes]
        carrier = np.array(joints) - 1
        R_local, p_local = np.empty((n, 3, 3)), np.empty((n, 3))
        oMi, base_R, base_p = robot.data.oMi, np.eye(3), np.zeros(3)
        for b, (g, joint) in enumerate(zip(self._shapes, joints, strict=True)):
            pose = (oMi[joint] * g.placement).homogeneous
            R_c, p_c = base_R, base_p
            if joint > 0:
                R_c, p_c = rotations[joint - 1, :, :, 0], origins[joint - 1, :, 0]
            R_local[b] = R_c.T @ pose[:3, :3]
            p_local[b] = R_c.T @ (pose[:3, 3] - p_c)
        shapes = BatchedShapes(
            carrier,
            R_local,
            p_local,
            np.array([b.length / 2.0 for b in self.bodies]),
            np.array([b.radius for b in self.bodies]),
            np.array([b.shape == "sphere" for b in self.bodies]),
            np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, 3),
            np.array([o.radius for o in self.obstacles], dtype=float),
            np.array(self._self_pairs, dtype=int).reshape(-1, 2),
            REFINE,
        )
        return chain, shapes

    def values_along(self, Q: np.ndarray, floor: float | None = None) -> np.ndarray:
        """:meth:`distances` at every configuration of Q (m, nq), shape (m, n_pairs).

        Closed forms over all configurations at once (:mod:`synth.physics.proximity`); the
        configurations those do not settle (a self pair to refine, an obstacle's centre
        inside a cylinder) are evaluated with Coal, one by one, as :meth:`distances` does.
        With a ``floor`` [m], self values that cannot be at most it (nor at most
        :data:`REFINE`) may be lower bounds above it instead
        (:meth:`~synth.physics.proximity.BatchedShapes.values`).
        """
        Q = np.asarray(Q, dtype=float).reshape(-1, self.robot.nq)
        if not len(Q):
            return np.zeros((0, len(self.pairs)))
        if not self.closed_form:
            return np.array([self._distances_at(q) for q in Q]).reshape(len(Q), len(self.pairs))
        chain, shapes = self._batched
        values, coal_needed = shapes.values(*chain.frames(Q.T), floor=floor)
        for k in np.flatnonzero(coal_needed):
            values[k] = self._distances_at(Q[k])
        return values

    def free_prefix(self, Q: np.ndarray) -> int:
        """How many configurations of Q (m, nq) float64, from the first, are free with room to
        spare: every body-obstacle value and every self pair's capsule value above
        :data:`SURE` [m] in closed form (:func:`synth.physics.kernels.free_prefix`), so that
        :meth:`clearances` there gives both values above 0 (a self value is at least its
        capsules' distance). 0 where the closed forms do not apply (obstacles other than
        spheres). The configurations it stops at are for :meth:`sure_contact` and then
        :meth:`clearances` to decide: a quicker "free" for the sampling planners' states and
        edge screens, without Coal."""
        arguments = self.closed_forms
        return 0 if arguments is None else int(_kernels().free_prefix(Q, *arguments))

    def sure_contact(self, q: np.ndarray) -> tuple[int, float] | None:
        """(pair, value [m]) of :meth:`clearances`' closest pair at q (nq,) float64 when the
        closed forms settle it without Coal (:func:`synth.physics.kernels.sure_contact`): a
        body-obstacle pair more than :data:`SURE` inside, closer by more than SURE than every
        other pair (self pairs by their capsules, a lower bound on their values); there
        :meth:`clearances` finds that pair closest and in contact, and its value within 3e-16
        m of this one. None where they do not settle it (or do not apply): Coal decides."""
        arguments = self.closed_forms
        if arguments is None:
            return None
        pair, value = _kernels().sure_contact(q, *arguments)
        return None if pair < 0 else (int(pair), float(value))

    def blend_free(
        self,
        a: np.ndarray,
        b: np.ndarray,
        rest: np.ndarray,
        s: np.ndarray,
        start: int,
        Q: np.ndarray,
    ) -> tuple[int, tuple[int, float] | None]:
        """:meth:`free_prefix` and :meth:`sure_contact` of the configurations ``a * rest + b *
        s`` (a, b (nq,); rest, s (m, 1) float64: a cubic segment's blends) from row ``start``
        on, each row written into Q (m, nq) as numpy's ``a * rest + b * s`` gives it, up to
        the one it stops at (:func:`synth.physics.kernels.blend_free`): (k, the row's
        contact when the closed forms settle it, else None); k = m when every row from
        ``start`` is free. Without the closed forms: (start, None), row ``start`` written."""
        arguments = self.closed_forms
        if arguments is None:
            Q[start] = a * rest[start] + b * s[start]
            return start, None
        k, pair, value = _kernels().blend_free(a, b, rest, s, start, Q, *arguments)
        return int(k), None if pair < 0 else (int(pair), float(value))

    @cached_property
    def closed_forms(self) -> tuple[Any, ...] | None:
        """The arguments after the configurations of :func:`synth.physics.kernels.free_prefix`
        (and of the kernels that share them: ``sure_contact``, ``blend_free``, ``state``):
        this model's chain (revolute, sliding, R, p), its shapes and :data:`SURE`; None
        without the closed forms."""
        if not self.closed_form:
            return None
        chain, shapes = self._batched
        return (*chain.first, *shapes._shapes(), shapes.self_pairs, SURE)

    def head_values(self, Q: np.ndarray, joints: int) -> tuple[np.ndarray, np.ndarray]:
        """The values of the body-obstacle pairs whose bodies the first ``joints`` joints
        alone carry (the base's included), at configurations Q (m, joints) of those joints:
        (values (m, E) [m], as :meth:`distances` gives them, the pairs' indices in
        :attr:`pairs` (E,)). Closed forms where :meth:`values_along` has them, else Coal on
        those pairs alone (the other joints at 0: they do not move those bodies)."""
        Q = np.asarray(Q, dtype=float).reshape(-1, joints)
        head = self._heads.get(joints)
        if head is None:
            head = self._heads[joints] = _Head.of(self, joints)
        if head.shapes is None or head.chain is None:
            return head.coal(self.robot, Q), head.pairs
        values, coal_needed = head.shapes.obstacle_values(*head.chain.frames(Q.T))
        if coal_needed.any():
            values[coal_needed] = head.coal(self.robot, Q[coal_needed])
        return values, head.pairs

    def _robot_shapes(
        self,
    ) -> tuple[list[pin.GeometryObject], list[pin.GeometryObject], list[Body]]:
        """The modules' URDF collision cylinders, then the TCP sphere, as geometry objects
        (placed in their carrier joint's frame, as ``pin.buildGeomFromUrdfString`` does);
        the same with each cylinder replaced by the capsule that encloses it (same axis, pose
        and radius: the self pairs' screen); the bodies. Coal shapes of the same dimensions
        are shared (:func:`_coal_shape`)."""
        robot, model = self.robot, self.robot.model
        assert robot.composition is not None
        shapes: list[pin.GeometryObject] = []
        capsules: list[pin.GeometryObject] = []
        bodies: list[Body] = []
        counters = {"joint": 0, "link": 0}
        for shape in robot.bodies:
            spec = robot.composition.modules[shape.module]
            if shape.kind in counters:
                counters[shape.kind] += 1
                label = f"{shape.kind} {counters[shape.kind]} ({spec.name})"
            else:
                label = f"{shape.kind.replace('_', ' ')} ({spec.name})"
            frame = model.frames[shape.frame_id]
            name = f"body{len(bodies)}"
            bodies.append(
                Body(
                    len(bodies),
                    shape.module,
                    shape.kind,
                    "cylinder",
                    shape.radius,
                    shape.length,
                    label,
                    frame.name,
                )
            )
            parent, placement = frame.parentJoint, frame.placement * pin.SE3(shape.T_frame_cylinder)
            for objects, kind in ((shapes, "cylinder"), (capsules, "capsule")):
                geometry = _coal_shape(kind, shape.radius, shape.length)
                objects.append(
                    pin.GeometryObject(name, parent, shape.frame_id, placement, geometry)
                )
        end = robot.bodies[-1]
        tcp = model.frames[robot.tcp_frame]
        name = robot.composition.modules[end.module].name
        bodies.append(
            Body(
                len(bodies),
                end.module,
                "end_effector",
                "sphere",
                end.radius,
                0.0,
                f"TCP ({name})",
                tcp.name,
            )
        )
        sphere = pin.GeometryObject(
            f"body{len(bodies) - 1}",
            tcp.parentJoint,
            robot.tcp_frame,
            tcp.placement,
            _coal_shape("sphere", end.radius, 0.0),
        )
        shapes.append(sphere)
        capsules.append(sphere)
        return shapes, capsules, bodies

    def _sweep_weights(
        self, carrier: np.ndarray, moved: np.ndarray, first: np.ndarray
    ) -> np.ndarray:
        """W (n_pairs, nq): a pair's shapes move relative to each other by <= W @ |dq| [m].

        ``carrier``: each body's joint (Pinocchio ids, 0 for the base); per pair of
        :attr:`pairs`, ``moved``: the body that moves (the first for an obstacle pair, the
        second for a self pair), ``first``: the first joint that moves it relative to the
        other shape (0, or the first body's carrier).

        Derivation. Along one cubic segment every joint moves monotonically, and a point p
        of a body moves with ``dp/ds = sum_j qdot_j v_j(p)``, where ``|v_j| = 1`` for a
        prismatic joint j and ``|v_j| = dist(p, axis_j) <= |p - o_j|`` for a revolute one
        (o_j: the joint's origin, on its axis). Integrating, ``|p(s1) - p(s0)| <=
        sum_j |dq_j| R_j`` with ``R_j >= |p - o_j|`` for every configuration and every point
        of the body. Walking the chain from joint j to the body's carrier joint c,
        ``|p - o_j| <= sum_{k=j}^{c-1} |o_{k+1} - o_k| + |p - o_c|``: each hop is the norm
        of the next joint's placement (plus the largest |q_k| when joint k is prismatic, which
        translates its child), and ``|p - o_c|`` is at most the farthest point of the shape
        from o_c in c's frame (for a cylinder of centre m, axis a, half-length h, radius r:
        ``sqrt((|v.a| + h)^2 + (|v - (v.a) a| + r)^2)`` with v = m - o_c; for a sphere
        ``|m| + r``), plus the largest |q_c| when c is prismatic.

        For a body-obstacle pair every joint up to the body's carrier counts; for a self
        pair only the joints between the two carriers (the joints before move both bodies
        rigidly, which leaves their distance unchanged), with the bound taken for the body
        further out, whose points move relative to the nearer body's frame. Distances are
        1-Lipschitz in the shapes' points, so a pair's distance changes by at most this.
        """
        model, robot = self.robot.model, self.robot
        nq = robot.nq
        if any(parent != i - 1 for i, parent in enumerate(model.parents) if i > 0):
            raise ValueError("the sweep bound assumes a serial chain")
        travel = np.where(
            robot.prismatic, np.maximum(np.abs(robot.lower), np.abs(robot.upper)), 0.0
        )
        # hop[k]: |o_{k+1} - o_k| over joint k's range (q indices), k = 0 .. nq - 2.
        placements = model.jointPlacements
        hop = np.array([_norm(placements[k + 2].translation) + travel[k] for k in range(nq - 1)])
        reach_out = np.concatenate([np.cumsum(hop[::-1])[::-1], [0.0]])  # sum_{k>=j} hop[k]
        shapes = self._shapes  # the bodies' geometry objects (reading the model's copies is slow)
        reach = [0.0, *travel.tolist()]  # the largest |q| of each carrier joint (pin ids)
        extent = np.array(
            [
                _farthest(g, b) + reach[c]
                for g, b, c in zip(shapes, self.bodies, carrier.tolist(), strict=True)
            ]
        )
        # R[b, j] for q index j <= carrier[b] - 1: from joint j's origin to any point of b.
        last = np.maximum(carrier - 1, 0)
        R = reach_out[None, :nq] - reach_out[last][:, None] + extent[:, None]
        R = np.where(robot.prismatic[None, :], 1.0, R)
        j = np.arange(nq)[None, :]  # q indices: pin joint ids less 1
        acting = (j >= first[:, None]) & (j < carrier[moved][:, None])
        return np.where(acting, R[moved], 0.0)

    # ---------------------------------------------------------------- distances

    def clearances(self, q: npt.ArrayLike) -> tuple[float, int, float, int]:
        """(closest body-obstacle distance [m], its pair, closest self value [m], its pair).

        Pairs index :attr:`pairs`; a distance is inf (pair -1) when there is no such pair.
        Self values are lower bounds on the distance of the two shapes (see
        :meth:`_self_distances`).
        """
        robot = self.robot
        d_world, i_world, d_own, i_own = np.inf, -1, np.inf, -1
        q = np.asarray(q, dtype=float)
        self._self_values = None
        if self.n_obstacle_pairs:
            i_world = pin.computeDistances(
                robot.model, robot.data, self._world, self._world_data, q
            )
            d_world = self._world_results[i_world].min_distance
        else:
            pin.forwardKinematics(robot.model, robot.data, q)
        if self._own_results:
            d_own, k = self._self_distances()
            i_own = self.n_obstacle_pairs + k
        return d_world, i_world, d_own, i_own

    def _self_distances(self) -> tuple[float, int]:
        """The closest self value [m] and its self pair, at the joint placements in data.

        Two cylinders' GJK distance costs about ten times a capsule's closed form, so the
        capsules enclosing the cylinders (the same axis, the radius added at both ends)
        screen first: their distance is a lower bound on the cylinders'. Pairs whose capsules
        are within :data:`REFINE` [m] get the larger of that and Coal's distance of the
        URDF's cylinders less :data:`SELF_MARGIN` (GJK can overestimate by up to the
        measured 0.92 mm); every self value is so a lower bound on the true distance.
        """
        model, data = self.robot.model, self.robot.data
        pin.updateGeometryPlacements(model, data, self._own, self._own_data)
        k = pin.computeDistances(self._own, self._own_data)
        closest = self._own_results[k].min_distance
        if closest > REFINE:
            return closest, k
        values = np.fromiter(map(_MIN_DISTANCE, self._own_results), float, len(self._own_results))
        pin.updateGeometryPlacements(model, data, self._exact, self._exact_data)
        for i in np.flatnonzero(values <= REFINE):
            exact = pin.computeDistance(self._exact, self._exact_data, int(i)).min_distance
            values[i] = max(values[i], exact - self._self_margin[i])
        self._self_values = values
        k = int(np.argmin(values))
        return float(values[k]), k

    def nearest_points(self, pair: int) -> np.ndarray:
        """The two closest points (2, 3) [m], base frame, of a pair of :attr:`pairs` at the
        configuration of the last :meth:`clearances` call (the body's first). For a self pair
        whose cylinders were not refined, those of the enclosing capsules."""
        if pair < self.n_obstacle_pairs:
            result = self._world_results[pair]
        else:
            k = pair - self.n_obstacle_pairs
            refined = self._self_values is not None and self._self_values[k] <= REFINE
            result = self._exact_results[k] if refined else self._own_results[k]
        return np.array([result.getNearestPoint1(), result.getNearestPoint2()])

    def closest_along(self, Q: np.ndarray) -> np.ndarray:
        """The smallest value over all pairs [m] at each configuration of Q (m, nq), shape
        (m,) (inf without pairs): signed distances to the obstacles, lower bounds for self
        pairs (see :meth:`clearances`)."""
        if not self.pairs:
            return np.full(len(Q), np.inf)
        return self.clearances_along(Q, overall=True)[0].min(axis=1)

    def distances(self, q: npt.ArrayLike) -> np.ndarray:
        """The value of every pair of :attr:`pairs` at q [m], shape (n_pairs,): signed distances
        for obstacle pairs, lower bounds on the distance for self pairs (see
        :meth:`_self_distances`)."""
        return self._distances_at(np.asarray(q, dtype=float))

    def clearances_along(
        self, Q: np.ndarray, *, overall: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Closest distances (m, 2) [obstacle, self] [m] and their pairs (m, 2) along Q (m, nq),
        as :meth:`clearances` gives them. With ``overall`` only the smaller of the two is
        exact (the other may be inf or larger): what :meth:`closest_along` needs.

        The last result without ``overall`` that the closed forms gave alone (no Coal call,
        whose GJK warm starts make a value depend on the calls before) is kept with its
        configurations' bytes and returned again (copies) for the same configurations:
        the obstacles stage asks for those of a survivor's direct path twice, when the
        planner certifies it and for its cost terms."""
        Q = np.asarray(Q, dtype=float).reshape(-1, self.robot.nq)
        if not len(Q):
            return np.zeros((0, 2)), np.zeros((0, 2), dtype=int)
        if not self.closed_form:  # shapes other than spheres, or the floor: Coal at each q
            values = [self.clearances(q) for q in Q]
            distances = np.array([(v[0], v[2]) for v in values]).reshape(-1, 2)
            return distances, np.array([(v[1], v[3]) for v in values], dtype=int).reshape(-1, 2)
        key = Q.tobytes()
        last = self._last_along
        if not overall and last is not None and last[0] == key:
            return last[1].copy(), last[2].copy()
        chain, shapes = self._batched
        w_value, w_pair, s_value, s_pair, coal_needed = shapes.closest(
            *chain.frames(Q.T), overall=overall
        )
        distances = np.stack([w_value, s_value], axis=1)
        own = np.where(s_pair >= 0, s_pair + self.n_obstacle_pairs, -1)
        pairs = np.stack([w_pair, own], axis=1)
        for k in np.flatnonzero(coal_needed):
            d_world, i_world, d_own, i_own = self.clearances(Q[k])
            distances[k], pairs[k] = (d_world, d_own), (i_world, i_own)
        if not overall and not coal_needed.any():
            self._last_along = (key, distances.copy(), pairs.copy())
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
        """The closest pair at q when it is in contact (value <= 0), else None."""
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
        world = list(map(_MIN_DISTANCE, self._world_results))
        if self._self_values is not None:
            return np.concatenate([world, self._self_values])
        return np.array(world + list(map(_MIN_DISTANCE, self._own_results)))

    # ---------------------------------------------------------------- paths

    def check_path(self, path: JointPath, dt: float) -> PathCheck:
        """Certify a path collision-free (see the module docstring), or find its first contact.

        Args:
            path: The joint path.
            dt: Sample step in normalised time; the via points' times are added.
        """
        times, Q = path.samples(dt)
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
        largest = float(self._obstacle_margin.max(initial=0.0))
        free = D - np.array([largest, SELF_MARGIN])  # the largest margin of each kind
        cleared = np.all(free[:span] >= worst, axis=1) & np.all(free[1 : span + 1] >= worst, axis=1)
        uncleared = np.flatnonzero(~cleared)
        samples = np.union1d(uncleared, uncleared + 1)
        # Every threshold the bisection tests is at most the largest need of these intervals
        # (its pieces move less): values above it need not be exact (values_along's floor).
        floor = float((need[uncleared] + self.margins).max(initial=0.0)) + 1e-9

        def evaluate(Q: np.ndarray) -> np.ndarray:
            return self.values_along(Q, floor)

        full = evaluate(Q[samples])
        where = np.searchsorted(samples, uncleared)
        outcome = certify_intervals(
            path,
            times[uncleared],
            times[uncleared + 1],
            full[where],
            full[where + 1],
            evaluate,
            self._holds,
            self._violates,
        )
        failed = len(uncleared) if outcome.failed < 0 else outcome.failed + 1
        count += 2 * failed + outcome.evaluations
        result = outcome.certificate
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
            return PathCheck(
                False, contact, float(times[first_hit]), Q[first_hit].copy(), lowest, count
            )
        return PathCheck(True, None, np.nan, None, lowest, count)

    def _holds(self, d0: np.ndarray, d1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        need = (np.abs(q1 - q0) @ self.weights.T) / 2.0 + self.margins
        return np.all(np.minimum(d0, d1) >= need, axis=1)

    def _violates(self, d: np.ndarray) -> np.ndarray:
        return d.min(axis=1, initial=np.inf) <= 0.0


def _norm(v: np.ndarray) -> float:
    """|v| for a vector v: ``np.linalg.norm``'s own computation for one (the square root of
    ``v.dot(v)``, both correctly rounded), bit for bit, without its checks."""
    return math.sqrt(v.dot(v))


def _farthest(shape: pin.GeometryObject, body: Body) -> float:
    """The largest distance [m] from the origin of the shape's joint frame to a point of it."""
    placement = shape.placement
    v = placement.translation
    if body.shape == "sphere":
        return _norm(v) + body.radius
    a = placement.rotation[:, 2]
    along = v @ a
    across = _norm(v - along * a)
    return float(np.hypot(abs(float(along)) + body.length / 2, across + body.radius))


@functools.cache
def _coal_shape(kind: str, radius: float, length: float) -> coal.ShapeBase:
    """A Coal ``Cylinder``, ``Capsule`` (radius, length [m]) or ``Sphere`` (radius [m]), one
    per dimensions and process: the geometry objects of every model built in it share it
    (Coal's distances do not write to their shapes but for their local bounding boxes,
    which are the same each time)."""
    if kind == "cylinder":
        return coal.Cylinder(radius, length)
    if kind == "capsule":
        return coal.Capsule(radius, length)
    return coal.Sphere(radius)


@dataclass(frozen=True, eq=False)
class _Head:
    """What :meth:`CollisionModel.head_values` needs for the bodies the first ``joints``
    joints carry: their obstacle pairs (indices into the model's pairs), a Coal geometry
    model of those pairs alone, and, with the closed forms, those joints' chain and shapes."""

    joints: int
    pairs: np.ndarray
    world: pin.GeometryModel
    data: pin.GeometryData
    results: list[coal.DistanceResult]
    chain: ChainBatch | None
    shapes: BatchedShapes | None

    @classmethod
    def of(cls, model: CollisionModel, joints: int) -> _Head:
        shapes = model._shapes
        carrier = np.array([g.parentJoint - 1 for g in shapes])
        early = np.flatnonzero(carrier < joints)
        obstacle_pairs = model.pairs[: model.n_obstacle_pairs]
        chosen = [k for k, (b, _) in enumerate(obstacle_pairs) if carrier[b] < joints]
        world = pin.GeometryModel()
        for b in early:
            world.addGeometryObject(shapes[b])
        own = {int(b): i for i, b in enumerate(early)}
        for j, obstacle in enumerate(model.obstacles):
            placement = pin.SE3(obstacle.rotation, np.asarray(obstacle.center, dtype=float))
            world.addGeometryObject(
                pin.GeometryObject(f"obstacle{j}", 0, 0, placement, obstacle.geometry())
            )
        for k in chosen:
            body, obstacle_index = obstacle_pairs[k]
            world.addCollisionPair(pin.CollisionPair(own[body], len(early) + obstacle_index))
        data = pin.GeometryData(world)
        chain, batched = None, None
        if model.closed_form:
            full, every = model._batched
            chain = ChainBatch(
                full.R[: joints + 1],
                full.p[: joints + 1],
                full.prismatic[:joints],
                full.lower[:joints],
                full.upper[:joints],
            )
            batched = replace(
                every,
                carrier=every.carrier[early],
                R_local=every.R_local[early],
                p_local=every.p_local[early],
                half=every.half[early],
                radius=every.radius[early],
                sphere=every.sphere[early],
                self_pairs=np.zeros((0, 2), dtype=int),
            )
        pairs = np.array(chosen, dtype=int)
        return cls(joints, pairs, world, data, list(data.distanceResults), chain, batched)

    def coal(self, robot: Robot, Q: np.ndarray) -> np.ndarray:
        """Coal's values of the pairs at configurations Q (m, joints), (m, E)."""
        q = np.zeros(robot.nq)
        out = np.empty((len(Q), len(self.pairs)))
        for k, head in enumerate(Q):
            q[: self.joints] = head
            pin.computeDistances(robot.model, robot.data, self.world, self.data, q)
            out[k] = [r.min_distance for r in self.results]
        return out
