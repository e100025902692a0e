"""Obstacle shapes of a task: spheres, boxes, cylinders, capsules, and the floor.

Each shape is a frozen value in the world frame (a centre [m] and URDF roll-pitch-yaw [rad];
a cylinder's and a capsule's axis is their local z, as in URDF) with two closed forms that
need nothing but numpy, vectorised over points or directions:

- ``distance(p)``: the signed distance [m] from points p (M, 3) to the solid (negative
  inside: minus the depth to the nearest face);
- ``support(n)``: ``max over the solid of n . x`` [m] for directions n (M, 3), the support
  function that a separating-axis lower bound is made of (:mod:`synth.physics.distances`).

The collision model hands the same shapes to Coal (:mod:`synth.physics.collision`); these
closed forms serve the task's own checks (a target inside an obstacle) and the independent
re-check (:mod:`synth.io.recheck`). :class:`Floor` is the half-space below a height, which
no body but the base may cross.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from synth.model.transforms import rpy_matrix, transform

ShapeName = Literal["sphere", "box", "cylinder", "capsule"]
SHAPES: tuple[str, ...] = ("sphere", "box", "cylinder", "capsule")

Vector = tuple[float, float, float]


class _Solid:
    """Shared by the shapes: the pose, and the world-frame closed forms from the local ones
    (``local_distance(p)``, ``local_support(n)``: points and directions in the shape's own
    frame, origin at its centre)."""

    center: Vector
    rpy: Vector

    @property
    def rotation(self) -> np.ndarray:
        """R_world_shape (3, 3)."""
        return rpy_matrix(self.rpy)

    @property
    def pose(self) -> np.ndarray:
        """T_world_shape (4, 4)."""
        return transform(self.center, self.rpy)

    def distance(self, p: npt.ArrayLike) -> np.ndarray:
        """Signed distance [m] from points p (M, 3), world frame, to the solid (M,)."""
        local = (np.atleast_2d(np.asarray(p, dtype=float)) - self.center) @ self.rotation
        return self.local_distance(local)

    def support(self, n: npt.ArrayLike) -> np.ndarray:
        """max over the solid of n . x [m] for directions n (M, 3), world frame (M,)."""
        n = np.atleast_2d(np.asarray(n, dtype=float))
        return n @ np.asarray(self.center) + self.local_support(n @ self.rotation)

    def local_distance(self, p: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def local_support(self, n: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class Sphere(_Solid):
    """A ball: centre [m], radius [m], world frame."""

    center: Vector
    radius: float
    name: str = ""
    shape: ShapeName = field(default="sphere", init=False)
    rpy: Vector = field(default=(0.0, 0.0, 0.0), init=False, repr=False, compare=False)

    def local_distance(self, p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(p, axis=1) - self.radius

    def local_support(self, n: np.ndarray) -> np.ndarray:
        return self.radius * np.linalg.norm(n, axis=1)

    @property
    def bounding_radius(self) -> float:
        """The largest distance from the centre to a point of the solid [m]."""
        return self.radius

    def describe(self) -> str:
        return f"sphere centre {list(self.center)} radius {self.radius:g} m"


@dataclass(frozen=True)
class Box(_Solid):
    """A box: centre [m], full edge lengths ``size`` [m] along its own axes, rpy [rad]."""

    center: Vector
    size: Vector
    rpy: Vector = (0.0, 0.0, 0.0)
    name: str = ""
    shape: ShapeName = field(default="box", init=False)

    def local_distance(self, p: np.ndarray) -> np.ndarray:
        e = np.abs(p) - 0.5 * np.asarray(self.size)
        outside = np.linalg.norm(np.maximum(e, 0.0), axis=1)
        return np.where(np.all(e <= 0.0, axis=1), e.max(axis=1), outside)

    def local_support(self, n: np.ndarray) -> np.ndarray:
        return np.abs(n) @ (0.5 * np.asarray(self.size))

    @property
    def bounding_radius(self) -> float:
        return 0.5 * math.sqrt(sum(s * s for s in self.size))

    def describe(self) -> str:
        return f"box centre {list(self.center)} size {list(self.size)} m rpy {list(self.rpy)}"


@dataclass(frozen=True)
class Cylinder(_Solid):
    """A solid cylinder: centre [m], radius [m], length [m] along its local z, rpy [rad]."""

    center: Vector
    radius: float
    length: float
    rpy: Vector = (0.0, 0.0, 0.0)
    name: str = ""
    shape: ShapeName = field(default="cylinder", init=False)

    def local_distance(self, p: np.ndarray) -> np.ndarray:
        e_r = np.hypot(p[:, 0], p[:, 1]) - self.radius
        e_z = np.abs(p[:, 2]) - self.length / 2
        outside = np.hypot(np.maximum(e_r, 0.0), np.maximum(e_z, 0.0))
        return np.where((e_r <= 0.0) & (e_z <= 0.0), np.maximum(e_r, e_z), outside)

    def local_support(self, n: np.ndarray) -> np.ndarray:
        return self.radius * np.hypot(n[:, 0], n[:, 1]) + self.length / 2 * np.abs(n[:, 2])

    @property
    def bounding_radius(self) -> float:
        return math.hypot(self.radius, self.length / 2)

    def describe(self) -> str:
        return (
            f"cylinder centre {list(self.center)} radius {self.radius:g} m "
            f"length {self.length:g} m rpy {list(self.rpy)}"
        )


@dataclass(frozen=True)
class Capsule(_Solid):
    """A capsule: the points within ``radius`` [m] of a segment of ``length`` [m] along its
    local z through the centre (the length excludes the two half-sphere caps), rpy [rad]."""

    center: Vector
    radius: float
    length: float
    rpy: Vector = (0.0, 0.0, 0.0)
    name: str = ""
    shape: ShapeName = field(default="capsule", init=False)

    def local_distance(self, p: np.ndarray) -> np.ndarray:
        z = np.clip(p[:, 2], -self.length / 2, self.length / 2)
        return np.hypot(np.hypot(p[:, 0], p[:, 1]), p[:, 2] - z) - self.radius

    def local_support(self, n: np.ndarray) -> np.ndarray:
        return self.radius * np.linalg.norm(n, axis=1) + self.length / 2 * np.abs(n[:, 2])

    @property
    def bounding_radius(self) -> float:
        return self.radius + self.length / 2

    def describe(self) -> str:
        return (
            f"capsule centre {list(self.center)} radius {self.radius:g} m "
            f"length {self.length:g} m rpy {list(self.rpy)}"
        )


Shape = Sphere | Box | Cylinder | Capsule


@dataclass(frozen=True)
class Floor:
    """The half-space ``z <= height`` of the world frame [m]: no body but the base may enter
    it (touching from above is allowed; a signed distance <= 0 is a contact)."""

    height: float = 0.0

    def distance(self, p: npt.ArrayLike) -> np.ndarray:
        """Signed height [m] of points p (M, 3), world frame, above the floor."""
        return np.atleast_2d(np.asarray(p, dtype=float))[:, 2] - self.height

    @staticmethod
    def local_distance(p: np.ndarray) -> np.ndarray:
        """Signed height [m] above the floor of points in its frame (origin on the plane,
        z up)."""
        return p[:, 2]


def shape_from_dict(data: Mapping[str, Any]) -> Shape:
    """A shape from its JSON form (``dataclasses.asdict``; a missing ``shape`` is a sphere,
    as in results written before shapes existed)."""
    kind = data.get("shape", "sphere")
    name = data.get("name", "")
    center = tuple(float(v) for v in data["center"])
    rpy = tuple(float(v) for v in data.get("rpy", (0.0, 0.0, 0.0)))
    if kind == "sphere":
        return Sphere(center, float(data["radius"]), name)  # type: ignore[arg-type]
    if kind == "box":
        size = tuple(float(v) for v in data["size"])
        return Box(center, size, rpy, name)  # type: ignore[arg-type]
    if kind == "cylinder":
        return Cylinder(center, float(data["radius"]), float(data["length"]), rpy, name)  # type: ignore[arg-type]
    if kind == "capsule":
        return Capsule(center, float(data["radius"]), float(data["length"]), rpy, name)  # type: ignore[arg-type]
    raise ValueError(f"unknown obstacle shape {kind!r}; valid: {', '.join(SHAPES)}")
