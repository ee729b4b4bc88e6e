"""Segmentation from depth: the support plane (a table or a wall), the frame-0 tool and target masks when no
masks were given, the tool's mask through the video from its tracked pose (see ``track.ToolTracker.mask``),
and :func:`scene_clouds`: one RGB-D view's target frame and its tool and target points in that frame (the
demo's frame 0 in extract, the robot's scene in transfer).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.geometry.target_frame import largest_cluster, target_frame
from mftool.perception.keypoints import nearest_distances

#: Points this far or more on the camera's side of the support plane stand out of it (m).
STANDOUT_M = 0.012
#: Clusters with fewer pixels than this share of the image are noise.
MIN_CLUSTER_SHARE = 0.0005
#: A mask's outer ring this wide (px) holds the pixels that see past the object's silhouette (mixed pixels,
#: a mask a pixel or two too wide); measured 2-3 px on the simulator's sensor at 320x180 and 640x360.
EDGE_RING_PX = 3
#: A ring pixel whose point lies this near the support plane (m) sees the support behind the object.
ON_SUPPORT_M = 0.003


@dataclass(frozen=True)
class SupportPlane:
    """A plane n . p + d = 0 in the camera frame: unit ``normal`` (3,) pointing to the camera's side, and
    ``offset`` d (m)."""

    normal: np.ndarray
    offset: float

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distances (N,) of points ``p`` (N, 3) from the plane (m), positive on the camera's side."""
        return np.asarray(p, dtype=float) @ self.normal + self.offset


def fit_support_plane(
    K: pinhole.Intrinsics,
    depth_m: np.ndarray,
    exclude: np.ndarray | None = None,
    *,
    seed: int = 0,
    distance_m: float = 0.006,
    max_points: int = 20000,
    trials: int = 500,
    rank_points: int = 2500,
) -> SupportPlane:
    """The dominant plane of a depth image (H, W) m, ignoring ``exclude`` (H, W) bool pixels; InputError when
    the image has too few points.

    Every k-th valid pixel (at most ``max_points``); RANSAC over ``trials`` point triples drawn from a
    ``seed``-ed numpy generator, each ranked by its MSAC cost (squared distances capped at ``distance_m``) on
    every k-th of those (``rank_points``), ties going to the first; then :func:`refine_plane`, whose fixed
    point is the same whichever triple won (within 1e-5 degrees and 1e-5 mm over seeds on the samples). All
    sequential numpy: one depth image gives the same bits on every call and in every process. (Open3D's
    ``segment_plane`` runs its trials on parallel threads and stops once one is good enough: seeded, it
    returned two planes 0.3 degrees and 2.8 mm apart over ten calls on one frame of the cut sample.)"""
    keep = None if exclude is None else ~np.asarray(exclude, bool)
    pts, _ = pinhole.depth_points(K, depth_m, keep)
    if len(pts) < 100:
        raise InputError(f"support plane: only {len(pts)} pixels with depth; need at least 100")
    pts = pts[:: -(-len(pts) // max_points)]
    a, b, c = (pts[i] for i in np.random.default_rng(seed).integers(0, len(pts), (3, trials)))
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1)
    good = length > 1e-9
    normals = normals[good] / length[good, None]
    offsets = -np.einsum("ij,ij->i", normals, a[good])
    sample = pts[:: max(1, len(pts) // rank_points)]
    cost = np.minimum((sample @ normals.T + offsets) ** 2, distance_m**2).sum(axis=0)
    best = int(np.argmin(cost))
    return refine_plane(pts, SupportPlane(normals[best], float(offsets[best])), distance_m)


def refine_plane(
    points: np.ndarray, plane: SupportPlane, distance_m: float, *, iterations: int = 100
) -> SupportPlane:
    """``plane`` refitted to ``points`` (N, 3) by iteratively reweighted least squares with Tukey's biweight,
    cut off at 4.685 robust standard deviations (1.4826 median absolute residuals) of the points within
    ``distance_m``, and at most at ``distance_m``, until the plane moves less than a nanometre (at most
    ``iterations`` times); oriented toward the camera (at the origin: n . 0 + d > 0).

    A RANSAC plane is one triple's, tilted by the noise at those three points. Least squares on its
    ``distance_m`` band, even repeated until the band stops changing, keeps what the band took in: a shelf
    1.5 m behind the table that it grazed tilted a simulated table 0.3 degrees and lifted it 2.5 mm, and
    started from another triple it settles elsewhere (2 mm apart). The biweight weighs each point by its
    residual at the scale of the support's own noise, so it settles on the support's points whichever
    triple it started from: 0.006 degrees and 0.06 mm from the truth on noise-free simulated depth."""
    n, d = np.asarray(plane.normal, dtype=float), float(plane.offset)
    for _ in range(iterations):
        r = points @ n + d
        near = np.abs(r) < distance_m
        if np.count_nonzero(near) < 3:
            break
        cut = min(distance_m, 4.685 * max(1.4826 * float(np.median(np.abs(r[near]))), 1e-4))
        w = np.clip(1.0 - (r / cut) ** 2, 0.0, None) ** 2
        centre = w @ points / w.sum()
        q = (points - centre) * np.sqrt(w)[:, None]
        n_new = np.linalg.eigh(q.T @ q)[1][:, 0]
        n_new = n_new if n_new @ n >= 0 else -n_new
        d_new = -float(n_new @ centre)
        moved = float(np.linalg.norm(n_new - n)) + abs(d_new - d)
        n, d = n_new, d_new
        if moved < 1e-9:
            break
    if d < 0:
        n, d = -n, -d
    return SupportPlane(n, d)


def standout_mask(
    K: pinhole.Intrinsics, depth_m: np.ndarray, plane: SupportPlane, standout_m: float = STANDOUT_M
) -> np.ndarray:
    """Pixels (H, W) bool whose points lie at least ``standout_m`` on the camera's side of ``plane``."""
    mask = np.zeros(depth_m.shape, bool)
    pts, uv = pinhole.depth_points(K, depth_m)
    up = plane.distance(pts) > standout_m
    mask[uv[up, 1], uv[up, 0]] = True
    return mask


def _clusters(mask: np.ndarray) -> list[np.ndarray]:
    """Connected regions (H, W) bool of ``mask`` after a small opening, largest first, noise dropped."""
    m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    _, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    least = max(20, MIN_CLUSTER_SHARE * mask.size)
    order = [
        i for i in np.argsort(-stats[:, cv2.CC_STAT_AREA]) if i != 0 and stats[i, cv2.CC_STAT_AREA] >= least
    ]
    return [labels == i for i in order]


def auto_masks(
    K: pinhole.Intrinsics, depths: Sequence[np.ndarray], plane: SupportPlane
) -> dict[str, np.ndarray]:
    """Frame-0 ``"tool"`` and ``"target"`` masks (H, W) bool from depth alone: the regions standing out of the
    support ``plane`` at frame 0 (``depths[0]``, m); the tool is the one whose place is most often vacated
    over the later frames (the depth there grows: the hand took it away; an arm passing in front only makes
    depth shrink), the target the remaining one that the changes come nearest to.
    Regions touching the image border (a person's arm or body) are passed over while others remain.
    InputError when fewer than two regions stand out, or nothing moves."""
    if len(depths) < 2:
        raise InputError("auto masks: need at least two depth frames to tell the moved tool from the target")
    d0 = np.asarray(depths[0])
    regions = _clusters(standout_mask(K, d0, plane))
    inner = [r for r in regions if not (r[0].any() or r[-1].any() or r[:, 0].any() or r[:, -1].any())]
    if len(inner) >= 2:
        regions = inner
    if len(regions) < 2:
        raise InputError(
            f"auto masks: found {len(regions)} object(s) standing out of the support plane on frame 0, "
            "need a tool and a target; pass --mask tool=... --mask target=..."
        )
    change = np.zeros(len(regions))
    new_points = []
    for d in depths[1:]:
        d = np.asarray(d)
        moved = (d0 > 0) & (d > 0) & (np.abs(d - d0) > 0.01)
        vacated = (d0 > 0) & (d > d0 + 0.01)  # farther than at frame 0: what stood there has left
        for k, r in enumerate(regions):
            change[k] += np.count_nonzero(vacated & r)  # pixels, not a share: noise empties small specks
        new = standout_mask(K, d, plane) & moved
        pts, _ = pinhole.depth_points(K, d, new)
        if len(pts):
            new_points.append(pts[:: max(1, len(pts) // 500)])
    t = int(np.argmax(change))
    if change[t] / (len(depths) - 1) < 0.02 * np.count_nonzero(regions[t]):
        raise InputError(
            "auto masks: nothing that stands out of the support plane moves; pass --mask tool=..."
        )
    others = [k for k in range(len(regions)) if k != t]
    tool_pts = pinhole.depth_points(K, d0, regions[t])[0]
    moved_pts = np.concatenate(new_points) if new_points else tool_pts
    score = []
    for k in others:
        pts = pinhole.depth_points(K, d0, regions[k])[0]
        pts = pts[:: max(1, len(pts) // 500)]
        score.append(float(np.count_nonzero(nearest_distances(moved_pts[::4], pts) < 0.05)))
    target = others[int(np.argmax(score))]
    return {"tool": regions[t], "target": regions[target]}


def off_support(
    K: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    plane: SupportPlane,
    *,
    ring_px: int = EDGE_RING_PX,
    on_support_m: float = ON_SUPPORT_M,
) -> np.ndarray:
    """``mask`` (H, W) bool without the pixels of its outer ``ring_px`` ring whose depth (H, W, m) puts them
    within ``on_support_m`` of the support ``plane``: there the sensor sees the table (or wall) past the
    object's silhouette. Back-projected, such a pixel lies on the support up to a few cm behind the object
    (beside a handle lying on the table, under a tool's far edge), where no surface of an object resting on
    the support can be seen; the mask's interior is kept whatever its height (a flat part lying on the
    support)."""
    mask = np.asarray(mask, bool)
    inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=ring_px).astype(bool)
    ring = mask & ~inner & (np.asarray(depth_m) > 0)
    pts, uv = pinhole.depth_points(K, depth_m, ring)
    low = plane.distance(pts) < on_support_m
    out = mask.copy()
    out[uv[low, 1], uv[low, 0]] = False
    return out


def object_cloud(
    points: np.ndarray, *, neighbours: int = 20, std_ratio: float = 2.0, cluster_m: float | None = 0.02
) -> np.ndarray:
    """An object's back-projected mask points (N, 3) without the flying pixels a time-of-flight camera leaves
    along the rays at the mask's edge: Open3D's statistical outlier removal (a point whose mean distance to its
    ``neighbours`` nearest is more than ``std_ratio`` standard deviations above the average goes), then the
    largest ``cluster_m``-connected cluster (None: no clustering). At 2 cm, thin parts (a ladle's or a
    mallet's handle) stay, where a finer clustering drops them; at a std ratio of 1 the removal took the far
    half of a hammer's handle (its points have fewer near neighbours than the head's)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) <= neighbours:
        return p
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    _, keep = cloud.remove_statistical_outlier(nb_neighbors=neighbours, std_ratio=std_ratio)
    p = p[np.asarray(keep, dtype=int)]
    return p if cluster_m is None else largest_cluster(p, voxel_m=cluster_m)


@dataclass(frozen=True)
class SceneClouds:
    """One view's target frame and segmented points (paper appendix A, "Target Frame Detection").

    ``plane`` the support plane (camera frame); ``T_cam_from_target`` (4, 4); ``tool_points`` (M, 3) and
    ``target_points`` (P, 3) in the target frame, without flying pixels; ``floor_m`` the support's height
    along the target frame's z (m)."""

    plane: SupportPlane
    T_cam_from_target: np.ndarray
    tool_points: np.ndarray
    target_points: np.ndarray
    floor_m: float


def tool_cloud(K: np.ndarray, depth_m: np.ndarray, tool_mask: np.ndarray, plane: SupportPlane) -> np.ndarray:
    """The tool's points (M, 3) in the camera frame from one depth image (H, W) m under its mask (H, W) bool:
    without the mask's edge pixels that see the support ``plane`` past it (:func:`off_support`), then without
    flying pixels (:func:`object_cloud`)."""
    mask = off_support(K, depth_m, tool_mask, plane)
    return object_cloud(pinhole.depth_points(K, depth_m, mask)[0])


def target_cloud(K: np.ndarray, depth_m: np.ndarray, target_mask: np.ndarray) -> np.ndarray:
    """The target's points (P, 3) in the camera frame under its mask (H, W) bool, without flying pixels,
    which stretch its box by up to 4-5 cm along the view; not clustered: at 320x180 a bowl's walls fall into
    separate 2 cm clusters. InputError when the mask has fewer than 30 pixels with depth."""
    points, _ = pinhole.depth_points(K, depth_m, target_mask)
    if len(points) < 30:
        raise InputError(f"frame 0: the target mask covers {len(points)} pixels with depth; need at least 30")
    return object_cloud(points, cluster_m=None)


def scene_clouds(
    K: pinhole.Intrinsics, depth_m: np.ndarray, tool_mask: np.ndarray, target_mask: np.ndarray
) -> SceneClouds:
    """The target frame and the tool's and target's points of one depth image (H, W) m with pinhole ``K``
    (3, 3) and the objects' masks (H, W) bool: the support plane fitted without the two objects, the target
    frame of the target's points on it (:func:`mftool.geometry.target_frame.target_frame`), both clouds
    (:func:`tool_cloud`, :func:`target_cloud`) taken to that frame. InputError when the target mask has
    fewer than 30 pixels with depth."""
    tool_mask, target_mask = np.asarray(tool_mask, bool), np.asarray(target_mask, bool)
    plane = fit_support_plane(K, depth_m, exclude=tool_mask | target_mask)
    target_cam = target_cloud(K, depth_m, target_mask)
    support_point = -plane.offset * plane.normal
    T_cam_from_target = target_frame(target_cam, plane.normal, support_point=support_point)
    T_tgt_from_cam = se3.inverse(T_cam_from_target)
    return SceneClouds(
        plane=plane,
        T_cam_from_target=T_cam_from_target,
        tool_points=se3.apply(T_tgt_from_cam, tool_cloud(K, depth_m, tool_mask, plane)),
        target_points=se3.apply(T_tgt_from_cam, target_cam),
        floor_m=float(se3.apply(T_tgt_from_cam, support_point)[2]),
    )
