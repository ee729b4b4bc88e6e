"""A resting tool's points where its depth fails: the mask pixels no cleaned point explains, lifted onto a
plane just above the support.

A time-of-flight camera gets a thin part wrong: a brush's or a spoon's handle two to five pixels wide is all
edge, its depths mix the part's and the table's, and the flying-pixel filter of
:func:`mftool.perception.segment.tool_cloud` drops it (on the bench's scenes, most of the long brush's
handle and the tablespoon's). A steel blade returns little light and loses its depth outright. The tool's
mask still covers those parts: each of its pixels that no kept point projects near is lifted along its ray
onto the plane ``height_m`` above the support. A part lying on the table is that low (a handle's top is 1-2.5
cm up): the point lands within about (its true height - ``height_m``) / tan(elevation) of the surface along
the view, a centimetre or two from this bench's camera, where the shape of the tool (its principal axis, its
ends, which end is thin) is what the points are for. Only lifted points that a chain of points links to the
cloud are kept (:func:`joined`). What a detector's mask leaves out (a thin handle eroded away: the pastry
brush's, the ladle's on the samples) is not brought back here but before, by
:func:`mftool.perception.refine_mask.refine_mask`."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mftool.geometry import pinhole, se3

#: Height above the support (m) of the plane unexplained mask pixels are lifted onto.
FILL_HEIGHT_M = 0.01
#: A mask pixel within this many pixels of a kept point's pixel is explained by it.
GAP_PX = 1
#: A lifted point joins the cloud through a chain of points (kept or lifted) at most this far apart (m).
JOIN_M = 0.05
#: A pixel whose measured depth lies this far (m) or more in front of its lifted point sees a surface higher
#: than a lying part (a ladle's cup, a mug's wall): it gets no point.
IN_FRONT_M = 0.03


def fill_points(
    K: pinhole.Intrinsics,
    T_cam_from_target: np.ndarray,
    mask: np.ndarray,
    depth_m: np.ndarray,
    points: np.ndarray,
    floor_m: float,
    *,
    height_m: float = FILL_HEIGHT_M,
    gap_px: int = GAP_PX,
) -> np.ndarray:
    """(F, 3) target-frame points for the pixels of ``mask`` (H, W) bool that no row of ``points`` (M, 3)
    (the cleaned cloud, target frame, z up) projects within ``gap_px`` of: each pixel's ray meets the plane
    z = ``floor_m`` + ``height_m`` (the support's height along z, m). Rays that do not go down toward it,
    and pixels whose depth (H, W) m (0 = invalid) lies IN_FRONT_M or more in front of that point, give no
    point. Row-major pixel order (deterministic)."""
    mask = np.asarray(mask, bool)
    h, w = mask.shape
    explained = np.zeros((h, w), np.uint8)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts):
        uv = np.round(pinhole.project(K, se3.apply(T_cam_from_target, pts))).astype(int)
        ok = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        explained[uv[ok, 1], uv[ok, 0]] = 1
    if gap_px > 0:
        explained = cv2.dilate(explained, np.ones((2 * gap_px + 1, 2 * gap_px + 1), np.uint8))
    v, u = np.nonzero(mask & ~explained.astype(bool))
    if len(u) == 0:
        return np.zeros((0, 3))
    rays_cam = pinhole.backproject(K, np.stack([u, v], axis=-1), np.ones(len(u)))
    R, origin = T_cam_from_target[:3, :3].T, se3.inverse(T_cam_from_target)[:3, 3]
    rays = rays_cam @ R.T
    down = rays[:, 2] < -1e-9
    s = (floor_m + height_m - origin[2]) / np.where(down, rays[:, 2], -1.0)
    measured = np.asarray(depth_m, dtype=float)[v, u]
    keep = down & (s > 0) & ~((measured > 0) & (measured < s - IN_FRONT_M))
    return origin + s[keep, None] * rays[keep]


def joined(points: np.ndarray, fill: np.ndarray, join_m: float = JOIN_M) -> np.ndarray:
    """(F,) bool: which rows of ``fill`` (F, 3) a chain of points at most ``join_m`` apart, through ``fill``
    and ``points`` (M, 3), links to a row of ``points``. A ray over a tall part whose depth failed (a ladle's
    cup) lifts its pixel far behind the tool, alone; a thin handle's pixels lift into a line that runs from the
    part the cloud holds."""
    both = np.concatenate([points, fill])
    pairs = cKDTree(both).query_pairs(join_m, output_type="ndarray")
    n = len(both)
    graph = coo_matrix((np.ones(len(pairs), bool), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return np.isin(label[len(points) :], label[: len(points)])


def completed(
    K: pinhole.Intrinsics,
    T_cam_from_target: np.ndarray,
    mask: np.ndarray,
    depth_m: np.ndarray,
    points: np.ndarray,
    floor_m: float,
) -> np.ndarray:
    """``points`` (M, 3) followed by those :func:`fill_points` (F', 3) that :func:`joined` links to them: the
    tool's cloud with the parts its depth lost, (M + F', 3), target frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    fill = fill_points(K, T_cam_from_target, mask, depth_m, pts, floor_m)
    if len(fill) == 0 or len(pts) == 0:
        return np.concatenate([pts, fill])
    return np.concatenate([pts, fill[joined(pts, fill)]])
