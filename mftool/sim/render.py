"""CPU RGB-D rendering by ray casting (Open3D RaycastingScene): colour, z-depth and instance masks.

Shading is Lambert with an ambient term and hard shadows from one :class:`Light` (direction, intensity,
ambient share, colour temperature), plus a Blinn-Phong highlight on glossy materials. Shading normals are
smooth: each face's corner normals (:func:`corner_normals`, hard where faces meet at more than
``CREASE_DEG``) are blended by the hit's barycentric coordinates, so capsules, cylinders and spheres look
round and boxes keep their edges. A mesh's colour is its per-face ``face_rgb`` or, where a part has a
textured surface (:mod:`mftool.sim.materials`), that texture sampled at the hit point in the part's frame;
its infrared return is ``face_ir``. An optional table (a slab with its top at z = 0 of the world frame) is
bare wood or a cloth (:class:`Table`); rays that hit nothing see a plain room (a grey floor ``ROOM_FLOOR_M``
below the table top, a wall ``ROOM_WALL_M`` ahead of the camera) and have depth 0, as beyond a depth
camera's range. Everything is deterministic: no randomness here (sensor noise lives in
:mod:`mftool.sim.noise`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import cv2
import numpy as np
import open3d as o3d

from mftool.geometry import se3

_WOOD_RGB = (0.78, 0.62, 0.45)
_EDGE_RGB = np.array([0.55, 0.42, 0.30], dtype=np.float32)
_WALL_RGB = np.array([0.80, 0.79, 0.74], dtype=np.float32)
_FLOOR_RGB = np.array([0.36, 0.35, 0.36], dtype=np.float32)
_LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)
_GREY = np.full(3, 1.0 / 3.0, dtype=np.float32)
#: The room seen where rays miss everything: floor height below the table top, wall distance ahead (m).
ROOM_FLOOR_M = -0.75
ROOM_WALL_M = 2.5
#: Faces meeting at more than this angle keep a hard edge (a box's faces); below it normals are blended.
CREASE_DEG = 50.0
_WELD_M = 1e-5  # vertices closer than this are one point when blending normals (capsule rings, seams)
_TEXTURE_M = 1.6  # side of the square table texture tile, metres
_TEXTURE_PX = 1024


class MeshLike(Protocol):
    """What render() needs of a mesh (mftool.sim.assets.RenderMesh satisfies it)."""

    vertices: np.ndarray  # (V, 3) float, object frame
    faces: np.ndarray  # (F, 3) int
    face_rgb: np.ndarray  # (F, 3) uint8
    face_ir: np.ndarray | None  # (F,) float32 infrared return in [0, 1]; None: the grey of face_rgb
    # Optional ``surfaces`` (per part, indexed by ``face_part``: mftool.sim.materials.Surface or None) and
    # ``face_part`` (F,) texture a mesh per pixel; meshes without them show ``face_rgb``.


TABLE_SURFACES = ("wood", "plain", "checked", "striped")
#: The share of a light's colour cast left after the camera's automatic white balance.
WHITE_BALANCE_RESIDUAL = 0.3


@dataclass(frozen=True)
class Table:
    """A table slab whose top is the plane z = 0 of the world frame, in metres, and what covers it:
    ``surface`` one of ``TABLE_SURFACES`` (bare wood or a cloth), in colour ``rgb`` and, for checks and
    stripes, ``rgb2``, repeating every ``period_m``; ``ir`` the top's infrared return (None: its grey)."""

    x_range_m: tuple[float, float] = (-0.42, 0.42)
    y_range_m: tuple[float, float] = (-0.36, 0.42)
    thickness_m: float = 0.03
    surface: str = "wood"
    rgb: tuple[float, float, float] = _WOOD_RGB
    rgb2: tuple[float, float, float] = (0.95, 0.95, 0.92)
    period_m: float = 0.05
    ir: float | None = None

    def __post_init__(self) -> None:
        if self.surface not in TABLE_SURFACES:
            raise ValueError(f"table surface {self.surface!r}: expected one of {', '.join(TABLE_SURFACES)}")


@dataclass(frozen=True)
class Light:
    """One distant light: ``direction`` toward it in the world frame (any length), the ``intensity`` of its
    direct (Lambert) share and the ``ambient`` share, and a colour temperature in kelvin (6500 white, lower
    warmer) that tints both."""

    direction: tuple[float, float, float] = (0.35, -0.45, 1.0)
    intensity: float = 0.62
    ambient: float = 0.38
    colour_temperature_k: float = 6500.0

    def unit(self) -> np.ndarray:
        """(3,) float32 unit direction toward the light."""
        d = np.asarray(self.direction, dtype=np.float64)
        return (d / np.linalg.norm(d)).astype(np.float32)

    def tint(self) -> np.ndarray:
        """(3,) float32 RGB gain of the colour temperature as the camera records it: its white balance
        removes most of the cast, ``WHITE_BALANCE_RESIDUAL`` of it remains (1 at 6500 K, luminance 1)."""
        rgb = _blackbody_rgb(self.colour_temperature_k) / _blackbody_rgb(6500.0)
        rgb = 1.0 + WHITE_BALANCE_RESIDUAL * (rgb / (rgb @ _LUMA) - 1.0)
        return (rgb / (rgb @ _LUMA)).astype(np.float32)


def _blackbody_rgb(kelvin: float) -> np.ndarray:
    """(3,) approximate sRGB of a black body at ``kelvin`` (Tanner Helland's fit, 1000-40000 K)."""
    t = float(np.clip(kelvin, 1000.0, 40000.0)) / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    return np.clip(np.array([r, g, b]), 1.0, 255.0)


@dataclass(frozen=True)
class Frame:
    """One rendered RGB-D frame.

    ``rgb`` (H, W, 3) uint8; ``depth_m`` (H, W) float32 z-depth in metres, 0 where no surface was hit;
    ``instance`` (H, W) int32, -1 for background (table, room) else the index into the mesh list;
    ``albedo`` (H, W) float32 visible surface brightness in [0, 1] before shading;
    ``ir`` (H, W) float32 the surface's infrared return in [0, 1] (what a time-of-flight camera sees: dark or
    specular materials return little), 0 where nothing was hit;
    ``cos_incidence`` (H, W) float32 |cos| of the angle between the ray and the surface normal (0 = grazing).
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    instance: np.ndarray
    albedo: np.ndarray
    ir: np.ndarray
    cos_incidence: np.ndarray


@lru_cache(maxsize=1)
def _wood_texture() -> np.ndarray:
    """(N, N) float32 brightness in about [0.8, 1.1]: grain stripes along x, knots of low-frequency noise."""
    rng = np.random.default_rng(20251)
    n = _TEXTURE_PX
    low = cv2.resize(rng.normal(size=(8, 8)).astype(np.float32), (n, n), interpolation=cv2.INTER_CUBIC)
    mid = cv2.resize(rng.normal(size=(64, 16)).astype(np.float32), (n, n), interpolation=cv2.INTER_CUBIC)
    fine = rng.normal(size=(n, n)).astype(np.float32)
    y = np.linspace(0.0, _TEXTURE_M, n, endpoint=False, dtype=np.float32)[:, None]
    grain = np.sin(2 * np.pi * (y * 22.0 + 0.6 * low + 0.15 * mid))
    tex = 0.95 + 0.05 * grain + 0.04 * low + 0.02 * cv2.GaussianBlur(fine, (0, 0), 1.0)
    # Planks 0.2 m wide, separated by thin dark seams, each a little lighter or darker.
    plank = np.floor(y[:, 0] / 0.2).astype(int)
    tex *= (1.0 + 0.05 * rng.normal(size=plank.max() + 1)[plank])[:, None]
    tex[(y[:, 0] % 0.2) < 0.002] *= 0.7
    return tex.astype(np.float32)


def corner_normals(vertices: np.ndarray, faces: np.ndarray, crease_deg: float = CREASE_DEG) -> np.ndarray:
    """Unit shading normals (F, 3, 3) float32 at the three corners of each face of ``vertices`` (V, 3),
    ``faces`` (F, 3): at each corner the area-weighted mean of the normals of the faces sharing that point
    (vertices welded by position) whose normal lies within ``crease_deg`` of this face's, so curved
    surfaces shade smoothly and creases stay sharp.

    Points whose faces all lie within ``crease_deg / 2`` of their mean take that mean directly (any two of
    them are within ``crease_deg``); only the others (a box's corners, a rim) compare faces pairwise."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # (F, 3), length = 2 area
    unit = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    q = np.round(v / _WELD_M).astype(np.int64) + (1 << 20)
    _, point = np.unique((q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2], return_inverse=True)
    corner_point = point[f].reshape(-1)  # (3F,)
    corner_face = np.repeat(np.arange(len(f)), 3)
    n_points = int(corner_point.max()) + 1
    mean = np.stack([np.bincount(corner_point, fn[corner_face, c], n_points) for c in range(3)], axis=1)
    mean /= np.maximum(np.linalg.norm(mean, axis=1, keepdims=True), 1e-30)
    cos_dev = np.einsum("ij,ij->i", unit[corner_face], mean[corner_point])
    creased = np.bincount(corner_point, cos_dev < np.cos(np.radians(crease_deg / 2)), n_points) > 0
    out = mean[corner_point]
    # Pairwise at the creased points: every pair (a, b) of corners at one point, b running over a's group.
    hard = np.flatnonzero(creased[corner_point])
    order = hard[np.argsort(corner_point[hard], kind="stable")]
    sorted_point = corner_point[order]
    starts = np.flatnonzero(np.r_[True, sorted_point[1:] != sorted_point[:-1]]) if len(order) else order
    counts = np.diff(np.r_[starts, len(order)])
    group = np.repeat(np.arange(len(starts)), counts)
    k = counts[group]
    a = np.repeat(np.arange(len(order)), k)
    b = starts[group[a]] + np.arange(len(a)) - np.repeat(np.cumsum(k) - k, k)
    fa, fb = corner_face[order[a]], corner_face[order[b]]
    keep = np.einsum("ij,ij->i", unit[fa], unit[fb]) >= np.cos(np.radians(crease_deg))
    w = fn[fb] * keep[:, None]
    acc = np.stack([np.bincount(a, weights=w[:, c], minlength=len(order)) for c in range(3)], axis=1)
    out[order] = acc / np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-30)
    return out.reshape(-1, 3, 3).astype(np.float32)


_CORNER_NORMALS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _mesh_corner_normals(mesh: MeshLike) -> np.ndarray:
    """corner_normals of ``mesh``, computed once per mesh object (meshes reused across frames hit the cache)."""
    try:
        return _CORNER_NORMALS[mesh]
    except (KeyError, TypeError):
        pass
    cn = corner_normals(mesh.vertices, mesh.faces)
    try:
        _CORNER_NORMALS[mesh] = cn
    except TypeError:  # not weak-referenceable: compute every time
        pass
    return cn


@lru_cache(maxsize=1)
def _cloth_texture() -> np.ndarray:
    """(N, N) float32 brightness about 1: soft creases (low-frequency noise) and a fine weave speckle."""
    rng = np.random.default_rng(20252)
    n = _TEXTURE_PX
    creases = cv2.resize(rng.normal(size=(10, 10)).astype(np.float32), (n, n), interpolation=cv2.INTER_CUBIC)
    weave = cv2.GaussianBlur(rng.normal(size=(n, n)).astype(np.float32), (0, 0), 0.8)
    return (1.0 + 0.04 * creases + 0.05 * weave).astype(np.float32)


def _table_mesh(table: Table) -> tuple[np.ndarray, np.ndarray]:
    (x0, x1), (y0, y1), h = table.x_range_m, table.y_range_m, table.thickness_m
    v = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (-h, 0.0)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return v, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.uint32)


@dataclass(frozen=True)
class _Camera:
    """Per-camera constants: rays (H * W, 6) float32 [origin, direction] with unit camera-z, the
    directions alone (H * W, 3), their lengths (H * W,), the background albedo (H * W, 3): the wood of
    the table top where a ray meets it, the room elsewhere (meshes are drawn over it), and where each ray
    meets the table plane z = 0 (H * W, 2); ``background_ir`` (H * W,) the infrared return there."""

    rays: np.ndarray
    dirs: np.ndarray
    dir_len: np.ndarray
    background: np.ndarray
    background_ir: np.ndarray
    table_xy: np.ndarray


@lru_cache(maxsize=4)
def _camera(K_bytes: bytes, T_bytes: bytes, width: int, height: int, table: Table | None) -> _Camera:
    K = np.frombuffer(K_bytes, dtype=np.float64).reshape(3, 3)
    T = np.frombuffer(T_bytes, dtype=np.float64).reshape(4, 4)
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        o3d.core.Tensor(K.copy()), o3d.core.Tensor(T.copy()), width, height
    )
    r = rays.numpy().reshape(-1, 6)
    dirs = np.ascontiguousarray(r[:, 3:6])
    dir_len = np.sqrt(np.einsum("ij,ij->i", dirs, dirs))
    up = dirs[:, 2] / dir_len
    bg = _WALL_RGB * (np.float32(0.85) + np.float32(0.15) * np.clip(up, 0, 1))[:, None]
    # The floor, ROOM_FLOOR_M below the table, meets a wall ROOM_WALL_M ahead of the camera.
    fwd = np.linalg.inv(T)[:3, 2] * [1.0, 1.0, 0.0]
    fwd /= max(np.linalg.norm(fwd), 1e-9)  # a camera looking straight down sees only floor
    with np.errstate(divide="ignore", invalid="ignore"):
        s_floor = (ROOM_FLOOR_M - r[:, 2]) / dirs[:, 2]
    ahead = (s_floor[:, None] * dirs) @ fwd
    bg[(s_floor > 0) & (ahead < ROOM_WALL_M)] = _FLOOR_RGB
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -r[:, 2] / dirs[:, 2]
    xy = (r[:, :2] + s[:, None] * dirs[:, :2]).astype(np.float32)
    if table is not None:
        (x0, x1), (y0, y1) = table.x_range_m, table.y_range_m
        top = np.flatnonzero(
            (s > 0) & (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        )
        bg[top] = _table_albedo(table, xy[top])
    bg_ir = bg @ _GREY
    if table is not None and table.ir is not None:
        bg_ir[top] = table.ir
    for a in (r, dirs, dir_len, bg, bg_ir, xy):
        a.flags.writeable = False
    return _Camera(r, dirs, dir_len, bg, bg_ir, xy)


def _table_albedo(table: Table, xy: np.ndarray) -> np.ndarray:
    """(N, 3) float32 albedo of the table top at points ``xy`` (N, 2) of the plane z = 0: planked wood, or a
    cloth's weave (a 1 mm thread pattern, soft creases) under its pattern."""
    rgb, rgb2 = np.array(table.rgb, np.float32), np.array(table.rgb2, np.float32)
    ij = np.floor(xy * (_TEXTURE_PX / _TEXTURE_M)).astype(np.int64) % _TEXTURE_PX
    if table.surface == "wood":
        return rgb * _wood_texture()[ij[:, 1], ij[:, 0], None]
    # Cloth: soft creases and a fine weave noise (the threads themselves are below a pixel).
    gain = _cloth_texture()[ij[:, 1], ij[:, 0], None]
    phase = np.floor(xy / np.float32(table.period_m)).astype(np.int64) % 2
    if table.surface == "plain":
        share = np.ones(len(xy), np.float32)
    elif table.surface == "striped":
        share = phase[:, 1].astype(np.float32)
    else:  # checked, as gingham: where the stripes of both directions cross the colour is full
        share = (phase[:, 0] + phase[:, 1]).astype(np.float32) / 2
    return (rgb2 + share[:, None] * (rgb - rgb2)) * gain


def _shadow_box(v_world: np.ndarray, light_dir: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (lo, hi) xy box on the table plane that holds the shadow of points ``v_world`` (V, 3): their
    projection along the unit ``light_dir`` (3,) onto z = 0, widened by 1 cm."""
    z = np.maximum(v_world[:, 2], 0.0)
    xy = v_world[:, :2] - z[:, None] * (light_dir[:2] / max(light_dir[2], 1e-3))
    return xy.min(axis=0) - 0.01, xy.max(axis=0) + 0.01


@dataclass
class _Surfaces:
    """Per-pixel outputs of the mesh pass over the selected pixels: shading normals (N, 3), albedo (N, 3),
    infrared return (N,), highlight strength (N,) and exponent (N,)."""

    normal: np.ndarray
    albedo: np.ndarray
    ir: np.ndarray
    specular: np.ndarray
    shininess: np.ndarray


def _shade_mesh(
    mesh: MeshLike, T: np.ndarray, face: np.ndarray, uv: np.ndarray, p_world: np.ndarray, flip: np.ndarray
) -> _Surfaces:
    """The surface of ``mesh`` at pose ``T`` (4, 4) at N hits on its faces ``face`` (N,), with barycentric
    coordinates ``uv`` (N, 2), world points ``p_world`` (N, 3) and ``flip`` (N,) +-1 turning normals toward
    the camera."""
    n = len(face)
    cn = _mesh_corner_normals(mesh)[face]  # (N, 3, 3)
    n_obj = (1 - uv[:, :1] - uv[:, 1:]) * cn[:, 0] + uv[:, :1] * cn[:, 1] + uv[:, 1:] * cn[:, 2]
    R = np.asarray(T[:3, :3], dtype=np.float32)
    albedo = np.asarray(mesh.face_rgb)[face] * np.float32(1 / 255)
    face_ir = getattr(mesh, "face_ir", None)
    out = _Surfaces(
        (n_obj @ R.T) * flip[:, None],
        albedo,
        albedo @ _GREY if face_ir is None else np.asarray(face_ir, np.float32)[face],
        np.zeros(n, np.float32),
        np.ones(n, np.float32),
    )
    surfaces = getattr(mesh, "surfaces", None)
    if surfaces is None or n == 0:
        return out
    part = np.asarray(mesh.face_part)[face]
    p_obj = (p_world - np.asarray(T[:3, 3], dtype=np.float32)) @ R
    by_part = np.argsort(part, kind="stable")
    keys, starts = np.unique(part[by_part], return_index=True)
    for k, q in zip(keys, np.split(by_part, starts[1:]), strict=True):
        surf = surfaces[k]
        if surf is not None:
            out.albedo[q] = surf.albedo(p_obj[q], n_obj[q])
            out.specular[q] = surf.material.specular
            out.shininess[q] = surf.material.shininess
    return out


#: Per mesh object, the last frame's surface at its pixels: (camera and pose key, pixels, faces, _Surfaces).
_LAST_SHADE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _fields(s: _Surfaces) -> tuple[np.ndarray, ...]:
    return s.normal, s.albedo, s.ir, s.specular, s.shininess


def _shade_meshes(
    meshes: list[tuple[MeshLike, np.ndarray]],
    pixel: np.ndarray,
    gid: np.ndarray,
    prim: np.ndarray,
    uv: np.ndarray,
    p_world: np.ndarray,
    flip: np.ndarray,
    camera_key: bytes,
) -> _Surfaces:
    """The surface at N mesh hits: ``pixel`` (N,) increasing pixel indices, ``gid``, ``prim`` (N,) mesh and
    face, the rest as :func:`_shade_mesh`. A mesh object seen again from the same camera at the same pose
    (the target, clutter) reuses last frame's values wherever a pixel hits the same face again."""
    n = len(gid)
    # Work in the order sorted by mesh, so that each mesh's pixels are one slice; unsort at the end.
    order = np.argsort(gid, kind="stable")
    bounds = np.searchsorted(gid[order], np.arange(len(meshes) + 1))
    pixel, face_all, uv, p_world, flip = pixel[order], prim[order], uv[order], p_world[order], flip[order]
    out = _Surfaces(
        np.empty((n, 3), np.float32),
        np.empty((n, 3), np.float32),
        np.empty(n, np.float32),
        np.empty(n, np.float32),
        np.empty(n, np.float32),
    )
    for m, (mesh, T) in enumerate(meshes):
        sl = slice(bounds[m], bounds[m + 1])
        if sl.start == sl.stop:
            continue
        px, face = pixel[sl], face_all[sl]
        key = camera_key + np.asarray(T, dtype=np.float64).tobytes()
        try:
            last = _LAST_SHADE.get(mesh)
        except TypeError:  # not weak-referenceable: no reuse
            last = None
        same = np.zeros(len(px), dtype=bool)
        if last is not None and last[0] == key:
            j = np.minimum(np.searchsorted(last[1], px), len(last[1]) - 1)
            same = (last[1][j] == px) & (last[2][j] == face)
        new = np.flatnonzero(~same)
        fresh = _shade_mesh(mesh, T, face[new], uv[sl][new], p_world[sl][new], flip[sl][new])
        for dst, src in zip(_fields(out), _fields(fresh), strict=True):
            dst[sl][new] = src
        if same.any():
            old = np.flatnonzero(same)
            for dst, src in zip(_fields(out), _fields(last[3]), strict=True):
                dst[sl][old] = src[j[old]]
        try:
            _LAST_SHADE[mesh] = (key, px, face, _Surfaces(*(a[sl].copy() for a in _fields(out))))
        except TypeError:
            pass
    inverse = np.empty_like(order)
    inverse[order] = np.arange(n)
    return _Surfaces(*(a[inverse] for a in _fields(out)))


_SHADOW_CELL_M = 0.005


def _in_boxes(xy: np.ndarray, boxes: list[tuple[np.ndarray, np.ndarray]], table: Table) -> np.ndarray:
    """(N,) bool: which table-top points ``xy`` (N, 2) lie in any of the (lo, hi) ``boxes`` (or within one
    ``_SHADOW_CELL_M`` of one: the boxes are drawn onto a grid of such cells over the table, rounded out)."""
    lo_t = np.array([table.x_range_m[0], table.y_range_m[0]])
    shape = (
        np.ceil((np.array([table.x_range_m[1], table.y_range_m[1]]) - lo_t) / _SHADOW_CELL_M).astype(int) + 1
    )
    grid = np.zeros(shape, dtype=bool)
    for lo, hi in boxes:
        a = np.clip(np.floor((lo - lo_t) / _SHADOW_CELL_M).astype(int), 0, shape)
        b = np.clip(np.floor((hi - lo_t) / _SHADOW_CELL_M).astype(int) + 1, 0, shape)
        grid[a[0] : b[0], a[1] : b[1]] = True
    ij = np.clip(((xy - lo_t) / _SHADOW_CELL_M).astype(int), 0, shape - 1)
    return grid[ij[:, 0], ij[:, 1]]


def render(
    meshes: list[tuple[MeshLike, np.ndarray]],
    K: np.ndarray,
    T_world_from_cam: np.ndarray,
    width: int,
    height: int,
    *,
    table: Table | None = None,
    light: Light = Light(),
) -> Frame:
    """Ray-cast ``meshes`` (each a mesh and its pose T_world_from_obj (4, 4)) into a ``width`` x ``height``
    pinhole camera with intrinsics ``K`` (3, 3) at ``T_world_from_cam`` (4, 4, OpenCV axes), lit by
    ``light``."""
    light_dir, tint = light.unit(), light.tint()
    scene = o3d.t.geometry.RaycastingScene()
    shadow_boxes = []
    for mesh, T in meshes:
        v = se3.apply(T, np.asarray(mesh.vertices, dtype=float)).astype(np.float32)
        scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)))
        shadow_boxes.append(_shadow_box(v, light_dir))
    if table is not None:
        tv, tf = _table_mesh(table)
        scene.add_triangles(o3d.core.Tensor(tv.astype(np.float32)), o3d.core.Tensor(tf))
    K = np.asarray(K, dtype=np.float64)
    T_cam_from_world = se3.inverse(T_world_from_cam)
    cam = _camera(K.tobytes(), T_cam_from_world.tobytes(), width, height, table)
    rays_np = cam.rays
    hit = scene.cast_rays(o3d.core.Tensor(rays_np))
    t = hit["t_hit"].numpy().reshape(-1)
    gid = hit["geometry_ids"].numpy().reshape(-1)
    prim = hit["primitive_ids"].numpy().reshape(-1)
    normals = hit["primitive_normals"].numpy().reshape(-1, 3)
    dirs = cam.dirs
    origin = rays_np[0, :3]

    hit_mask = np.isfinite(t)
    depth = np.where(hit_mask, t, np.float32(0.0))
    n_meshes = len(meshes)
    on_mesh = hit_mask & (gid < n_meshes)
    sel = np.flatnonzero(on_mesh)
    # Misses have zero normals; face every geometric normal toward the camera (shadow rays start off it).
    facing = np.einsum("ij,ij->i", normals, dirs)
    flip = np.where(facing > 0, np.float32(-1.0), np.float32(1.0))
    normals *= flip[:, None]
    # Background (room, table top) first; meshes then shade with corner normals blended by the hit's
    # barycentric coordinates (written over the geometric ones) and take their textured albedo, infrared
    # return and highlight.
    albedo_rgb = cam.background.copy()
    ir = np.where(hit_mask, cam.background_ir, np.float32(0.0))
    surf = None
    if n_meshes:
        uv = hit["primitive_uvs"].numpy().reshape(-1, 2)
        p_world = origin + depth[sel, None] * dirs[sel]
        camera_key = K.tobytes() + T_cam_from_world.tobytes() + bytes([width % 256, height % 256])
        surf = _shade_meshes(meshes, sel, gid[sel], prim[sel], uv[sel], p_world, flip[sel], camera_key)
        # A blended normal may turn from the camera at a silhouette; keep those pixels geometric.
        away = np.einsum("ij,ij->i", surf.normal, dirs[sel]) >= 0
        surf.normal[away] = normals[sel[away]]
        normals[sel], albedo_rgb[sel], ir[sel] = surf.normal, surf.albedo, surf.ir
    if table is not None:
        edge = np.flatnonzero(hit_mask & (gid == n_meshes) & (normals[:, 2] <= 0.9))
        albedo_rgb[edge] = _EDGE_RGB if table.surface == "wood" else np.float32(0.85) * np.array(table.rgb)
        ir[edge] = albedo_rgb[edge] @ _GREY if table.ir is None else table.ir
    cos_inc = np.abs(np.einsum("ij,ij->i", normals, dirs)) / cam.dir_len
    albedo = albedo_rgb @ _GREY

    # Lambert shading with hard shadows: a shadow ray toward the light from every hit point facing it,
    # except table-top points outside every mesh's shadow box (they are lit: nothing lies between).
    lambert = np.maximum(normals @ light_dir, np.float32(0.0))
    facing_light = lambert > 0
    if table is not None:
        on_top = np.flatnonzero(facing_light & hit_mask & (gid == n_meshes) & (normals[:, 2] > 0.9))
        facing_light[on_top[~_in_boxes(cam.table_xy[on_top], shadow_boxes, table)]] = False
    idx = np.flatnonzero(facing_light)
    shadow_rays = np.empty((len(idx), 6), dtype=np.float32)
    shadow_rays[:, :3] = origin + depth[idx, None] * dirs[idx] + np.float32(1e-3) * normals[idx]
    shadow_rays[:, 3:] = light_dir
    lambert[idx] *= ~scene.test_occlusions(o3d.core.Tensor(shadow_rays)).numpy()
    shade = np.where(
        hit_mask, np.float32(light.ambient) + np.float32(light.intensity) * lambert, np.float32(1.0)
    )
    rgb = albedo_rgb
    rgb *= shade[:, None] * (tint * np.float32(255.0))
    if surf is not None:  # Blinn-Phong highlights where a lit mesh surface has a specular share
        g = np.flatnonzero((surf.specular > 0) & (lambert[sel] > 0))
        glossy = sel[g]
        half = light_dir - dirs[glossy] / cam.dir_len[glossy, None]
        half /= np.linalg.norm(half, axis=1, keepdims=True)
        n_h = np.clip(np.einsum("ij,ij->i", normals[glossy], half), 0.0, 1.0)
        gain = surf.specular[g] * n_h ** surf.shininess[g] * np.float32(light.intensity * 255.0)
        rgb[glossy] += gain[:, None] * tint
    rgb += np.float32(0.5)
    rgb = np.minimum(rgb, np.float32(255.0), out=rgb).astype(np.uint8)

    instance = np.where(on_mesh, gid.astype(np.int64), -1).astype(np.int32)
    shape = (height, width)
    return Frame(
        rgb=rgb.reshape(*shape, 3),
        depth_m=depth.reshape(shape),
        instance=instance.reshape(shape),
        albedo=albedo.reshape(shape),
        ir=ir.reshape(shape),
        cos_incidence=np.where(hit_mask, cos_inc, np.float32(0.0)).reshape(shape),
    )


def hidden_by(mesh: MeshLike, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(P,) True where ``mesh`` (world coordinates) lies on the line of sight from ``eye`` (3,) to each of
    ``points`` (P, 3): the point is hidden from a camera at ``eye`` by the mesh."""
    eye = np.asarray(eye, dtype=np.float32)
    d = np.asarray(points, dtype=np.float32) - eye
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    rays = np.concatenate([np.broadcast_to(eye, d.shape), d], axis=1)
    t = scene.cast_rays(o3d.core.Tensor(np.ascontiguousarray(rays)))["t_hit"].numpy()
    return t < 1.0
