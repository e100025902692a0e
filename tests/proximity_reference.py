"""The numpy closed forms that :mod:`synth.physics.kernels` replaced, kept as the reference
the kernels must equal bit for bit (``tests/test_kernels.py``)."""

from __future__ import annotations

import numpy as np

from synth.physics.chain import ChainBatch
from synth.physics.proximity import BatchedShapes


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products over the coordinate axis -2 of (..., 3, m) arrays."""
    return u[..., 0, :] * v[..., 0, :] + u[..., 1, :] * v[..., 1, :] + u[..., 2, :] * v[..., 2, :]


def cylinder_point_distance(
    v: np.ndarray, axis: np.ndarray, half: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(distance from points to solid cylinders [m], whether each point is inside); v: points
    less the cylinders' centres (..., 3, m), axis: unit axes, half-lengths and radii [m]."""
    x = _dot(v, axis)
    w = v - x[..., None, :] * axis
    y = np.sqrt(_dot(w, w))
    over, out = np.abs(x) - half, y - radius
    inside = (over <= 0.0) & (out <= 0.0)
    d = np.where(over <= 0.0, out, np.where(out <= 0.0, over, np.hypot(over, out)))
    return d, inside


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance [m] between segments p1-q1 and p2-q2, points (..., 3, m); the second may be a
    point (p2 = q2), the first has positive length."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, b, c, f = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2), _dot(d1, r), _dot(d2, r)
    point = e <= 1e-18
    e_safe = np.where(point, 1.0, e)
    denom = a * e - b * b
    skew = denom > 1e-14 * a * e_safe
    s = np.where(skew, np.clip((b * f - c * e) / np.where(skew, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_safe
    s = np.where(t < 0.0, -c / a, np.where(t > 1.0, (b - c) / a, s))
    s, t = np.clip(s, 0.0, 1.0), np.clip(t, 0.0, 1.0)
    s = np.where(point, np.clip(-c / a, 0.0, 1.0), s)
    t = np.where(point, 0.0, t)
    gap = (p1 + d1 * s[..., None, :]) - (p2 + d2 * t[..., None, :])
    return np.sqrt(_dot(gap, gap))


def poses(
    shapes: BatchedShapes, rotations: np.ndarray, origins: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Centres and axes (B, 3, m) of the bodies from the joints' child frames."""
    m = origins.shape[-1]
    R = np.concatenate([np.broadcast_to(np.eye(3)[None, :, :, None], (1, 3, 3, m)), rotations])
    p = np.concatenate([np.zeros((1, 3, m)), origins])
    Rb, pb = R[shapes.carrier + 1], p[shapes.carrier + 1]
    centre = np.einsum("bijm,bj->bim", Rb, shapes.p_local) + pb
    axis = np.einsum("bijm,bj->bim", Rb, shapes.R_local[:, :, 2])
    return centre, axis


def _world(
    shapes: BatchedShapes, centre: np.ndarray, axis: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    m = centre.shape[-1]
    v = shapes.obstacle_centres[None, :, :, None] - centre[:, None]  # (B, O, 3, m)
    d, inside = cylinder_point_distance(
        v, axis[:, None], shapes.half[:, None, None], shapes.radius[:, None, None]
    )
    ball = np.sqrt(_dot(v, v)) - shapes.radius[:, None, None]
    d = np.where(shapes.sphere[:, None, None], ball, d) - shapes.obstacle_radii[None, :, None]
    inside &= ~shapes.sphere[:, None, None]
    return d.reshape(-1, m), np.asarray(inside.reshape(-1, m).any(axis=0))


def _segments(
    shapes: BatchedShapes,
    centre: np.ndarray,
    axis: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    k: np.ndarray,
) -> np.ndarray:
    ca, cb = centre[a, :, k].T, centre[b, :, k].T  # (3, N)
    xa = axis[a, :, k].T * shapes.half[a]
    xb = axis[b, :, k].T * shapes.half[b]
    return segment_distance(ca - xa, ca + xa, cb - xb, cb + xb)


def closest(
    shapes: BatchedShapes, rotations: np.ndarray, origins: np.ndarray, overall: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`BatchedShapes.closest` in numpy."""
    centre, axis = poses(shapes, rotations, origins)
    m = centre.shape[-1]
    world, coal = _world(shapes, centre, axis)
    if len(world):
        w_pair = np.argmin(world, axis=0)
        w_value = world[w_pair, np.arange(m)]
    else:
        w_pair, w_value = np.full(m, -1), np.full(m, np.inf)
    if not len(shapes.self_pairs):
        return w_value, w_pair, np.full(m, np.inf), np.full(m, -1), coal
    a, b = shapes.self_pairs[:, 0], shapes.self_pairs[:, 1]
    gap = centre[a] - centre[b]  # (P, 3, m)
    between = np.sqrt(_dot(gap, gap))
    radii = (shapes.radius[a] + shapes.radius[b])[:, None]
    low = between - radii - (shapes.half[a] + shapes.half[b])[:, None]
    high = between - radii
    cut = high.min(axis=0)
    pair, k = np.nonzero(low <= (np.minimum(cut, w_value) if overall else cut))
    values = np.full(low.shape, np.inf)
    a, b = shapes.self_pairs[pair, 0], shapes.self_pairs[pair, 1]
    values[pair, k] = _segments(shapes, centre, axis, a, b, k) - shapes.radius[a] - shapes.radius[b]
    s_pair = np.argmin(values, axis=0)
    s_value = values[s_pair, np.arange(m)]
    return w_value, w_pair, s_value, s_pair, coal | (s_value <= shapes.refine)


def values(
    shapes: BatchedShapes, rotations: np.ndarray, origins: np.ndarray, floor: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`BatchedShapes.values` in numpy."""
    centre, axis = poses(shapes, rotations, origins)
    world, coal = _world(shapes, centre, axis)
    if len(shapes.self_pairs):
        a, b = shapes.self_pairs[:, 0], shapes.self_pairs[:, 1]
        radii = (shapes.radius[a] + shapes.radius[b])[:, None]
        if floor is None:
            ha, hb = shapes.half[a][:, None, None], shapes.half[b][:, None, None]
            ca, cb, xa, xb = centre[a], centre[b], axis[a] * ha, axis[b] * hb
            own = segment_distance(ca - xa, ca + xa, cb - xb, cb + xb) - radii
        else:
            gap = centre[a] - centre[b]  # (P, 3, m)
            own = np.sqrt(_dot(gap, gap)) - radii - (shapes.half[a] + shapes.half[b])[:, None]
            pair, k = np.nonzero(own <= max(floor, shapes.refine) + 1e-9)
            own[pair, k] = _segments(shapes, centre, axis, a[pair], b[pair], k) - radii[pair, 0]
        coal |= (own <= shapes.refine).any(axis=0)
        world = np.concatenate([world, own])
    return world.T, coal


def obstacle_values(
    shapes: BatchedShapes, rotations: np.ndarray, origins: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`BatchedShapes.obstacle_values` in numpy."""
    world, coal = _world(shapes, *poses(shapes, rotations, origins))
    return world.T, coal


def _turn(c: np.ndarray, s: np.ndarray, slide: np.ndarray, R: np.ndarray, p: np.ndarray) -> None:
    """Joint i's frame (R, p) to its child frame, in place: turned about z by the angle of
    (c, s), slid along z by ``slide`` (x' = x c + y s, y' = y c - x s)."""
    scaled = R[:, :2] * c  # (x c, y c)
    crossed = R[:, 1::-1] * s  # (y s, x s)
    np.add(scaled[:, 0], crossed[:, 0], out=R[:, 0])
    np.subtract(scaled[:, 1], crossed[:, 1], out=R[:, 1])
    p += R[:, 2] * slide


def _next(
    chain: ChainBatch, i: int, R: np.ndarray, p: np.ndarray, p_next: np.ndarray
) -> np.ndarray:
    """From joint i's child frame (R, p) on by the fixed transform after it: p_next written,
    the next frame's rotation returned."""
    Rf, pf = chain.R[i + 1], chain.p[i + 1]
    np.add(p, (R * pf[None]).sum(axis=1), out=p_next)  # p + R pf, summed in column order
    return np.einsum("ijm,jkm->ikm", R, Rf)  # R Rf


def _motions(chain: ChainBatch, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """numpy's cos and sin of each joint's turn, and each joint's slide (n, M): a prismatic
    joint turns by 0 * q and a revolute one slides by 0 * q."""
    revolute, sliding = chain._kinds
    angle = q * revolute
    return np.cos(angle), np.sin(angle), q * sliding


def frames(chain: ChainBatch, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ChainBatch.frames` in numpy."""
    n, M = chain.n, q.shape[1]
    R = np.broadcast_to(chain.R[0], (3, 3, M)).copy()
    p = np.broadcast_to(chain.p[0], (3, M)).copy()
    rotations = np.empty((n, 3, 3, M))
    origins = np.empty((n, 3, M))
    c, s, slide = _motions(chain, q)
    for i in range(n):
        _turn(c[i], s[i], slide[i], R, p)
        rotations[i], origins[i] = R, p
        R = _next(chain, i, R, p, p)
    return rotations, origins


def walk(
    chain: ChainBatch, q: np.ndarray, tcp_rotation: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`ChainBatch.pose` (``tcp_rotation``) and ``forward``'s walk in numpy: (R_tcp or
    the last joint's child rotation, p_tcp, joint origins, joint axes)."""
    n, M = chain.n, q.shape[1]
    R = np.broadcast_to(chain.R[0], (3, 3, M)).copy()
    origins = np.empty((n + 1, 3, M))
    origins[0] = chain.p[0]
    axes = np.empty((n, 3, M))
    c, s, slide = _motions(chain, q)
    for i in range(n):
        axes[i] = R[:, 2]
        p = origins[i].copy()
        _turn(c[i], s[i], slide[i], R, p)
        if i == n - 1 and not tcp_rotation:
            np.add(p, (R * chain.p[i + 1][None]).sum(axis=1), out=origins[i + 1])
        else:
            R = _next(chain, i, R, p, origins[i + 1])
    return R, origins[n], origins[:n], axes
