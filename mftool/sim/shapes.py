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
# A hole through a tube's or ring's wall: (centre angle deg about +z from +x, half width deg, z_lo, z_hi).
Window = tuple[float, float, float, float]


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


def _oriented(v: np.ndarray, quads: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Two triangles per quad (Q, 4) of vertex indices, wound so each faces along ``normals`` (Q, 3)."""
    p0, p1, p2 = v[quads[:, 0]], v[quads[:, 1]], v[quads[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), normals) < 0
    quads = np.where(flip[:, None], quads[:, ::-1], quads)
    return np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)


def in_window(angles: np.ndarray, window: Window | None) -> np.ndarray:
    """Which angles (rad) lie inside the window's angular span."""
    if window is None:
        return np.zeros(np.shape(angles), bool)
    centre, half_width = math.radians(window[0]), math.radians(window[1])
    return np.abs((np.asarray(angles) - centre + np.pi) % (2 * np.pi) - np.pi) < half_width


def tube_mesh(
    outer_radius: float,
    wall: float,
    half_height: float,
    has_bottom: float = 1.0,
    window: Window | None = None,
) -> Mesh:
    """Hollow shell along z, open at +z: outer and inner walls, rim, and a bottom (or a lower rim).

    ``window`` (centre_deg, half_width_deg, z_lo, z_hi) cuts a hole through the wall (a spout's inlet),
    closed off by its sill, lintel and jambs so the mesh stays watertight."""
    r_in = outer_radius - wall
    n = segments(outer_radius)
    z_floor = -half_height + wall if has_bottom else -half_height
    mid = window[2:] if window is not None else ()
    z_out = np.array([-half_height, *mid, half_height])
    z_in = np.array([z_floor, *mid, half_height])
    K = len(z_out)
    a = 2 * np.pi * np.arange(n) / n
    c, s = np.cos(a), np.sin(a)
    # Vertex grids: outer (j, k) then inner (j, k), flattened; j around, k up.
    outer = np.stack([np.repeat(outer_radius * c, K), np.repeat(outer_radius * s, K), np.tile(z_out, n)], 1)
    inner = np.stack([np.repeat(r_in * c, K), np.repeat(r_in * s, K), np.tile(z_in, n)], 1)
    v = np.concatenate([outer, inner])

    def o(j, k):
        return (np.asarray(j) % n) * K + k

    def i(j, k):
        return n * K + (np.asarray(j) % n) * K + k

    j = np.arange(n)
    radial = np.stack([np.cos(a + np.pi / n), np.sin(a + np.pi / n), np.zeros(n)], 1)
    hole = in_window(a + np.pi / n, window)
    quads, normals = [], []
    for k in range(K - 1):
        keep = ~hole if (window is not None and k == 1) else np.ones(n, bool)
        quads += [np.stack([o(j, k), o(j + 1, k), o(j + 1, k + 1), o(j, k + 1)], 1)[keep]]
        quads += [np.stack([i(j, k), i(j + 1, k), i(j + 1, k + 1), i(j, k + 1)], 1)[keep]]
        normals += [radial[keep], -radial[keep]]
    up = np.tile([0.0, 0.0, 1.0], (n, 1))
    quads.append(np.stack([i(j, K - 1), o(j, K - 1), o(j + 1, K - 1), i(j + 1, K - 1)], 1))
    normals.append(up)
    if window is not None:  # sill (faces up into the hole), lintel (faces down), and the two jambs
        jh = j[hole]
        quads += [
            np.stack([i(jh, 1), o(jh, 1), o(jh + 1, 1), i(jh + 1, 1)], 1),
            np.stack([i(jh, 2), o(jh, 2), o(jh + 1, 2), i(jh + 1, 2)], 1),
        ]
        normals += [up[hole], -up[hole]]
        starts, ends = j[hole & ~np.roll(hole, 1)], j[hole & ~np.roll(hole, -1)] + 1
        for js, sign in ((starts, 1.0), (ends, -1.0)):
            quads.append(np.stack([i(js, 1), o(js, 1), o(js, 2), i(js, 2)], 1))
            normals.append(sign * np.stack([-np.sin(a[js % n]), np.cos(a[js % n]), np.zeros(len(js))], 1))
    if not has_bottom:
        quads.append(np.stack([i(j, 0), o(j, 0), o(j + 1, 0), i(j + 1, 0)], 1))
        normals.append(-up)
    faces = _oriented(v, np.concatenate(quads), np.concatenate(normals))
    if not has_bottom:
        return v, faces
    centre = len(v)
    fan_out = np.stack([np.full(n, centre), o(j + 1, 0), o(j, 0)], 1)
    fan_in = np.stack([np.full(n, centre + 1), i(j, 0), i(j + 1, 0)], 1)
    v = np.concatenate([v, [[0.0, 0.0, -half_height], [0.0, 0.0, z_floor]]])
    return v, np.concatenate([faces, fan_out, fan_in]).astype(np.int32)


def ring_mesh(outer_radius: float, wall: float, half_height: float, window: Window | None = None) -> Mesh:
    """Open ring (a tube without a bottom)."""
    return tube_mesh(outer_radius, wall, half_height, 0.0, window)


def mesh(shape: str, size: tuple[float, ...], window: Window | None = None) -> Mesh:
    """Render mesh of one primitive in its own frame (``window``: tubes and rings only)."""
    if shape in ("tube", "ring"):
        return tube_mesh(*size, window=window) if shape == "tube" else ring_mesh(*size, window=window)
    builders = {"box": box_mesh, "cylinder": cylinder_mesh, "capsule": capsule_mesh, "sphere": sphere_mesh}
    return builders[shape](*size)


def shell_boxes(
    outer_radius: float, wall: float, half_height: float, has_bottom: float, window: Window | None = None
) -> list[tuple[str, tuple[float, ...], np.ndarray]]:
    """A hollow shell for physics: a ring of boxes around z (their outer faces tangent to the outer
    radius, overlapping inside so no gap opens) plus a bottom cylinder. Returns (shape, size, T_part_from_geom).

    Boxes that lie wholly inside ``window`` keep only their parts below z_lo and above z_hi, so the physical
    hole is never wider than the rendered one."""
    n = segments(outer_radius, edge_m=0.012, lo=12, hi=32) * (
        1 if window is None else 3
    )  # finer around a hole
    half_chord = outer_radius * math.tan(math.pi / n)
    narrowed = None if window is None else (window[0], window[1] - 180.0 / n, window[2], window[3])
    geoms = []
    for k in range(n):
        a = 2 * math.pi * k / n
        R = so3.exp(np.array([0.0, 0.0, a]))
        c = (outer_radius - wall / 2) * np.array([math.cos(a), math.sin(a), 0.0])
        spans = [(-half_height, half_height)]
        if narrowed is not None and in_window(np.array(a), narrowed):
            spans = [(-half_height, narrowed[2]), (narrowed[3], half_height)]
        for z0, z1 in spans:
            if z1 - z0 > 1e-6:
                T = se3.make(R, c + np.array([0.0, 0.0, (z0 + z1) / 2]))
                geoms.append(("box", (wall / 2, half_chord, (z1 - z0) / 2), T))
    if has_bottom:
        T = se3.make(np.eye(3), np.array([0.0, 0.0, -half_height + wall / 2]))
        geoms.append(("cylinder", (outer_radius - wall / 2, wall / 2), T))
    return geoms


def compound(
    shape: str, size: tuple[float, ...], window: Window | None = None
) -> list[tuple[str, tuple[float, ...], np.ndarray]]:
    """Physics geoms of one primitive: itself, or a box ring for tubes and rings."""
    if shape == "tube":
        return shell_boxes(*size, window=window)
    if shape == "ring":
        return shell_boxes(*size, 0.0, window=window)
    return [(shape, tuple(size), np.eye(4))]
