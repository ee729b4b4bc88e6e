"""CPU RGB-D rendering by ray casting (Open3D RaycastingScene): colour, z-depth and instance masks.

Shading is Lambert with an ambient term and hard shadows from one fixed light. Shading normals are smooth:
each face's corner normals (:func:`corner_normals`, hard where faces meet at more than ``CREASE_DEG``) are
blended by the hit's barycentric coordinates, so capsules, cylinders and spheres look round and boxes keep
their edges. Each triangle has its own colour (``RenderMesh.face_rgb``). An optional table (a slab with its
top at z = 0 of the world frame) carries a procedural wood texture; rays that hit nothing see a plain room (a
grey floor ``ROOM_FLOOR_M`` below the table top, a wall ``ROOM_WALL_M`` ahead of the camera) and have depth
0, as beyond a depth camera's range. Everything is deterministic: no randomness here (sensor noise lives in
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

#: Direction toward the light in the world frame (unit), and the light's ambient / diffuse shares.
LIGHT_DIR = np.array([0.35, -0.45, 1.0]) / np.linalg.norm([0.35, -0.45, 1.0])
AMBIENT = np.float32(0.38)
DIFFUSE = np.float32(0.62)

_WOOD_RGB = np.array([0.78, 0.62, 0.45], dtype=np.float32)
_EDGE_RGB = np.array([0.55, 0.42, 0.30], dtype=np.float32)
_WALL_RGB = np.array([0.80, 0.79, 0.74], dtype=np.float32)
_FLOOR_RGB = np.array([0.36, 0.35, 0.36], dtype=np.float32)
_LIGHT = LIGHT_DIR.astype(np.float32)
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


@dataclass(frozen=True)
class Table:
    """A table slab whose top is the plane z = 0 of the world frame, in metres."""

    x_range_m: tuple[float, float] = (-0.42, 0.42)
    y_range_m: tuple[float, float] = (-0.36, 0.42)
    thickness_m: float = 0.03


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
    meets the table plane z = 0 (H * W, 2)."""

    rays: np.ndarray
    dirs: np.ndarray
    dir_len: np.ndarray
    background: np.ndarray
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
        ij = np.floor(xy[top] * (_TEXTURE_PX / _TEXTURE_M)).astype(np.int64) % _TEXTURE_PX
        bg[top] = _WOOD_RGB * _wood_texture()[ij[:, 1], ij[:, 0], None]
    for a in (r, dirs, dir_len, bg, xy):
        a.flags.writeable = False
    return _Camera(r, dirs, dir_len, bg, xy)


def _shadow_box(v_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (lo, hi) xy box on the table plane that holds the shadow of points ``v_world`` (V, 3): their
    projection along the light direction onto z = 0, widened by 1 cm."""
    z = np.maximum(v_world[:, 2], 0.0)
    xy = v_world[:, :2] - z[:, None] * (_LIGHT[:2] / _LIGHT[2])
    return xy.min(axis=0) - 0.01, xy.max(axis=0) + 0.01


def render(
    meshes: list[tuple[MeshLike, np.ndarray]],
    K: np.ndarray,
    T_world_from_cam: np.ndarray,
    width: int,
    height: int,
    *,
    table: Table | None = None,
) -> Frame:
    """Ray-cast ``meshes`` (each a mesh and its pose T_world_from_obj (4, 4)) into a ``width`` x ``height``
    pinhole camera with intrinsics ``K`` (3, 3) at ``T_world_from_cam`` (4, 4, OpenCV axes)."""
    scene = o3d.t.geometry.RaycastingScene()
    shadow_boxes = []
    for mesh, T in meshes:
        v = se3.apply(T, np.asarray(mesh.vertices, dtype=float)).astype(np.float32)
        scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)))
        shadow_boxes.append(_shadow_box(v))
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
    uv = hit["primitive_uvs"].numpy().reshape(-1, 2)
    dirs = cam.dirs
    origin = rays_np[0, :3]

    hit_mask = np.isfinite(t)
    depth = np.where(hit_mask, t, np.float32(0.0))
    n_meshes = len(meshes)
    on_mesh = hit_mask & (gid < n_meshes)
    sel = np.flatnonzero(on_mesh)
    # Misses have zero normals; face every geometric normal toward the camera (shadow rays start off it),
    # and shade with the corner normals blended by the hit's barycentric coordinates, turned the same way.
    facing = np.einsum("ij,ij->i", normals, dirs)
    flip = np.where(facing > 0, np.float32(-1.0), np.float32(1.0))
    normals *= flip[:, None]
    shading = normals.copy()
    if n_meshes:
        order = sel[np.argsort(gid[sel], kind="stable")]
        bounds = np.searchsorted(gid[order], np.arange(n_meshes + 1))
        for m, (mesh, T) in enumerate(meshes):
            px = order[bounds[m] : bounds[m + 1]]
            if len(px) == 0:
                continue
            cn = _mesh_corner_normals(mesh)[prim[px]]  # (N, 3, 3)
            w = uv[px]
            n_obj = (1 - w[:, :1] - w[:, 1:]) * cn[:, 0] + w[:, :1] * cn[:, 1] + w[:, 1:] * cn[:, 2]
            shading[px] = (n_obj @ np.asarray(T[:3, :3], dtype=np.float32).T) * flip[px, None]
        # A blended normal may turn from the camera at a silhouette; keep those pixels geometric.
        away = np.einsum("ij,ij->i", shading[sel], dirs[sel]) >= 0
        shading[sel[away]] = normals[sel[away]]
    cos_inc = np.abs(np.einsum("ij,ij->i", shading, dirs)) / cam.dir_len
    # Albedo: the background (room, table top), per-face colours on the meshes, the table's edges.
    albedo_rgb = cam.background.copy()
    if n_meshes:
        offsets = np.cumsum([0] + [len(m.faces) for m, _ in meshes[:-1]])
        face_rgb = np.concatenate([np.asarray(m.face_rgb, dtype=np.float32) for m, _ in meshes]) / 255.0
        albedo_rgb[sel] = face_rgb[offsets[gid[sel]] + prim[sel]]
    if table is not None:
        albedo_rgb[hit_mask & (gid == n_meshes) & (normals[:, 2] <= 0.9)] = _EDGE_RGB
    albedo = albedo_rgb @ _GREY
    ir = np.where(hit_mask, albedo, np.float32(0.0))
    if any(m.face_ir is not None for m, _ in meshes):  # meshes without face_ir keep their grey albedo
        face_ir = np.concatenate(
            [np.full(len(m.faces), np.nan, np.float32) if m.face_ir is None else m.face_ir for m, _ in meshes]
        ).astype(np.float32)
        ir_sel = face_ir[offsets[gid[sel]] + prim[sel]]
        ir[sel] = np.where(np.isnan(ir_sel), ir[sel], ir_sel)

    # Lambert shading with hard shadows: a shadow ray toward the light from every hit point facing it,
    # except table-top points outside every mesh's shadow box (they are lit: nothing lies between).
    lambert = np.clip(np.einsum("ij,j->i", shading, _LIGHT), 0.0, 1.0)
    facing_light = lambert > 0
    if table is not None:
        on_top = np.flatnonzero(facing_light & hit_mask & (gid == n_meshes) & (normals[:, 2] > 0.9))
        xy = cam.table_xy[on_top]
        shaded = np.zeros(len(on_top), dtype=bool)
        for lo, hi in shadow_boxes:
            shaded |= (xy[:, 0] >= lo[0]) & (xy[:, 0] <= hi[0]) & (xy[:, 1] >= lo[1]) & (xy[:, 1] <= hi[1])
        facing_light[on_top[~shaded]] = False
    idx = np.flatnonzero(facing_light)
    shadow_rays = np.empty((len(idx), 6), dtype=np.float32)
    shadow_rays[:, :3] = origin + depth[idx, None] * dirs[idx] + np.float32(1e-3) * normals[idx]
    shadow_rays[:, 3:] = _LIGHT
    lambert[idx] *= ~scene.test_occlusions(o3d.core.Tensor(shadow_rays)).numpy()
    shade = np.where(hit_mask, AMBIENT + DIFFUSE * lambert, np.float32(1.0))
    rgb = np.clip(albedo_rgb * (shade[:, None] * np.float32(255.0)) + np.float32(0.5), 0, 255).astype(
        np.uint8
    )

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
