"""Compiled loops for :class:`~synth.physics.proximity.BatchedShapes`,
:meth:`~synth.physics.chain.ChainBatch.frames`, the collision model's free-state and contact
tests, the batched position IK (:func:`~synth.physics.ik.solve_batch`) and distinctness
(:class:`~synth.physics.solutions.Distinct`) (numba, no fastmath).

Each kernel walks the configurations one at a time and, within one, the joints, or the
bodies, the obstacles and the self pairs, with the closed forms of
:mod:`synth.physics.proximity` written out per coordinate: the same floating-point
operations in the same order as the numpy expressions they replaced (tested bit for bit
against them in ``tests/test_kernels.py``), without numpy's per-call cost on arrays of a few
hundred columns. Frames: the base frame throughout; lengths in metres.

The signatures are explicit, so importing this module compiles the kernels (or loads them
from numba's on-disk cache): an executor that forks imports it before its workers start
(the obstacles stage's ``imports``), so they share the compiled code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

_CLOSEST = (
    "void(float64[:, :, :, :], float64[:, :, :], int64[:], float64[:, :], float64[:, :],"
    " float64[:], float64[:], boolean[:], float64[:, :], float64[:], int64[:, :], float64,"
    " boolean, float64[:], int64[:], float64[:], int64[:], boolean[:])"
)
_VALUES = (
    "void(float64[:, :, :, :], float64[:, :, :], int64[:], float64[:, :], float64[:, :],"
    " float64[:], float64[:], boolean[:], float64[:, :], float64[:], int64[:, :], float64,"
    " float64, float64[:, :], boolean[:])"
)

_EYE = np.eye(3)
"""The base's frame (a compile-time constant)."""


@njit(inline="always")
def _clip(x: float) -> float:
    """``np.clip(x, 0.0, 1.0)`` (its max, then its min)."""
    y = x if x > 0.0 else 0.0
    return y if y < 1.0 else 1.0


@njit(inline="always")
def _poses(
    rotations: np.ndarray,
    origins: np.ndarray,
    k: int,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    centre: np.ndarray,
    axis: np.ndarray,
) -> None:
    """Each body's centre and unit axis (B, 3) at configuration k, into centre and axis:
    ``R_c @ p_local + p_c`` and ``R_c @ z_local`` with the carrier joint's child frame
    (identity for the base), summed over the frame's columns in order."""
    for b in range(len(carrier)):
        c = carrier[b]
        for i in range(3):
            if c < 0:
                r0, r1, r2 = _EYE[i, 0], _EYE[i, 1], _EYE[i, 2]
                o = 0.0
            else:
                r0, r1, r2 = rotations[c, i, 0, k], rotations[c, i, 1, k], rotations[c, i, 2, k]
                o = origins[c, i, k]
            centre[b, i] = 0.0 + r0 * p_local[b, 0] + r1 * p_local[b, 1] + r2 * p_local[b, 2] + o
            axis[b, i] = 0.0 + r0 * z_local[b, 0] + r1 * z_local[b, 1] + r2 * z_local[b, 2]


@njit(inline="always")
def _obstacle_value(
    centre: np.ndarray,
    axis: np.ndarray,
    b: int,
    half: float,
    radius: float,
    sphere: bool,
    o: np.ndarray,
    o_radius: float,
) -> tuple[float, bool]:
    """(value [m] of body b against the obstacle sphere (centre o, radius o_radius), whether
    o is inside b's solid cylinder): the point-to-cylinder distance, or the TCP sphere's
    centre distance less its radius, less o_radius."""
    v0, v1, v2 = o[0] - centre[b, 0], o[1] - centre[b, 1], o[2] - centre[b, 2]
    if sphere:
        return math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) - radius - o_radius, False
    a0, a1, a2 = axis[b, 0], axis[b, 1], axis[b, 2]
    x = v0 * a0 + v1 * a1 + v2 * a2
    w0, w1, w2 = v0 - x * a0, v1 - x * a1, v2 - x * a2
    y = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    over, out = abs(x) - half, y - radius
    if over <= 0.0:
        d = out
    elif out <= 0.0:
        d = over
    else:
        d = math.hypot(over, out)
    return d - o_radius, over <= 0.0 and out <= 0.0


@njit(inline="always")
def _segment_distance(
    centre: np.ndarray, axis: np.ndarray, half: np.ndarray, a: int, b: int
) -> float:
    """Distance [m] between the axis segments ``c -/+ h x`` of bodies a and b (the second may
    be a point, h = 0): the clamped closest points of Ericson's 5.1.9, operation for
    operation as the numpy reference."""
    ha, hb = half[a], half[b]
    xa0, xa1, xa2 = axis[a, 0] * ha, axis[a, 1] * ha, axis[a, 2] * ha
    xb0, xb1, xb2 = axis[b, 0] * hb, axis[b, 1] * hb, axis[b, 2] * hb
    p10, p11, p12 = centre[a, 0] - xa0, centre[a, 1] - xa1, centre[a, 2] - xa2
    q10, q11, q12 = centre[a, 0] + xa0, centre[a, 1] + xa1, centre[a, 2] + xa2
    p20, p21, p22 = centre[b, 0] - xb0, centre[b, 1] - xb1, centre[b, 2] - xb2
    q20, q21, q22 = centre[b, 0] + xb0, centre[b, 1] + xb1, centre[b, 2] + xb2
    d10, d11, d12 = q10 - p10, q11 - p11, q12 - p12
    d20, d21, d22 = q20 - p20, q21 - p21, q22 - p22
    r0, r1, r2 = p10 - p20, p11 - p21, p12 - p22
    aa = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    bb = d10 * d20 + d11 * d21 + d12 * d22
    c = d10 * r0 + d11 * r1 + d12 * r2
    f = d20 * r0 + d21 * r1 + d22 * r2
    point = e <= 1e-18
    e_safe = 1.0 if point else e
    denom = aa * e - bb * bb
    s = _clip((bb * f - c * e) / denom) if denom > 1e-14 * aa * e_safe else 0.0
    t = (bb * s + f) / e_safe
    if t < 0.0:
        s = -c / aa
    elif t > 1.0:
        s = (bb - c) / aa
    s, t = _clip(s), _clip(t)
    if point:
        s, t = _clip(-c / aa), 0.0
    g0 = (p10 + d10 * s) - (p20 + d20 * t)
    g1 = (p11 + d11 * s) - (p21 + d21 * t)
    g2 = (p12 + d12 * s) - (p22 + d22 * t)
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@njit(inline="always")
def _centre_gap(centre: np.ndarray, a: int, b: int) -> float:
    """|c_a - c_b| [m]."""
    g0, g1, g2 = (
        centre[a, 0] - centre[b, 0],
        centre[a, 1] - centre[b, 1],
        centre[a, 2] - centre[b, 2],
    )
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@njit(_CLOSEST, cache=True)
def closest(
    rotations: np.ndarray,
    origins: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    refine: float,
    overall: bool,
    w_value: np.ndarray,
    w_pair: np.ndarray,
    s_value: np.ndarray,
    s_pair: np.ndarray,
    coal: np.ndarray,
) -> None:
    """:meth:`~synth.physics.proximity.BatchedShapes.closest` into the (m,) outputs (see
    there; the same narrowing of the self pairs by their centres)."""
    n_bodies, n_obstacles, n_pairs = len(carrier), len(obstacle_radii), len(self_pairs)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    low = np.empty(n_pairs)
    for k in range(origins.shape[2]):
        _poses(rotations, origins, k, carrier, p_local, z_local, centre, axis)
        best, which, inside = np.inf, -1, False
        for b in range(n_bodies):
            for j in range(n_obstacles):
                d, into = _obstacle_value(
                    centre,
                    axis,
                    b,
                    half[b],
                    radius[b],
                    sphere[b],
                    obstacle_centres[j],
                    obstacle_radii[j],
                )
                inside |= into
                if which < 0 or d < best:
                    best, which = d, b * n_obstacles + j
        w_value[k], w_pair[k] = best, which
        if n_pairs == 0:
            s_value[k], s_pair[k], coal[k] = np.inf, -1, inside
            continue
        cut = np.inf
        for p in range(n_pairs):
            a, b = self_pairs[p, 0], self_pairs[p, 1]
            between = _centre_gap(centre, a, b)
            radii = radius[a] + radius[b]
            low[p] = between - radii - (half[a] + half[b])
            cut = min(cut, between - radii)
        if overall:
            cut = min(cut, best)
        best, which = np.inf, 0
        for p in range(n_pairs):
            if low[p] <= cut:
                a, b = self_pairs[p, 0], self_pairs[p, 1]
                d = _segment_distance(centre, axis, half, a, b) - radius[a] - radius[b]
                if d < best:
                    best, which = d, p
        s_value[k], s_pair[k], coal[k] = best, which, inside or best <= refine


@njit(_VALUES, cache=True)
def values(
    rotations: np.ndarray,
    origins: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    refine: float,
    exact_below: float,
    out: np.ndarray,
    coal: np.ndarray,
) -> None:
    """:meth:`~synth.physics.proximity.BatchedShapes.values` into out (m, B * O + P) and coal
    (m,): a self pair gets its capsules' distance where the lower bound ``|c_a - c_b| - (r_a
    + r_b) - (h_a + h_b)`` is at most ``exact_below`` [m] (inf: everywhere), else that bound.
    """
    n_bodies, n_obstacles, n_pairs = len(carrier), len(obstacle_radii), len(self_pairs)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    split = n_bodies * n_obstacles
    for k in range(origins.shape[2]):
        _poses(rotations, origins, k, carrier, p_local, z_local, centre, axis)
        inside = False
        for b in range(n_bodies):
            for j in range(n_obstacles):
                d, into = _obstacle_value(
                    centre,
                    axis,
                    b,
                    half[b],
                    radius[b],
                    sphere[b],
                    obstacle_centres[j],
                    obstacle_radii[j],
                )
                out[k, b * n_obstacles + j] = d
                inside |= into
        for p in range(n_pairs):
            a, b = self_pairs[p, 0], self_pairs[p, 1]
            radii = radius[a] + radius[b]
            d = _centre_gap(centre, a, b) - radii - (half[a] + half[b])
            if d <= exact_below:
                d = _segment_distance(centre, axis, half, a, b) - radii
            out[k, split + p] = d
            inside |= d <= refine
        coal[k] = inside


_FRAMES = (
    "void(float64[:, :], float64[:, :], float64[:, :], float64[:, :, :, :], float64[:, :, :],"
    " float64[:, :, :, :], float64[:, :, :])"
)


@njit(_FRAMES, cache=True)
def frames(
    q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    rotations: np.ndarray,
    origins: np.ndarray,
) -> None:
    """:meth:`~synth.physics.chain.ChainBatch.frames` into rotations (n, 3, 3, m) and origins
    (n, 3, m) at the configurations q (n, m): each joint's frame turned by ``q * revolute``
    about its z axis (``math``'s cosine and sine: libm's, which are numpy's where numpy does
    not take vectorised versions) and slid along it by ``q * sliding`` (revolute, sliding:
    1.0 for the joints of each kind, (n, M)), then carried on by the fixed transform after it
    (R (n+1, 3, 3, M), p (n+1, 3, M) [m], M = m or 1 for one chain at every configuration)."""
    n, m, one = q.shape[0], q.shape[1], R.shape[3] == 1
    frame, turned = np.empty((3, 3)), np.empty((3, 3))
    at = np.empty(3)
    for k in range(m):
        kc = 0 if one else k
        for r in range(3):
            at[r] = p[0, r, kc]
            for j in range(3):
                frame[r, j] = R[0, r, j, kc]
        for i in range(n):
            angle = q[i, k] * revolute[i, kc]
            ci, si, sl = math.cos(angle), math.sin(angle), q[i, k] * sliding[i, kc]
            for r in range(3):
                x, y = frame[r, 0], frame[r, 1]
                frame[r, 0] = x * ci + y * si
                frame[r, 1] = y * ci - x * si
                at[r] = at[r] + frame[r, 2] * sl
                origins[i, r, k] = at[r]
                for j in range(3):
                    rotations[i, r, j, k] = frame[r, j]
            for r in range(3):  # p + R pf, summed in column order
                f0, f1, f2 = p[i + 1, 0, kc], p[i + 1, 1, kc], p[i + 1, 2, kc]
                at[r] = at[r] + (frame[r, 0] * f0 + frame[r, 1] * f1 + frame[r, 2] * f2)
                for j in range(3):  # R Rf
                    turned[r, j] = (
                        0.0
                        + frame[r, 0] * R[i + 1, 0, j, kc]
                        + frame[r, 1] * R[i + 1, 1, j, kc]
                        + frame[r, 2] * R[i + 1, 2, j, kc]
                    )
            frame, turned = turned, frame


_WALK = (
    "void(float64[:, :], float64[:, :], float64[:, :], float64[:, :, :, :], float64[:, :, :],"
    " boolean, float64[:, :, :], float64[:, :, :], float64[:, :, :])"
)


@njit(_WALK, cache=True)
def walk(
    q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    tcp_rotation: bool,
    last: np.ndarray,
    origins: np.ndarray,
    axes: np.ndarray,
) -> None:
    """:meth:`~synth.physics.chain.ChainBatch.pose` and ``forward``'s walk into last (3, 3, m),
    origins (n + 1, 3, m) and axes (n, 3, m): joint i's origin and axis before its motion,
    the TCP's position as origin n, and the TCP's rotation (``tcp_rotation``) or the last
    joint's child rotation; the motions as in :func:`frames`."""
    n, m, one = q.shape[0], q.shape[1], R.shape[3] == 1
    frame, turned = np.empty((3, 3)), np.empty((3, 3))
    at = np.empty(3)
    for k in range(m):
        kc = 0 if one else k
        for r in range(3):
            origins[0, r, k] = p[0, r, kc]
            for j in range(3):
                frame[r, j] = R[0, r, j, kc]
        for i in range(n):
            angle = q[i, k] * revolute[i, kc]
            ci, si, sl = math.cos(angle), math.sin(angle), q[i, k] * sliding[i, kc]
            for r in range(3):
                axes[i, r, k] = frame[r, 2]
                x, y = frame[r, 0], frame[r, 1]
                frame[r, 0] = x * ci + y * si
                frame[r, 1] = y * ci - x * si
                at[r] = origins[i, r, k] + frame[r, 2] * sl
            f0, f1, f2 = p[i + 1, 0, kc], p[i + 1, 1, kc], p[i + 1, 2, kc]
            for r in range(3):  # p + R pf, summed in column order
                origins[i + 1, r, k] = at[r] + (
                    frame[r, 0] * f0 + frame[r, 1] * f1 + frame[r, 2] * f2
                )
            if i < n - 1 or tcp_rotation:
                for r in range(3):  # R Rf
                    for j in range(3):
                        turned[r, j] = (
                            0.0
                            + frame[r, 0] * R[i + 1, 0, j, kc]
                            + frame[r, 1] * R[i + 1, 1, j, kc]
                            + frame[r, 2] * R[i + 1, 2, j, kc]
                        )
                frame, turned = turned, frame
        for r in range(3):
            for j in range(3):
                last[r, j, k] = frame[r, j]


_FREE = (
    "int64(float64[:, :], float64[:], float64[:], float64[:, :, :], float64[:, :], int64[:],"
    " float64[:, :], float64[:, :], float64[:], float64[:], boolean[:], float64[:, :],"
    " float64[:], int64[:, :], float64)"
)
_CONTACT = (
    "Tuple((int64, float64))(float64[:], float64[:], float64[:], float64[:, :, :],"
    " float64[:, :], int64[:], float64[:, :], float64[:, :], float64[:], float64[:],"
    " boolean[:], float64[:, :], float64[:], int64[:, :], float64)"
)

_READONLY = types.Array(types.float64, 2, "C", readonly=True)
"""The screen's shared blends (:func:`synth.planning.edges._blends`, not writeable)."""
_BLEND = types.Tuple((types.int64, types.int64, types.float64))(
    types.float64[:],
    types.float64[:],
    _READONLY,
    _READONLY,
    types.int64,
    types.float64[:, :],
    types.float64[:],
    types.float64[:],
    types.float64[:, :, :],
    types.float64[:, :],
    types.int64[:],
    types.float64[:, :],
    types.float64[:, :],
    types.float64[:],
    types.float64[:],
    types.boolean[:],
    types.float64[:, :],
    types.float64[:],
    types.int64[:, :],
    types.float64,
)


@njit(inline="always")
def _chain_scratch(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_chain_at`'s outputs and scratch for a chain of n joints: rotations
    (n, 3, 3, 1), origins (n, 3, 1), the TCP (3,), frame and turned (3, 3)."""
    return (
        np.empty((n, 3, 3, 1)),
        np.empty((n, 3, 1)),
        np.empty(3),
        np.empty((3, 3)),
        np.empty((3, 3)),
    )


@njit(inline="always")
def _chain_at(
    q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    rotations: np.ndarray,
    origins: np.ndarray,
    at: np.ndarray,
    frame: np.ndarray,
    turned: np.ndarray,
) -> None:
    """Each joint's frame at q (n,) into rotations (n, 3, 3, 1) and origins (n, 3, 1), and
    the TCP's position into at (3,), from one chain's fixed transforms R (n+1, 3, 3), p
    (n+1, 3) (``math``'s cosines; frame and turned (3, 3): the caller's scratch)."""
    for r in range(3):
        at[r] = p[0, r]
        for j in range(3):
            frame[r, j] = R[0, r, j]
    for i in range(len(q)):
        angle = q[i] * revolute[i]
        ci, si, sl = math.cos(angle), math.sin(angle), q[i] * sliding[i]
        for r in range(3):
            x, y = frame[r, 0], frame[r, 1]
            frame[r, 0] = x * ci + y * si
            frame[r, 1] = y * ci - x * si
            at[r] = at[r] + frame[r, 2] * sl
            origins[i, r, 0] = at[r]
            for j in range(3):
                rotations[i, r, j, 0] = frame[r, j]
        for r in range(3):
            at[r] = at[r] + (
                frame[r, 0] * p[i + 1, 0] + frame[r, 1] * p[i + 1, 1] + frame[r, 2] * p[i + 1, 2]
            )
            for j in range(3):
                turned[r, j] = (
                    frame[r, 0] * R[i + 1, 0, j]
                    + frame[r, 1] * R[i + 1, 1, j]
                    + frame[r, 2] * R[i + 1, 2, j]
                )
        frame, turned = turned, frame


@njit(inline="always")
def _free_at(
    centre: np.ndarray,
    axis: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> bool:
    """Every body-obstacle value and every self pair's capsule value above ``margin`` [m],
    and no obstacle centre inside a cylinder, at the bodies' poses (centre, axis)."""
    for b in range(len(half)):
        for j in range(len(obstacle_radii)):
            d, into = _obstacle_value(
                centre,
                axis,
                b,
                half[b],
                radius[b],
                sphere[b],
                obstacle_centres[j],
                obstacle_radii[j],
            )
            if into or d <= margin:
                return False
    for q in range(len(self_pairs)):
        a, b = self_pairs[q, 0], self_pairs[q, 1]
        radii = radius[a] + radius[b]
        if _centre_gap(centre, a, b) - radii - (half[a] + half[b]) > margin:
            continue
        if _segment_distance(centre, axis, half, a, b) - radii <= margin:
            return False
    return True


@njit(inline="always")
def _contact_at(
    centre: np.ndarray,
    axis: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> tuple[int, float]:
    """:func:`sure_contact` at the bodies' poses (centre, axis)."""
    n_obstacles = len(obstacle_radii)
    best, second, which = np.inf, np.inf, -1
    for b in range(len(half)):
        for j in range(n_obstacles):
            d, into = _obstacle_value(
                centre,
                axis,
                b,
                half[b],
                radius[b],
                sphere[b],
                obstacle_centres[j],
                obstacle_radii[j],
            )
            if into:
                return -1, 0.0
            if which < 0 or d < best:
                best, second, which = d, best, b * n_obstacles + j
            elif d < second:
                second = d
    if which < 0 or not (best < -margin and second - best > margin):
        return -1, 0.0
    above = best + margin
    for k in range(len(self_pairs)):
        a, b = self_pairs[k, 0], self_pairs[k, 1]
        radii = radius[a] + radius[b]
        if _centre_gap(centre, a, b) - radii - (half[a] + half[b]) > above:
            continue
        if _segment_distance(centre, axis, half, a, b) - radii <= above:
            return -1, 0.0
    return which, best


@njit(_FREE, cache=True)
def free_prefix(
    Q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> int:
    """How many configurations of Q (m, n), from the first, have every body-obstacle value
    and every self pair's capsule value above ``margin`` [m]: the closed forms of
    :func:`closest` on the frames of :func:`frames` (one chain: R (n+1, 3, 3), p (n+1, 3);
    ``revolute`` and ``sliding`` 1.0 for the joints of each kind), stopping at the first
    configuration where one is not. A decision, not values: the cosines are ``math``'s, and
    a self pair is skipped once its centres' gap bounds it above ``margin``."""
    n, n_bodies = Q.shape[1], len(carrier)
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    for k in range(Q.shape[0]):
        _chain_at(Q[k], revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
        _poses(rotations, origins, 0, carrier, p_local, z_local, centre, axis)
        if not _free_at(
            centre, axis, half, radius, sphere, obstacle_centres, obstacle_radii, self_pairs, margin
        ):
            return k
    return Q.shape[0]


@njit(_CONTACT, cache=True)
def sure_contact(
    q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> tuple[int, float]:
    """(pair, value [m]) of the closest body-obstacle pair at q (n,) (the pair ``b *
    n_obstacles + j``, as :func:`closest`) when the closed forms settle that it is the closest
    pair of all and in contact: its value below ``-margin``, every other body-obstacle value
    more than ``margin`` above it, no obstacle centre inside a cylinder, and every self pair's
    capsule value (a lower bound on any self value) more than ``margin`` above it. Else
    (-1, 0.0): for Coal to decide. The arguments as :func:`free_prefix`'s."""
    n, n_bodies = len(q), len(carrier)
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    _chain_at(q, revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
    _poses(rotations, origins, 0, carrier, p_local, z_local, centre, axis)
    return _contact_at(
        centre, axis, half, radius, sphere, obstacle_centres, obstacle_radii, self_pairs, margin
    )


@njit(_BLEND, cache=True)
def blend_free(
    a: np.ndarray,
    b: np.ndarray,
    rest: np.ndarray,
    s: np.ndarray,
    start: int,
    Q: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> tuple[int, int, float]:
    """:func:`free_prefix` of the configurations ``a * rest + b * s`` (rest, s (m, 1): a
    segment's blends) from row ``start`` on, each row written into Q (m, n) before it is
    tested (``a * rest[k] + b * s[k]``, as numpy's), with :func:`sure_contact` at the row it
    stops at: (k, pair, value), k = m when every row from ``start`` is free, pair -1 when
    the closed forms do not settle row k."""
    n, n_bodies = len(a), len(carrier)
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    for k in range(start, len(s)):
        for j in range(n):
            Q[k, j] = a[j] * rest[k, 0] + b[j] * s[k, 0]
        _chain_at(Q[k], revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
        _poses(rotations, origins, 0, carrier, p_local, z_local, centre, axis)
        if not _free_at(
            centre, axis, half, radius, sphere, obstacle_centres, obstacle_radii, self_pairs, margin
        ):
            pair, value = _contact_at(
                centre,
                axis,
                half,
                radius,
                sphere,
                obstacle_centres,
                obstacle_radii,
                self_pairs,
                margin,
            )
            return k, pair, value
    return len(s), -1, 0.0


@njit(inline="always")
def _within(seen: np.ndarray, count: int, q: np.ndarray, separation: float) -> bool:
    """Some row of seen[:count] differs from q by at most ``separation`` in every joint."""
    for i in range(count):
        for j in range(len(q)):
            if not abs(seen[i, j] - q[j]) <= separation:
                break
        else:
            return True
    return False


@njit("int64(float64[:, :], float64[:, :], int64, float64, int64[:])", cache=True)
def distinct_rows(
    Q: np.ndarray, seen: np.ndarray, count: int, separation: float, fresh: np.ndarray
) -> int:
    """:class:`~synth.physics.solutions.Distinct`'s test of each row of Q (k, n) in order
    against seen[:count] and the rows recorded before it: each row not within
    ``separation`` of one (``max |seen_i - q| <= separation``) is appended to seen (which has
    room for k more) and its index to fresh; returns how many were."""
    fresh_count = 0
    for k in range(Q.shape[0]):
        if not _within(seen, count, Q[k], separation):
            seen[count] = Q[k]
            count += 1
            fresh[fresh_count] = k
            fresh_count += 1
    return fresh_count


@njit("boolean(float64[:], float64[:, :], int64, float64)", cache=True)
def within(q: np.ndarray, seen: np.ndarray, count: int, separation: float) -> bool:
    """q (n,) within ``separation`` of a row of seen[:count] (see :func:`distinct_rows`)."""
    return _within(seen, count, q, separation)


@njit(inline="always")
def _ik_walk(
    u: np.ndarray,
    full: np.ndarray,
    mid: np.ndarray,
    half: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    kc: int,
    origins: np.ndarray,
    axes: np.ndarray,
    frame: np.ndarray,
    turned: np.ndarray,
    at: np.ndarray,
) -> None:
    """:func:`walk`'s column kc at q = mid + half sin(u) (u for a full turn) into origins
    (n + 1, 3: the TCP's last) and axes (n, 3); frame, turned (3, 3), at (3,): scratch."""
    n = len(u)
    for r in range(3):
        origins[0, r] = p[0, r, kc]
        for j in range(3):
            frame[r, j] = R[0, r, j, kc]
    for i in range(n):
        qi = u[i] if full[i] else mid[i] + half[i] * math.sin(u[i])
        angle = qi * revolute[i]
        ci, si, sl = math.cos(angle), math.sin(angle), qi * sliding[i]
        for r in range(3):
            axes[i, r] = frame[r, 2]
            x, w = frame[r, 0], frame[r, 1]
            frame[r, 0] = x * ci + w * si
            frame[r, 1] = w * ci - x * si
            at[r] = origins[i, r] + frame[r, 2] * sl
        f0, f1, f2 = p[i + 1, 0, kc], p[i + 1, 1, kc], p[i + 1, 2, kc]
        for r in range(3):
            origins[i + 1, r] = at[r] + (frame[r, 0] * f0 + frame[r, 1] * f1 + frame[r, 2] * f2)
        if i < n - 1:
            for r in range(3):
                for j in range(3):
                    turned[r, j] = (
                        0.0
                        + frame[r, 0] * R[i + 1, 0, j, kc]
                        + frame[r, 1] * R[i + 1, 1, j, kc]
                        + frame[r, 2] * R[i + 1, 2, j, kc]
                    )
            frame, turned = turned, frame


@njit(inline="always")
def _ik_step(
    u: np.ndarray,
    e0: float,
    e1: float,
    e2: float,
    norm: float,
    full: np.ndarray,
    half: np.ndarray,
    prismatic: np.ndarray,
    lower: np.ndarray,
    origins: np.ndarray,
    axes: np.ndarray,
    J: np.ndarray,
    A: np.ndarray,
    C: np.ndarray,
    y: np.ndarray,
    du: np.ndarray,
    damping: float,
    bias: float,
    max_step: float,
    two_pi: float,
) -> None:
    """One damped step of u (n,) in place from the error e (its norm ``norm``) at the walk's
    origins and axes: J (n, 3) scaled by dq/du, A = J^T J + lambda I, y = A^-1 e by the
    adjugate (cofactors C), du = J y capped to ``max_step``, full turns wrapped from
    ``lower``; J, A, C, y, du: scratch."""
    n = len(u)
    for i in range(n):
        scale = 1.0 if full[i] else half[i] * math.cos(u[i])
        a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
        if prismatic[i]:
            J[i, 0], J[i, 1], J[i, 2] = a0 * scale, a1 * scale, a2 * scale
        else:
            r0 = origins[n, 0] - origins[i, 0]
            r1 = origins[n, 1] - origins[i, 1]
            r2 = origins[n, 2] - origins[i, 2]
            J[i, 0] = (a1 * r2 - a2 * r1) * scale
            J[i, 1] = (a2 * r0 - a0 * r2) * scale
            J[i, 2] = (a0 * r1 - a1 * r0) * scale
    for a in range(3):
        for b in range(3):
            total = J[0, a] * J[0, b]
            for i in range(1, n):
                total = total + J[i, a] * J[i, b]
            A[a, b] = total
    lam = damping * norm * norm + bias
    A[0, 0] += lam
    A[1, 1] += lam
    A[2, 2] += lam
    C[0] = A[1, 1] * A[2, 2] - A[1, 2] * A[1, 2]
    C[1] = A[0, 2] * A[1, 2] - A[0, 1] * A[2, 2]
    C[2] = A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]
    C[3] = A[0, 0] * A[2, 2] - A[0, 2] * A[0, 2]
    C[4] = A[0, 1] * A[0, 2] - A[0, 0] * A[1, 2]
    C[5] = A[0, 0] * A[1, 1] - A[0, 1] * A[0, 1]
    inv_det = 1.0 / (A[0, 0] * C[0] + A[0, 1] * C[1] + A[0, 2] * C[2])
    y[0] = (C[0] * e0 + C[1] * e1 + C[2] * e2) * inv_det
    y[1] = (C[1] * e0 + C[3] * e1 + C[4] * e2) * inv_det
    y[2] = (C[2] * e0 + C[4] * e1 + C[5] * e2) * inv_det
    for i in range(n):
        du[i] = J[i, 0] * y[0] + J[i, 1] * y[1] + J[i, 2] * y[2]
    biggest = abs(du[0])  # np.max: a NaN wins
    for i in range(1, n):
        size = abs(du[i])
        if size > biggest or size != size:
            biggest = size
    # np.minimum(1, max_step / np.maximum(biggest, 1e-300)), NaNs carried as numpy's
    floor = biggest if (biggest >= 1e-300 or biggest != biggest) else 1e-300
    factor = max_step / floor
    factor = factor if (factor < 1.0 or factor != factor) else 1.0
    for i in range(n):
        v = u[i] + du[i] * factor
        u[i] = (v - lower[i]) % two_pi + lower[i] if full[i] else v


_IK = (
    "void(float64[:, :, :, :], float64[:, :, :], boolean[:, :], float64[:, :], float64[:, :],"
    " float64[:, :], float64[:, :], float64, int64, int64, float64, float64, float64, float64,"
    " float64, float64[:, :], float64[:])"
)


@njit(_IK, cache=True)
def solve_position(
    R: np.ndarray,
    p: np.ndarray,
    prismatic: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    target: np.ndarray,
    q0: np.ndarray,
    tolerance: float,
    max_iterations: int,
    patience: int,
    keep_factor: float,
    full_turn: float,
    damping: float,
    bias: float,
    max_step: float,
    q_out: np.ndarray,
    error_out: np.ndarray,
) -> None:
    """:func:`~synth.physics.ik.solve_batch` seed by seed into q_out (n, M) and error_out (M,):
    the chains R (n+1, 3, 3, M or 1), p (n+1, 3, M or 1), prismatic, lower and upper (n, M)
    of a :class:`~synth.physics.chain.ChainBatch`, the target (3, M or 1) [m], seeds q0
    (n, M). Each seed's iterations are the numpy solver's column, operation for operation
    and in the same order (tested bit for bit against it): the change of variables, the walk
    of :func:`walk`, the error, its Jacobian, the damped 3x3 solve by the adjugate, the
    capped step and the wrap of full-turn joints. ``keep_factor`` is 1 - the improvement
    that counts as progress."""
    n, M = q0.shape
    one, one_target = R.shape[3] == 1, target.shape[1] == 1
    u, bu, du = np.empty(n), np.empty(n), np.empty(n)
    mid, half, full = np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
    revolute, sliding = np.empty(n), np.empty(n)
    origins, axes, J = np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3))
    frame, turned, at = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    A, C, y = np.empty((3, 3)), np.empty(6), np.empty(3)
    two_pi = 2.0 * np.pi
    for k in range(M):
        kc = 0 if one else k
        kt = 0 if one_target else k
        for i in range(n):
            low, high = lower[i, k], upper[i, k]
            full[i] = (high - low) >= full_turn
            mid[i], half[i] = (high + low) / 2.0, (high - low) / 2.0
            revolute[i] = 0.0 if prismatic[i, k] else 1.0
            sliding[i] = 1.0 if prismatic[i, k] else 0.0
            ratio = (q0[i, k] - mid[i]) / half[i]
            if ratio < -1.0:
                ratio = -1.0
            elif ratio > 1.0:
                ratio = 1.0
            u[i] = q0[i, k] if full[i] else math.asin(ratio)
            bu[i] = u[i]
        best, stall = np.inf, 0
        for _ in range(max_iterations):
            _ik_walk(
                u, full, mid, half, revolute, sliding, R, p, kc, origins, axes, frame, turned, at
            )
            e0 = target[0, kt] - origins[n, 0]
            e1 = target[1, kt] - origins[n, 1]
            e2 = target[2, kt] - origins[n, 2]
            norm = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            improved = norm < best * keep_factor
            if norm < best:
                best = norm
                for i in range(n):
                    bu[i] = u[i]
            stall = 0 if improved else stall + 1
            if not (norm > tolerance and stall < patience):
                break
            _ik_step(
                u,
                e0,
                e1,
                e2,
                norm,
                full,
                half,
                prismatic[:, k],
                lower[:, k],
                origins,
                axes,
                J,
                A,
                C,
                y,
                du,
                damping,
                bias,
                max_step,
                two_pi,
            )
        error_out[k] = best
        for i in range(n):
            q_out[i, k] = bu[i] if full[i] else mid[i] + half[i] * math.sin(bu[i])


@njit(inline="always")
def _force_torque(
    rotations: np.ndarray,
    origins: np.ndarray,
    tcp: np.ndarray,
    sliding: np.ndarray,
    force: np.ndarray,
    i: int,
) -> float:
    """|tau_i| = |J_i . force| [N m | N], J_i = z_i x (p_tcp - o_i) (z_i for a prismatic
    joint), from one configuration's frames (:func:`_chain_at`)."""
    z0, z1, z2 = rotations[i, 0, 2, 0], rotations[i, 1, 2, 0], rotations[i, 2, 2, 0]
    if sliding[i] == 1.0:
        j0, j1, j2 = z0, z1, z2
    else:
        r0 = tcp[0] - origins[i, 0, 0]
        r1 = tcp[1] - origins[i, 1, 0]
        r2 = tcp[2] - origins[i, 2, 0]
        j0, j1, j2 = z1 * r2 - z2 * r1, z2 * r0 - z0 * r2, z0 * r1 - z1 * r0
    return abs(j0 * force[0] + j1 * force[1] + j2 * force[2])


@njit(inline="always")
def _force_holds(
    rotations: np.ndarray,
    origins: np.ndarray,
    tcp: np.ndarray,
    sliding: np.ndarray,
    force: np.ndarray,
    limit: np.ndarray,
    slack: np.ndarray,
) -> int:
    """Whether the joints hold ``force`` [N] at the TCP (base axes) within ``limit`` [N m | N]:
    tau_i = J_i . force, J_i = z_i x (p_tcp - o_i) (z_i for a prismatic joint). 1 when every
    |tau_i| <= limit_i - slack_i, 0 when some |tau_i| > limit_i + slack_i, else -1 (slack:
    far above the rounding of either this or Pinocchio's -J^T f, so that 1 and 0 are its
    answers too)."""
    answer = 1
    for i in range(len(limit)):
        tau = _force_torque(rotations, origins, tcp, sliding, force, i)
        if tau > limit[i] + slack[i]:
            return 0
        if not tau <= limit[i] - slack[i]:
            answer = -1
    return answer


_STATE = (
    "Tuple((int64, int64, float64))(float64[:], float64[:], float64[:], float64[:],"
    " float64[:], float64[:], float64[:], float64[:], float64[:, :, :], float64[:, :],"
    " int64[:], float64[:, :], float64[:, :], float64[:], float64[:], boolean[:],"
    " float64[:, :], float64[:], int64[:, :], float64)"
)


@njit(_STATE, cache=True)
def state(
    q: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    force: np.ndarray,
    limit: np.ndarray,
    slack: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    carrier: np.ndarray,
    p_local: np.ndarray,
    z_local: np.ndarray,
    half: np.ndarray,
    radius: np.ndarray,
    sphere: np.ndarray,
    obstacle_centres: np.ndarray,
    obstacle_radii: np.ndarray,
    self_pairs: np.ndarray,
    margin: float,
) -> tuple[int, int, float]:
    """A planner state's test at q (n,): (code, pair, value). Codes: 0 valid (within
    [low, high], free as :func:`free_prefix` says it, holding ``force`` as
    :func:`_force_holds` says it); 1 outside the limits; 2 in contact with (pair, value) as
    :func:`sure_contact` settles it; 3 neither free nor settled (for Coal); 4 free, the load
    not settled; 5 free and overloaded. The arguments after ``slack`` as
    :func:`free_prefix`'s."""
    n, n_bodies = len(q), len(carrier)
    for i in range(n):
        if q[i] < low[i] or q[i] > high[i]:
            return 1, -1, 0.0
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    centre, axis = np.empty((n_bodies, 3)), np.empty((n_bodies, 3))
    _chain_at(q, revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
    _poses(rotations, origins, 0, carrier, p_local, z_local, centre, axis)
    if not _free_at(
        centre, axis, half, radius, sphere, obstacle_centres, obstacle_radii, self_pairs, margin
    ):
        pair, value = _contact_at(
            centre, axis, half, radius, sphere, obstacle_centres, obstacle_radii, self_pairs, margin
        )
        return (2, pair, value) if pair >= 0 else (3, -1, 0.0)
    holds = _force_holds(rotations, origins, tcp, sliding, force, limit, slack)
    return (0 if holds == 1 else 5 if holds == 0 else 4), -1, 0.0


@njit(
    "int64(float64[:, :], float64[:], float64[:], float64[:], float64[:], float64[:],"
    " float64[:, :, :], float64[:, :])",
    cache=True,
)
def force_holds_rows(
    Q: np.ndarray,
    force: np.ndarray,
    limit: np.ndarray,
    slack: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
) -> int:
    """:func:`_force_holds` at every configuration of Q (m, n): 1 when it settles that every
    one holds, 0 when it settles that one does not, else -1."""
    n = Q.shape[1]
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    answer = 1
    for k in range(Q.shape[0]):
        _chain_at(Q[k], revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
        holds = _force_holds(rotations, origins, tcp, sliding, force, limit, slack)
        if holds == 0:
            return 0
        if holds < 0:
            answer = -1
    return answer


@njit(inline="always")
def _outside(v: float, low: float, high: float) -> float:
    """``np.maximum(np.maximum(low - v, v - high), 0.0)``."""
    a, b = low - v, v - high
    m = a if a >= b else b
    return m if m >= 0.0 else 0.0


@njit(
    "void(float64[:], float64[:, :, :], float64[:, :], float64[:, :, :], float64[:, :, :],"
    " boolean[:], float64[:], float64[:], float64[:], float64[:], float64[:, :], float64[:],"
    " float64[:])",
    cache=True,
)
def reach_cells(
    half: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    origins: np.ndarray,
    axes: np.ndarray,
    sliding: np.ndarray,
    point: np.ndarray,
    rho: np.ndarray,
    z: np.ndarray,
    r: np.ndarray,
    box: np.ndarray,
    gap: np.ndarray,
    move: np.ndarray,
) -> None:
    """The pieces of the reaching test of :class:`synth.planning.separation.Reach` (the cut in
    joints 1 and 2) for one target (``point`` [m], base frame) at each cell k of half-widths
    ``half`` (2,) around a centre where joint 3's frame is R[:, :, k], p[:, k] and joints 1
    and 2 have origins[j, :, k] and axes[j, :, k] (:meth:`~synth.physics.chain.ChainBatch.
    pose`): gap[k], the target's gap to the workspace bounds of the chain from joint 3 on (rho,
    z, r (2,) and box (2, 3)), and move[k], how far the target can move in joint 3's frame
    over the cell. The numpy expressions' operations in their order."""
    for k in range(gap.shape[0]):
        d0, d1, d2 = point[0] - p[0, k], point[1] - p[1, k], point[2] - p[2, k]
        w0 = R[0, 0, k] * d0 + R[1, 0, k] * d1 + R[2, 0, k] * d2  # the target, joint 3's frame
        w1 = R[0, 1, k] * d0 + R[1, 1, k] * d1 + R[2, 1, k] * d2
        w2 = R[0, 2, k] * d0 + R[1, 2, k] * d1 + R[2, 2, k] * d2
        v0, v1, v2 = (
            point[0] - origins[0, 0, k],
            point[1] - origins[0, 1, k],
            point[2] - origins[0, 2, k],
        )
        if sliding[0]:
            s1 = 1.0
        else:
            along = v0 * axes[0, 0, k] + v1 * axes[0, 1, k] + v2 * axes[0, 2, k]
            e = (v0 * v0 + v1 * v1 + v2 * v2) - along**2
            s1 = math.sqrt(e if e >= 0.0 else 0.0)
        if sliding[1]:
            s2 = 1.0
        else:
            h0 = origins[1, 0, k] - origins[0, 0, k]
            h1 = origins[1, 1, k] - origins[0, 1, k]
            h2 = origins[1, 2, k] - origins[0, 2, k]
            hop = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
            drift = half[0] * (1.0 if sliding[0] else (hop if hop <= s1 else s1))
            t0 = point[0] - origins[1, 0, k]
            t1 = point[1] - origins[1, 1, k]
            t2 = point[2] - origins[1, 2, k]
            s2 = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2) + drift
        move[k] = s1 * half[0] + s2 * half[1]
        a = _outside(math.hypot(w0, w1), rho[0], rho[1])
        b = _outside(w2, z[0], z[1])
        c = _outside(math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), r[0], r[1])
        e0 = _outside(w0, box[0, 0], box[1, 0])
        e1 = _outside(w1, box[0, 1], box[1, 1])
        e2 = _outside(w2, box[0, 2], box[1, 2])
        g = math.sqrt(e0**2 + e1**2 + e2**2)
        m = a if a >= b else b
        m = m if m >= c else c
        gap[k] = m if m >= g else g


@njit(
    "void(float64[:, :], float64[:], float64[:], float64[:], float64[:, :, :], float64[:, :],"
    " float64[:, :])",
    cache=True,
)
def force_torque_rows(
    Q: np.ndarray,
    force: np.ndarray,
    revolute: np.ndarray,
    sliding: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    out: np.ndarray,
) -> None:
    """out[k, i] = |tau_i| (:func:`_force_torque`) at every configuration Q[k] (m, n) of one
    chain (R, p as :func:`_chain_at`'s)."""
    n = Q.shape[1]
    rotations, origins, tcp, frame, turned = _chain_scratch(n)
    for k in range(Q.shape[0]):
        _chain_at(Q[k], revolute, sliding, R, p, rotations, origins, tcp, frame, turned)
        for i in range(n):
            out[k, i] = _force_torque(rotations, origins, tcp, sliding, force, i)
