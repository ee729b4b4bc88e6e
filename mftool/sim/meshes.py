"""User meshes (OBJ/STL/PLY) as tool or target parts, with a cached convex decomposition for physics.

MuJoCo collides a mesh geom as its convex hull, so a concave mesh (a mug) must be cut into convex pieces.
The decomposition here is simple and deterministic: sample the mesh's inside on a grid, split the samples
recursively across their principal axis until each cluster fills its convex hull, and hull each cluster
together with the surface points nearest to it. Results are cached by mesh content under
``$MFTOOL_CACHE_DIR`` (default ``$XDG_CACHE_HOME/mftool`` or ``~/.cache/mftool``) in ``convex/``.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from mftool.errors import InputError

if TYPE_CHECKING:
    from mftool.sim.assets import RenderMesh

DECOMPOSITION_VERSION = "grid-bisect-1"
GRID_CELLS = 40  # inside samples per longest bounding-box side
FILL_RATIO = 0.8  # a cluster filling this share of its hull is convex enough
MAX_DEPTH = 5  # at most 2**5 = 32 pieces


def cache_dir() -> Path:
    """Where decompositions are cached."""
    if "MFTOOL_CACHE_DIR" in os.environ:
        return Path(os.environ["MFTOOL_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mftool"


def load(path: Path, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 in metres (file units times ``scale``) and faces (F, 3) int32 of a mesh file."""
    import trimesh

    if not path.is_file():
        raise InputError(f"{path}: no such mesh file")
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds for unreadable files
        raise InputError(f"{path}: cannot read mesh: {exc}".splitlines()[0]) from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"{path}: no triangles in this mesh")
    v = np.asarray(mesh.vertices, dtype=np.float64) * scale
    if not np.isfinite(v).all():
        raise InputError(f"{path}: mesh has non-finite vertices")
    if _hull(v) is None:
        raise InputError(f"{path}: mesh is flat (all vertices in one plane); a part needs some volume")
    return v, np.asarray(mesh.faces, dtype=np.int32)


def _inside_samples(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, float]:
    import open3d as o3d

    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    pitch = float((hi - lo).max()) / GRID_CELLS
    axes = [np.arange(a + pitch / 2, b, pitch) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32))
    )
    inside = scene.compute_occupancy(o3d.core.Tensor(grid.astype(np.float32)), nsamples=3).numpy() > 0.5
    return grid[inside], pitch


def _hull(points: np.ndarray) -> ConvexHull | None:
    try:
        return ConvexHull(points)
    except (QhullError, ValueError):
        return None


def _split(points: np.ndarray, cell_volume: float, depth: int) -> list[np.ndarray]:
    hull = _hull(points)
    if hull is None or depth >= MAX_DEPTH or len(points) < 16:
        return [points]
    if len(points) * cell_volume >= FILL_RATIO * hull.volume:
        return [points]
    centred = points - points.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    s = centred @ vecs[:, -1]
    cut = np.median(s)
    return _split(points[s <= cut], cell_volume, depth + 1) + _split(points[s > cut], cell_volume, depth + 1)


def decompose(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Convex pieces of a mesh: a list of hull vertex arrays (K, 3), in the mesh frame."""
    inside, pitch = _inside_samples(vertices, faces)
    surface = np.concatenate([vertices, vertices[faces].mean(axis=1)])
    if len(inside) < 16:  # open or paper-thin mesh: one hull
        hull = _hull(surface)
        return [surface[hull.vertices]] if hull is not None else []
    clusters = _split(inside, pitch**3, 0)
    owner = np.repeat(np.arange(len(clusters)), [len(c) for c in clusters])
    _, nearest = cKDTree(np.concatenate(clusters)).query(surface)
    pieces = []
    corners = pitch / 2 * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    for k, cluster in enumerate(clusters):
        # Whole grid cells (not their centres), so neighbouring pieces meet without a gap.
        cells = (cluster[:, None, :] + corners[None]).reshape(-1, 3)
        pts = np.concatenate([cells, surface[owner[nearest] == k]])
        hull = _hull(pts)
        if hull is not None:
            pieces.append(pts[hull.vertices])
    return pieces


def convex_pieces(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """``decompose`` through the on-disk cache (keyed by the mesh's bytes and the algorithm version)."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int32)
    key = hashlib.sha256(DECOMPOSITION_VERSION.encode() + vertices.tobytes() + faces.tobytes()).hexdigest()
    path = cache_dir() / "convex" / f"{key[:32]}.npz"
    if path.is_file():
        with np.load(path) as data:
            return np.split(data["points"], np.cumsum(data["counts"])[:-1])
    pieces = decompose(vertices, faces)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp.npz", delete=False) as tmp:
        np.savez(tmp, points=np.concatenate(pieces), counts=np.array([len(p) for p in pieces]))
    os.replace(tmp.name, path)
    return pieces


def edge_samples(mesh: RenderMesh, step_m: float = 0.005) -> np.ndarray:
    """Points (P, 3) along every edge of ``mesh`` at most ``step_m`` apart: long thin parts (a spoon's
    handle) have vertices only at their ends, and clearance tests need points in between."""
    v = mesh.vertices
    edges = np.unique(np.sort(mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    a, b = v[edges[:, 0]], v[edges[:, 1]]
    n = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step_m).astype(int))
    long = n > 1
    extra = [a[i] + (b[i] - a[i]) * (np.arange(1, n[i])[:, None] / n[i]) for i in np.flatnonzero(long)]
    return np.concatenate([v, *extra]) if extra else v
