"""The tool's silhouette in the scene image: where the far side of a held section ends.

A single depth view sees the near side of what the fingers close on; the far side's points are hidden or,
at the silhouette's edge, lost to the flying-pixel filter. The mask still covers the far edge: a point
on a line across the section belongs to the tool's outline when it projects into the tool mask, and
the outline runs on from the section's ridge (the material met first along the approach) as far as the
mask does. The far edge is taken where that line, through the ridge and across the fingers, leaves the mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import pinhole, se3


@dataclass(frozen=True)
class View:
    """The scene's camera: its model ``camera`` (:class:`mftool.geometry.pinhole.Camera`, or a bare K (3, 3)),
    the tool's mask (H, W) bool and ``T_cam_from_base`` (4, 4)."""

    camera: pinhole.Intrinsics
    tool_mask: np.ndarray
    T_cam_from_base: np.ndarray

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
