"""Mesh vertices (STL, VRML point sets) and the cylinders that enclose them.

synth's collision model is made of cylinders (``modules_urdf/README.md``), so an imported mesh
becomes cylinders that contain it: one per convex piece of a VRML convex decomposition (one
``Shape`` each, as Timor's ``convexDecompose/*.wrl`` files hold), one for an STL mesh. A
cylinder is convex, so a cylinder that holds every vertex of a piece holds the piece's convex
hull, and with it the piece: the collision model stays conservative (it may report contacts
the mesh would not have, never miss one).
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAX_MESH_BYTES = 64 << 20  # 64 MiB; IMPROV's largest STL is 1.4 MB
_POINTS = re.compile(rb"point\s*\[([^\]]*)\]")


class MeshReadError(ValueError):
    """A mesh file cannot be read (the importer names the module and field)."""


@dataclass(frozen=True)
class EnclosingCylinder:
    """A cylinder that contains a set of points.

    Attributes:
        T_frame_cylinder: 4x4 pose of the cylinder (centre, axis z) in the points' frame.
        radius: [m].
        length: [m].
    """

    T_frame_cylinder: np.ndarray
    radius: float
    length: float


def mesh_pieces(path: Path) -> list[np.ndarray]:
    """The vertex sets of a mesh file [file units], one per convex piece: each ``point [...]``
    set of a VRML file, or all vertices of an STL file (binary or ASCII).

    Raises:
        MeshReadError: Missing, too large, of another format or without vertices.
    """
    try:
        size = path.stat().st_size
    except OSError as e:
        raise MeshReadError(f"cannot read {path}: {e.strerror}") from e
    if size > MAX_MESH_BYTES:
        raise MeshReadError(f"{path} is {size} bytes; at most {MAX_MESH_BYTES} are read")
    data = path.read_bytes()
    suffix = path.suffix.lower()
    if suffix == ".wrl":
        pieces = [_floats(m.group(1)).reshape(-1, 3) for m in _POINTS.finditer(data)]
    elif suffix == ".stl":
        pieces = [_stl(data, path)]
    else:
        raise MeshReadError(f"{path}: mesh format {suffix or '(none)'}; readable: .stl, .wrl")
    pieces = [p for p in pieces if len(p)]
    if not pieces:
        raise MeshReadError(f"{path}: no vertices")
    return pieces


def _floats(text: bytes) -> np.ndarray:
    values = re.split(rb"[\s,]+", text.strip())
    try:
        numbers = np.array([float(v) for v in values if v], dtype=float)
    except ValueError as e:
        raise MeshReadError(f"a VRML point set holds a non-number ({e})") from e
    if len(numbers) % 3:
        raise MeshReadError("a VRML point set's length is not a multiple of 3")
    return numbers


def _stl(data: bytes, path: Path) -> np.ndarray:
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * count:
            records = np.frombuffer(
                data,
                dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                count=count,
                offset=84,
            )
            return records["v"].reshape(-1, 3).astype(float)
    if data.lstrip().startswith(b"solid"):
        found = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
        try:
            return np.array(found, dtype=float).reshape(-1, 3)
        except ValueError as e:
            raise MeshReadError(f"{path}: an ASCII STL vertex is not a number") from e
    raise MeshReadError(f"{path}: neither a binary nor an ASCII STL file")


def enclosing_cylinder(points: np.ndarray) -> EnclosingCylinder:
    """The smallest-volume cylinder, among those along the points' principal axes and the
    frame's axes, that contains every point (its circle: the smallest enclosing circle of
    the projected points)."""
    P = np.asarray(points, dtype=float)
    centred = P - P.mean(axis=0)
    _, _, Vt = np.linalg.svd(centred, full_matrices=False)
    axes = [*Vt, *np.eye(3)]
    best: EnclosingCylinder | None = None
    for axis in axes:
        a = axis / np.linalg.norm(axis)
        u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(a, u)
        t = P @ a
        centre2, radius = _enclosing_circle(np.stack([P @ u, P @ v], axis=1))
        length = max(float(t.max() - t.min()), 1e-6)
        if best is None or radius * radius * length < best.radius**2 * best.length:
            T = np.eye(4)
            T[:3, :3] = np.stack([u, v, a], axis=1)
            T[:3, 3] = centre2[0] * u + centre2[1] * v + 0.5 * (t.max() + t.min()) * a
            best = EnclosingCylinder(T, radius, length)
    assert best is not None
    return best


def _enclosing_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the smallest circle containing 2-D points (Welzl's algorithm,
    iterative, on a fixed shuffle), widened by 1e-9 relative for rounding."""
    unique = np.unique(np.round(points, 12), axis=0)
    order = np.random.default_rng(0).permutation(len(unique))
    pts = unique[order]
    centre, r = pts[0], 0.0
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - centre) <= r * (1 + 1e-12):
            continue
        centre, r = pts[i], 0.0
        for j in range(i):
            if np.linalg.norm(pts[j] - centre) <= r * (1 + 1e-12):
                continue
            centre = (pts[i] + pts[j]) / 2
            r = float(np.linalg.norm(pts[i] - centre))
            for k in range(j):
                if np.linalg.norm(pts[k] - centre) <= r * (1 + 1e-12):
                    continue
                centre, r = _circumcircle(pts[i], pts[j], pts[k])
    r = max(float(np.linalg.norm(points - centre, axis=1).max()), r) * (1 + 1e-9)
    return centre, max(r, 1e-6)


def _circumcircle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    d = 2 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    if abs(d) < 1e-18:  # collinear: the circle on the farthest pair
        pairs = [(a, b), (a, c), (b, c)]
        p, q = max(pairs, key=lambda pq: float(np.linalg.norm(pq[0] - pq[1])))
        return (p + q) / 2, float(np.linalg.norm(p - q)) / 2
    sa, sb, sc = a @ a, b @ b, c @ c
    ux = (sa * (b[1] - c[1]) + sb * (c[1] - a[1]) + sc * (a[1] - b[1])) / d
    uy = (sa * (c[0] - b[0]) + sb * (a[0] - c[0]) + sc * (b[0] - a[0])) / d
    centre = np.array([ux, uy])
    return centre, float(np.linalg.norm(a - centre))
