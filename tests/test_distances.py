"""Closed-form cylinder distances against Coal and against brute force."""

from __future__ import annotations

import coal
import numpy as np
import pytest

from synth.physics.collision import SELF_MARGIN
from synth.physics.distances import point_cylinder, separation_bound


def _pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    return T


def _coal(shape_a, T_a, shape_b, T_b) -> coal.DistanceResult:
    result = coal.DistanceResult()
    coal.distance(
        shape_a,
        coal.Transform3s(T_a[:3, :3], T_a[:3, 3]),
        shape_b,
        coal.Transform3s(T_b[:3, :3], T_b[:3, 3]),
        coal.DistanceRequest(),
        result,
    )
    return result


def test_sphere_cylinder_equals_coal():
    """Separated: equal to Coal's sphere-cylinder distance; penetrating: Coal's depth is
    never smaller (it is conservative), and ours is the exact depth (checked below)."""
    rng = np.random.default_rng(3)
    separated = penetrating = 0
    for _ in range(2000):
        radius, length, R = rng.uniform(0.05, 0.2), rng.uniform(0.1, 1.0), rng.uniform(0.05, 0.4)
        T = _pose(rng)
        c = rng.uniform(-1.0, 1.0, 3)
        ours = point_cylinder(c[None], T[None], radius, length)[0] - R
        sphere_at = np.eye(4)
        sphere_at[:3, 3] = c
        theirs = _coal(coal.Cylinder(radius, length), T, coal.Sphere(R), sphere_at).min_distance
        if ours > 0:
            separated += 1
            assert theirs == pytest.approx(ours, abs=1e-12)
        else:
            penetrating += 1
            assert theirs <= ours + 1e-12
    assert separated > 1000 and penetrating > 50


def test_point_cylinder_brute_force():
    """Outside: the distance to a dense sample of the cylinder's surface; inside: minus the
    distance to the nearest face, found the same way."""
    rng = np.random.default_rng(4)
    radius, length = 0.1, 0.6
    angle = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    z = np.linspace(-0.3, 0.3, 151)
    side = np.stack(
        np.broadcast_arrays(radius * np.cos(angle)[None], radius * np.sin(angle)[None], z[:, None]),
        axis=-1,
    ).reshape(-1, 3)
    rho = np.linspace(0, radius, 26)
    disk = np.stack(
        np.broadcast_arrays(np.outer(rho, np.cos(angle)), np.outer(rho, np.sin(angle)), 0.0),
        axis=-1,
    ).reshape(-1, 3)
    cap = np.array([0.0, 0.0, 0.3])
    surface = np.vstack([side, disk + cap, disk - cap])
    T = _pose(rng)
    world = surface @ T[:3, :3].T + T[:3, 3]
    for _ in range(150):
        local = rng.uniform([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
        p = T[:3, :3] @ local + T[:3, 3]
        brute = np.linalg.norm(world - p, axis=1).min()
        ours = point_cylinder(p[None], T[None], radius, length)[0]
        inside = np.hypot(local[0], local[1]) <= radius and abs(local[2]) <= 0.3
        assert (ours <= 0) == inside
        assert abs(abs(ours) - brute) <= 3e-3  # the sample's spacing


def test_separation_bound_is_a_lower_bound():
    """Along any direction the bound is <= Coal's distance (which GJK can only overestimate
    by a little); along Coal's witness direction it is within SELF_MARGIN of it."""
    rng = np.random.default_rng(5)
    tight = 0
    for _ in range(1000):
        a, b = (0.1, rng.uniform(0.2, 0.75)), (rng.uniform(0.05, 0.15), rng.uniform(0.2, 0.75))
        T_a, T_b = _pose(rng), _pose(rng)
        result = _coal(coal.Cylinder(*a), T_a, coal.Cylinder(*b), T_b)
        d = result.min_distance
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        assert separation_bound(T_a[None], a, T_b[None], b, n[None])[0] <= max(d, 0) + 1e-9
        if d > 1e-6:
            w = result.getNearestPoint2() - result.getNearestPoint1()
            w /= np.linalg.norm(w)
            bound = separation_bound(T_a[None], a, T_b[None], b, w[None])[0]
            assert d - SELF_MARGIN <= bound <= d + 1e-9
            tight += bound >= d - 1e-5
    assert tight > 500
