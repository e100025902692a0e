"""Obstacle shapes: closed forms against Coal, the collision model's exact boxes and the floor,
the avoidance planner's points around a shape."""

from __future__ import annotations

import coal
import numpy as np
import pytest

from synth.model.composition import parse_composition
from synth.model.shapes import Box, Capsule, Cylinder, Floor, Sphere
from synth.model.transforms import transform
from synth.physics.collision import CollisionModel, Obstacle, base_obstacles
from synth.physics.path import JointPath
from synth.physics.robot import Robot
from synth.planning.avoidance import avoiding_points

SHAPES = [
    Sphere((0.1, 0.2, 0.3), 0.4, "s"),
    Box((0.1, -0.2, 0.5), (0.3, 0.6, 1.0), (0.3, -0.5, 1.2), "b"),
    Cylinder((0.0, 0.2, 0.1), 0.25, 0.8, (1.0, 0.2, -0.4), "c"),
    Capsule((0.3, 0.0, 0.0), 0.2, 0.6, (0.5, 0.5, 0.5), "k"),
]


def _coal(shape):
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius)
    if isinstance(shape, Box):
        return coal.Box(*shape.size)
    if isinstance(shape, Cylinder):
        return coal.Cylinder(shape.radius, shape.length)
    return coal.Capsule(shape.radius, shape.length)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.shape)
def test_distance_equals_coal_outside_and_is_negative_inside(shape):
    rng = np.random.default_rng(4)
    points = rng.normal(size=(400, 3)) * 0.8
    d = shape.distance(points)
    request, placement = (
        coal.DistanceRequest(),
        coal.Transform3s(shape.rotation, np.array(shape.center)),
    )
    for p, value in zip(points, d, strict=True):
        result = coal.DistanceResult()
        coal.distance(
            coal.Sphere(1e-12),
            coal.Transform3s(np.eye(3), p),
            _coal(shape),
            placement,
            request,
            result,
        )
        if value > 0:
            assert result.min_distance + 1e-12 == pytest.approx(value, abs=1e-9)
        else:
            assert result.min_distance <= 1e-9
    assert (d < 0).any() and (d > 0).any()  # both cases were exercised


def _witness(shape, n):
    """The point of the solid farthest along each direction n (M, 3), built per shape in
    its own frame."""
    local = n @ shape.rotation
    if isinstance(shape, Box):
        x = 0.5 * np.sign(local) * shape.size
    elif isinstance(shape, Sphere):
        x = shape.radius * local
    else:
        axial = np.zeros_like(local)
        axial[:, 2] = np.sign(local[:, 2]) * shape.length / 2
        if isinstance(shape, Capsule):
            x = axial + shape.radius * local
        else:
            radial = local * [1.0, 1.0, 0.0]
            x = axial + shape.radius * radial / np.linalg.norm(radial, axis=1)[:, None]
    return x @ shape.rotation.T + shape.center


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.shape)
def test_support_is_attained_and_bounds_the_solid(shape):
    """h(n) = n . x at a witness point x of the solid, and no point of a dense sample of the
    solid goes beyond h(n)."""
    rng = np.random.default_rng(5)
    n = rng.normal(size=(200, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    witness = _witness(shape, n)
    assert shape.distance(witness).max() <= 1e-12
    assert shape.support(n) == pytest.approx(np.sum(n * witness, axis=1), abs=1e-12)
    cloud = rng.uniform(-2, 2, size=(200_000, 3))
    cloud = cloud[shape.distance(cloud) <= 0.0]
    assert ((n @ cloud.T).max(axis=1) <= shape.support(n) + 1e-12).all()


def _vertical_chain(library):
    """B-J1-L2-J1-L2-EE1 at q = 0: bodies of radius 0.1 along the z axis up to the TCP at
    z = 2.4 (see tests/test_collision.py)."""
    return Robot.from_composition(parse_composition("B-J1-L2-J1-L2-EE1", library))


def test_the_arm_passes_beside_a_box_its_enclosing_sphere_would_hit(library):
    robot = _vertical_chain(library)
    plate = Box((0.2, 0.0, 1.0), (0.1, 1.0, 1.0), name="plate")  # faces x = 0.15 and 0.25
    exact = CollisionModel(robot, base_obstacles([plate], None, np.eye(4)))
    q = np.zeros(3)
    d_world, _, _, _ = exact.clearances(q)
    assert d_world == pytest.approx(0.15 - 0.1, abs=1e-6)  # a link's cylinder, 5 cm away
    assert exact.first_contact(q) is None
    # a turn of the first joint about the vertical axis keeps the chain on the axis
    path = JointPath.cubic(q, np.array([1.0, 0.0, 0.0]))
    assert exact.check_path(path, 0.01).free
    enclosing = Obstacle(np.array(plate.center), plate.bounding_radius, "enclosing sphere")
    rough = CollisionModel(robot, [enclosing])
    contact = rough.first_contact(q)
    assert contact is not None and contact.clearance < -0.4
    assert not rough.check_path(path, 0.01).free


def test_box_pairs_with_cylinders_keep_coals_margin(library):
    robot = _vertical_chain(library)
    model = CollisionModel(robot, base_obstacles([SHAPES[1], SHAPES[0]], None, np.eye(4)))
    for k, (b, j) in enumerate(model.pairs[: model.n_obstacle_pairs]):
        cylinder = model.bodies[b].shape == "cylinder"
        expected = 1e-3 if cylinder and model.obstacles[j].kind == "box" else 0.0
        assert model.margins[k] == expected


def test_the_floor_pairs_every_body_but_the_base(library):
    robot = _vertical_chain(library)
    T_world_base = transform((0.0, 0.0, 0.5))  # the base stands 0.5 m above the world origin
    obstacles = base_obstacles([], Floor(0.5), T_world_base)
    model = CollisionModel(robot, obstacles)
    paired = {model.bodies[b].module for b, _ in model.pairs[: model.n_obstacle_pairs]}
    assert 0 not in paired and paired == set(range(1, 6))
    q = np.zeros(3)
    d, pair, _, _ = model.clearances(q)
    assert d == pytest.approx(0.2)  # the first joint's cylinder starts at z = 0.2 of the base
    assert model.contact(pair, d).other == "the floor"
    # A floor 0.5 m higher: the base's bodies below it do not count, the first joint's
    # cylinder (z from 0.2 to 0.45 m of the base) is 0.3 m deep, the deepest paired body.
    high = CollisionModel(robot, base_obstacles([], Floor(1.0), T_world_base))
    contact = high.first_contact(q)
    assert contact is not None and contact.other == "the floor"
    assert contact.clearance == pytest.approx(-0.3) and contact.body == "joint 1 (J1)"


@pytest.mark.parametrize("shape", SHAPES[1:], ids=lambda s: s.shape)
def test_avoiding_points_sit_at_the_margin_from_the_shape(shape):
    (obstacle,) = base_obstacles([shape], None, np.eye(4))
    points = avoiding_points(obstacle, np.array([2.0, 0.3, 0.1]), np.array([-2.0, 0.5, 0.4]), 0.2)
    assert len(points) == 2
    assert shape.distance(np.array(points)) == pytest.approx([0.2, 0.2], abs=1e-9)
    goal = np.array([-2.0, 0.5, 0.4])
    assert np.linalg.norm(points[0] - goal) <= np.linalg.norm(points[1] - goal)


def test_avoiding_point_above_the_floor():
    (floor,) = base_obstacles([], Floor(-0.3), np.eye(4))
    (p,) = avoiding_points(floor, np.array([1.0, 0.5, -0.35]), np.array([0.0, 1.0, 1.0]), 0.2)
    assert p == pytest.approx([1.0, 0.5, -0.1])
