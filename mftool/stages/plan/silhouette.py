"""The tool's silhouette in the scene image: where the far side of a held section ends, and how wide a
round section is across the view.

A single depth view sees the near side of what the fingers close on; the far side's points are hidden or,
at the silhouette's edge, lost to the flying-pixel filter. The outline still covers the far edge: a point
on a line across the section belongs to the tool's outline when it projects into it, and the outline runs
on from the section's ridge (the material met first along the approach) as far as the mask does. The far
edge is taken where that line, through the ridge and across the fingers, leaves the outline.

A detector's mask is a pixel or two off the tool's edge either way, and at the scene camera's range
(about 0.8 m, 303 px focal length) a pixel is 2.6 mm: as much as the fingers may be off. With the depth
image, :func:`depth_outline` moves the mask's edge to where the depth leaves the tool: the pixels a few
pixels either side of the mask's edge that continue the tool's surface (no jump in depth from a tool pixel
beside them) and stand above the table.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mftool.geometry import pinhole, se3


@dataclass(frozen=True)
class View:
    """The scene's camera: its model ``camera`` (:class:`mftool.geometry.pinhole.Camera`, or a bare K (3, 3)),
    the tool's mask (H, W) bool, ``T_cam_from_base`` (4, 4) and, where the log has it, the depth image
    ``depth_m`` (H, W) in m (0: no depth)."""

    camera: pinhole.Intrinsics
    tool_mask: np.ndarray
    T_cam_from_base: np.ndarray
    depth_m: np.ndarray | None = None

    @property
    def camera_base(self) -> np.ndarray:
        """The camera's centre in the base frame (3,)."""
        return se3.inverse(self.T_cam_from_base)[:3, 3]

    def in_mask(self, p_base: np.ndarray) -> np.ndarray:
        """(...,) True where the base-frame points ``p_base`` (..., 3) project into the tool mask."""
        p = se3.apply(self.T_cam_from_base, p_base)
        front = p[..., 2] > 1e-6
        uv = np.rint(pinhole.project(self.camera, np.where(front[..., None], p, 1.0))).astype(np.int64)
        h, w = self.tool_mask.shape
        inside = front & (uv[..., 0] >= 0) & (uv[..., 0] < w) & (uv[..., 1] >= 0) & (uv[..., 1] < h)
        out = np.zeros(p.shape[:-1], bool)
        out[inside] = self.tool_mask[uv[..., 1][inside], uv[..., 0][inside]]
        return out


def table_height(view: View, *, ring_px: tuple[int, int] = (4, 9)) -> float | None:
    """The table's base height (m) around the tool: the median base height of the depth image's pixels in
    the ring ``ring_px`` (from, to) pixels outside the tool's mask; None without a depth image or with no
    depth in the ring. A noisy cloud's lowest point lies 5-7 mm below the table (the scene camera's depth
    noise is 2-3 mm), and against that height every table pixel beside the tool stood above it."""
    if view.depth_m is None:
        return None
    depth = np.asarray(view.depth_m, dtype=float)
    disk = ndimage.generate_binary_structure(2, 1)
    near = ndimage.binary_dilation(view.tool_mask, disk, iterations=ring_px[0])
    ring = ndimage.binary_dilation(view.tool_mask, disk, iterations=ring_px[1]) & ~near & (depth > 0)
    if not ring.any():
        return None
    p_cam, _ = pinhole.depth_points(view.camera, depth, ring)
    return float(np.median(se3.apply(se3.inverse(view.T_cam_from_base), p_cam)[:, 2]))


def pixel_m(view: View, p_base: np.ndarray) -> float:
    """How wide one pixel of the view is (m) at the base-frame point ``p_base`` (3,), across the view."""
    K = pinhole.camera(view.camera).K
    return float(se3.apply(view.T_cam_from_base, p_base)[2] / np.sqrt(K[0, 0] * K[1, 1]))


def depth_outline(
    view: View, table_z: float, *, band_px: int = 3, jump_m: float = 0.01, lift_m: float = 0.003
) -> View:
    """``view`` with its tool mask's edge moved to the depth image's: the mask's pixels that have depth and
    stand ``lift_m`` above the table at base height ``table_z``, grown over the pixels within ``band_px``
    of the mask that do too and lie within ``jump_m`` in depth of a tool pixel beside them. Unchanged
    without a depth image."""
    if view.depth_m is None:
        return view
    depth = np.asarray(view.depth_m, dtype=float)
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    p_cam = pinhole.backproject(view.camera, np.stack([u, v], axis=-1).astype(float), depth)
    z_base = se3.apply(se3.inverse(view.T_cam_from_base), p_cam)[..., 2]
    tool_like = (depth > 0) & (z_base > table_z + lift_m)
    disk = ndimage.generate_binary_structure(2, 1)
    band = ndimage.binary_dilation(view.tool_mask, disk, iterations=band_px)
    region = view.tool_mask & tool_like
    for _ in range(2 * band_px):
        hi = ndimage.maximum_filter(np.where(region, depth, -np.inf), size=3)
        lo = ndimage.minimum_filter(np.where(region, depth, np.inf), size=3)
        grow = band & tool_like & ~region & (depth <= hi + jump_m) & (depth >= lo - jump_m)
        if not grow.any():
            break
        region |= grow
    return dataclasses.replace(view, tool_mask=region)


def unseen_outline(view: View, *, band_px: int = 1) -> View:
    """``view`` with its tool mask (the depth outline, :func:`depth_outline`) grown over what the camera
    did not see past: the pixels without depth within ``band_px`` of it. Free-space carving in the image:
    a pixel whose depth lies on the table or behind the tool shows the line of sight passing the tool
    there, so the tool's outline cannot reach it; a pixel without depth (the flying-pixel filter drops the
    silhouette's mixed edge pixels) may be the tool's. The depth outline is the least the tool covers, this
    the most; a 10 mm handle 3.8 pixels across the view measured 6.5 mm on the depth outline alone.
    Unchanged without a depth image."""
    if view.depth_m is None:
        return view
    disk = ndimage.generate_binary_structure(2, 1)
    band = ndimage.binary_dilation(view.tool_mask, disk, iterations=band_px)
    return dataclasses.replace(view, tool_mask=view.tool_mask | (band & (np.asarray(view.depth_m) <= 0)))


def outline_points(view: View) -> np.ndarray:
    """The depth image's points within the tool's outline (N, 3, base frame); none without a depth image."""
    if view.depth_m is None:
        return np.zeros((0, 3))
    p_cam, _ = pinhole.depth_points(view.camera, np.asarray(view.depth_m, dtype=float), view.tool_mask)
    return se3.apply(se3.inverse(view.T_cam_from_base), p_cam)


def outline_extent(
    view: View, ridge_base: np.ndarray, across: np.ndarray, reach_m: float, step_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """How far the tool's outline runs from each ridge point ``ridge_base`` (C, 3) along -``across`` and
    +``across`` (C, 3, unit, base frame), up to ``reach_m``, in steps of ``step_m``: (lo (C,) <= 0, hi (C,)
    >= 0), m (0 where the ridge itself is outside the mask)."""
    s = np.arange(1, round(reach_m / step_m) + 1) * step_m
    out = []
    for sign in (-1.0, 1.0):
        p = ridge_base[:, None, :] + sign * s[None, :, None] * across[:, None, :]
        run = np.cumprod(view.in_mask(p), axis=1).astype(bool)  # still inside, counting from the ridge
        out.append(sign * np.where(run.any(axis=1), s[np.maximum(run.sum(axis=1) - 1, 0)], 0.0))
    return out[0], out[1]
