"""Primitive shapes in their own frame: triangle meshes for rendering and box compounds for physics.

Every primitive is centred at its frame's origin; cylinders, capsules, tubes and rings run along +z.
Sizes follow the part convention of :mod:`mftool.sim.assets`:

- ``box`` (hx, hy, hz) half extents
- ``cylinder`` (radius, half_length), ``capsule`` (radius, half_length of the straight section)
- ``sphere`` (radius,)
- ``tube`` (outer_radius, wall, half_height, has_bottom 0/1): a hollow shell, open at +z; the bottom, when
  present, fills z in [-half_height, -half_height + wall]
- ``ring`` (outer_radius, wall, half_height): a tube without a bottom

Meshes are (V, 3) float64 vertices and (F, 3) int32 faces, counter-clockwise seen from outside. Physics
compounds are lists of ``(shape, size, T_part_from_geom)`` in MuJoCo's size convention.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from mftool.geometry import se3, so3

SHAPES = ("box", "cylinder", "capsule", "sphere", "tube", "ring")
SIZE_ARITY = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1, "tube": 4, "ring": 3}

Mesh = tuple[np.ndarray, np.ndarray]


def segments(radius: float, *, edge_m: float = 0.004, lo: int = 16, hi: int = 64) -> int:
    """Number of sides for a circle of ``radius`` metres: edges of about ``edge_m``, a multiple of 4."""
    n = math.ceil(2 * math.pi * radius / edge_m)
    return int(min(hi, max(lo, 4 * math.ceil(n / 4))))


def _circle(radius: float, z: float, n: int) -> np.ndarray:
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1)


def _join(pieces: list[Mesh]) -> Mesh:
    verts, faces, offset = [], [], 0
    for v, f in pieces:
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(verts).astype(np.float64), np.concatenate(faces).astype(np.int32)


def _band(ring_a: np.ndarray, ring_b: np.ndarray, *, outward: bool) -> Mesh:
    """Quads between two closed rings of n points (a below b); normals point away from the axis if outward."""
    n = len(ring_a)
    i = np.arange(n)
    j = (i + 1) % n
    a0, a1, b0, b1 = i, j, i + n, j + n
    if outward:
        f = np.concatenate([np.stack([a0, a1, b1], 1), np.stack([a0, b1, b0], 1)])
    else:
        f = np.concatenate([np.stack([a0, b1, a1], 1), np.stack([a0, b0, b1], 1)])
    return np.concatenate([ring_a, ring_b]), f


def _fan(ring: np.ndarray, apex: np.ndarray, *, up: bool) -> Mesh:
    """Triangles from a closed ring to one apex point; ``up``: normals toward +z."""
    n = len(ring)
    i = np.arange(n)
    j = (i + 1) % n
    c = np.full(n, n)
    f = np.stack([c, i, j], 1) if up else np.stack([c, j, i], 1)
    return np.concatenate([ring, apex[None]]), f


def _disc(radius: float, z: float, n: int, *, up: bool) -> Mesh:
    return _fan(_circle(radius, z, n), np.array([0.0, 0.0, z]), up=up)


def _annulus(r_out: float, r_in: float, z: float, n: int, *, up: bool) -> Mesh:
    v, f = _band(_circle(r_in, z, n), _circle(r_out, z, n), outward=True)
    return (v, f[:, ::-1]) if up else (v, f)


def box_mesh(hx: float, hy: float, hz: float) -> Mesh:
    """Box of half extents (hx, hy, hz): 8 vertices, 12 triangles."""
    v = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return v, np.array(f, dtype=np.int32)


def cylinder_mesh(radius: float, half_length: float) -> Mesh:
    """Closed cylinder along z."""
    n = segments(radius)
    side = _band(_circle(radius, -half_length, n), _circle(radius, half_length, n), outward=True)
    return _join([side, _disc(radius, half_length, n, up=True), _disc(radius, -half_length, n, up=False)])


def capsule_mesh(radius: float, half_length: float) -> Mesh:
    """Capsule along z: a cylinder of ``half_length`` closed by two hemispheres."""
    n = segments(radius)
    rows = max(4, n // 4)
    lat = np.linspace(0, np.pi / 2, rows + 1)[1:-1]
    profile = [(-half_length, -t) for t in lat[::-1]] + [(-half_length, 0.0)]
    if half_length > 0:
        profile.append((half_length, 0.0))
    profile += [(half_length, t) for t in lat]
    rings = [_circle(radius * math.cos(t), z + radius * math.sin(t), n) for z, t in profile]
    pieces = [_band(a, b, outward=True) for a, b in itertools.pairwise(rings)]
    pieces.append(_fan(rings[-1], np.array([0.0, 0.0, half_length + radius]), up=True))
    pieces.append(_fan(rings[0], np.array([0.0, 0.0, -half_length - radius]), up=False))
    return _join(pieces)


def sphere_mesh(radius: float) -> Mesh:
    """UV sphere."""
    return capsule_mesh(radius, 0.0)


def tube_mesh(outer_radius: float, wall: float, half_height: float, has_bottom: float = 1.0) -> Mesh:
    """Hollow shell along z, open at +z: outer and inner walls, rim, and a bottom (or a lower rim)."""
    r_in = outer_radius - wall
    n = segments(outer_radius)
    z_floor = -half_height + wall if has_bottom else -half_height
    pieces = [
        _band(_circle(outer_radius, -half_height, n), _circle(outer_radius, half_height, n), outward=True),
        _band(_circle(r_in, z_floor, n), _circle(r_in, half_height, n), outward=False),
        _annulus(outer_radius, r_in, half_height, n, up=True),
    ]
    if has_bottom:
        pieces += [_disc(outer_radius, -half_height, n, up=False), _disc(r_in, z_floor, n, up=True)]
    else:
        pieces.append(_annulus(outer_radius, r_in, -half_height, n, up=False))
    return _join(pieces)


def ring_mesh(outer_radius: float, wall: float, half_height: float) -> Mesh:
    """Open ring (a tube without a bottom)."""
    return tube_mesh(outer_radius, wall, half_height, 0.0)


def mesh(shape: str, size: tuple[float, ...]) -> Mesh:
    """Render mesh of one primitive in its own frame."""
    builders = {
        "box": box_mesh,
        "cylinder": cylinder_mesh,
        "capsule": capsule_mesh,
        "sphere": sphere_mesh,
        "tube": tube_mesh,
        "ring": ring_mesh,
    }
    return builders[shape](*size)


def shell_boxes(
    outer_radius: float, wall: float, half_height: float, has_bottom: float
) -> list[tuple[str, tuple[float, ...], np.ndarray]]:
    """A hollow shell for physics: a ring of boxes around z (their outer faces tangent to the outer
    radius, overlapping inside so no gap opens) plus a bottom cylinder. Returns (shape, size, T_part_from_geom).
    """
    n = segments(outer_radius, edge_m=0.012, lo=12, hi=32)
    half_chord = outer_radius * math.tan(math.pi / n)
    geoms = []
    for k in range(n):
        a = 2 * math.pi * k / n
        R = so3.exp(np.array([0.0, 0.0, a]))
        c = (outer_radius - wall / 2) * np.array([math.cos(a), math.sin(a), 0.0])
        geoms.append(("box", (wall / 2, half_chord, half_height), se3.make(R, c)))
    if has_bottom:
        T = se3.make(np.eye(3), np.array([0.0, 0.0, -half_height + wall / 2]))
        geoms.append(("cylinder", (outer_radius - wall / 2, wall / 2), T))
    return geoms


def compound(shape: str, size: tuple[float, ...]) -> list[tuple[str, tuple[float, ...], np.ndarray]]:
    """Physics geoms of one primitive: itself, or a box ring for tubes and rings."""
    if shape == "tube":
        return shell_boxes(*size)
    if shape == "ring":
        return shell_boxes(*size, 0.0)
    return [(shape, tuple(size), np.eye(4))]
