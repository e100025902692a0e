"""The collision model's set-up as it was built before its pieces were cached and its pairs
set at once: what ``tests/test_collision_setup.py`` compares the model with, bit for bit."""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from synth.physics.chain import ChainBatch, ChainSpec
from synth.physics.collision import GJK_SHAPES, REFINE, SELF_MARGIN, Body, Obstacle
from synth.physics.proximity import BatchedShapes
from synth.physics.robot import Robot


class ReferenceModel:
    """The pieces :class:`~synth.physics.collision.CollisionModel` builds, built one by one."""

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle]) -> None:
        if robot.composition is None:
            raise ValueError("the collision model needs a robot built from a composition")
        self.robot = robot
        self.obstacles = tuple(obstacles)
        shapes, bodies = self._robot_shapes()
        self.bodies = tuple(bodies)
        n = len(bodies)
        module = [b.module for b in bodies]
        floors = [o.kind == "floor" for o in self.obstacles]
        obstacle_pairs = [
            (b, j)
            for b in range(n)
            for j in range(len(self.obstacles))
            if not (floors[j] and module[b] == 0)  # the base stands on the floor
        ]
        self_pairs = [
            (a, b) for a in range(n) for b in range(a + 1, n) if module[b] - module[a] >= 2
        ]
        self.pairs: list[tuple[int, int]] = obstacle_pairs + [(a, -1 - b) for a, b in self_pairs]
        cylinders = [b.shape == "cylinder" for b in bodies]
        self._self_margin = np.array(
            [SELF_MARGIN if cylinders[a] and cylinders[b] else 0.0 for a, b in self_pairs]
        )
        gjk = [cylinders[b] and self.obstacles[j].kind in GJK_SHAPES for b, j in obstacle_pairs]
        self._obstacle_margin = np.where(gjk, SELF_MARGIN, 0.0)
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
        for b, j in obstacle_pairs:
            world.addCollisionPair(pin.CollisionPair(b, n + j))
        capsules = [_enclosing_capsule(shape) for shape in shapes]
        own = pin.GeometryModel()
        for capsule in capsules:
            own.addGeometryObject(capsule)
        for a, b in self_pairs:
            own.addCollisionPair(pin.CollisionPair(a, b))
        self._world, self._world_data = world, pin.GeometryData(world)
        self._own, self._own_data = own, pin.GeometryData(own)
        # The results' Python objects, taken once: they refer to the data's own results
        # (updated in place by every computeDistances), and indexing distanceResults anew
        # costs about 2 us a read against 0.3 us.
        self._world_results = list(self._world_data.distanceResults)
        self._own_results = list(self._own_data.distanceResults)
        self._shapes, self._self_pairs = shapes, self_pairs
        self.n_obstacle_pairs = len(obstacle_pairs)
        self.weights = self._sweep_weights()
        self.closed_form = all(o.kind == "sphere" for o in self.obstacles)
        """Sphere obstacles only: values along paths from the batched closed forms
        (:mod:`synth.physics.proximity`), else from Coal at each configuration."""

    def _robot_shapes(self) -> tuple[list[pin.GeometryObject], list[Body]]:
        """The modules' URDF collision cylinders, then the TCP sphere, as geometry objects
        (placed in their carrier joint's frame, as ``pin.buildGeomFromUrdfString`` does)."""
        robot, model = self.robot, self.robot.model
        assert robot.composition is not None
        shapes: list[pin.GeometryObject] = []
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
            shapes.append(
                pin.GeometryObject(
                    f"body{len(bodies) - 1}",
                    frame.parentJoint,
                    shape.frame_id,
                    frame.placement * pin.SE3(shape.T_frame_cylinder),
                    coal.Cylinder(shape.radius, shape.length),
                )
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
        shapes.append(
            pin.GeometryObject(
                f"body{len(bodies) - 1}",
                tcp.parentJoint,
                robot.tcp_frame,
                tcp.placement,
                coal.Sphere(end.radius),
            )
        )
        return shapes, bodies

    def _sweep_weights(self) -> np.ndarray:
        """W (n_pairs, nq): a pair's shapes move relative to each other by <= W @ |dq| [m].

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
        if any(model.parents[i] != i - 1 for i in range(1, model.njoints)):
            raise ValueError("the sweep bound assumes a serial chain")
        travel = np.where(
            robot.prismatic, np.maximum(np.abs(robot.lower), np.abs(robot.upper)), 0.0
        )
        # hop[k]: |o_{k+1} - o_k| over joint k's range (q indices), k = 0 .. nq - 2.
        hop = np.array(
            [
                np.linalg.norm(model.jointPlacements[k + 2].translation) + travel[k]
                for k in range(nq - 1)
            ]
        )
        reach_out = np.concatenate([np.cumsum(hop[::-1])[::-1], [0.0]])  # sum_{k>=j} hop[k]
        shapes = self._shapes  # the bodies' geometry objects (reading the model's copies is slow)
        carrier = np.array([g.parentJoint for g in shapes])
        extent = np.array(
            [
                _farthest(g, b) + (travel[c - 1] if c > 0 else 0.0)
                for g, b, c in zip(shapes, self.bodies, carrier, strict=True)
            ]
        )
        # R[b, j] for q index j <= carrier[b] - 1: from joint j's origin to any point of b.
        last = np.maximum(carrier - 1, 0)
        R = reach_out[None, :nq] - reach_out[last][:, None] + extent[:, None]
        R = np.where(robot.prismatic[None, :], 1.0, R)
        pairs = np.array(self.pairs, dtype=int).reshape(-1, 2)
        moved = np.where(pairs[:, 1] >= 0, pairs[:, 0], -1 - pairs[:, 1])  # the body that moves
        first = np.where(pairs[:, 1] >= 0, 0, carrier[pairs[:, 0]])  # pin joint ids: q = id - 1
        j = np.arange(nq)[None, :]
        acting = (j >= first[:, None]) & (j < carrier[moved][:, None])
        return np.where(acting, R[moved], 0.0)

    def batched(self) -> tuple[ChainBatch, BatchedShapes]:
        """The chain and the shapes for :meth:`values_along`: each body's pose in the child
        frame of its carrier joint (rigid, so taken once, at the configuration nearest 0)."""
        robot = self.robot
        assert robot.composition is not None
        chain = ChainBatch.stack([ChainSpec.from_composition(robot.composition)])
        q = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
        pin.forwardKinematics(robot.model, robot.data, q)
        rotations, origins = chain.frames(q[:, None])
        n = len(self.bodies)
        carrier = np.array([g.parentJoint - 1 for g in self._shapes])
        R_local, p_local = np.empty((n, 3, 3)), np.empty((n, 3))
        for b, g in enumerate(self._shapes):
            pose = (robot.data.oMi[g.parentJoint] * g.placement).homogeneous
            R_c, p_c = np.eye(3), np.zeros(3)
            if carrier[b] >= 0:
                R_c, p_c = rotations[carrier[b], :, :, 0], origins[carrier[b], :, 0]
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


def _farthest(shape: pin.GeometryObject, body: Body) -> float:
    """The largest distance [m] from the origin of the shape's joint frame to a point of it."""
    placement = shape.placement
    if body.shape == "sphere":
        return float(np.linalg.norm(placement.translation)) + body.radius
    v = placement.translation
    a = placement.rotation[:, 2]
    along = abs(float(v @ a))
    across = float(np.linalg.norm(v - (v @ a) * a))
    return float(np.hypot(along + body.length / 2, across + body.radius))


def _enclosing_capsule(shape: pin.GeometryObject) -> pin.GeometryObject:
    """The capsule around a cylinder (same axis, pose and radius), or the shape itself."""
    geometry = shape.geometry
    if not isinstance(geometry, coal.Cylinder):
        return shape
    return pin.GeometryObject(
        shape.name,
        shape.parentJoint,
        shape.parentFrame,
        shape.placement,
        coal.Capsule(geometry.radius, 2 * geometry.halfLength),
    )
