"""Change detection against frame 0 for :mod:`mftool.perception.track`: what in a frame is new foreground.

A pixel whose depth is nearer than frame 0's by more than the noise (the hand, the arm, the moved tool) is new
foreground; one whose depth equals frame 0's is the static scene (table, target, clutter), except inside the
tool's own frame-0 region, where an unchanged depth is the tool still lying where it was. Pixels without a
frame-0 depth are foreground too (nothing says they are static). The tracker keeps the static scene out of
ICP's source cloud, does not count agreement with it as evidence for a pose, drops feature tracks that sit on
it, and seeds no features there.

Before the tool first moves, the frame-0 view of the tool itself says whether it still lies there
(:meth:`SceneChange.unchanged`): a lifted tool uncovers what lay behind it, another colour or depth, while a
hand reaching over it only hides part of it. A textureless tool gives too few feature tracks to say so, and a
thin one lying flat fits the table's depth in any pose nearby.
"""

from __future__ import annotations

import cv2
import numpy as np


class SceneChange:
    """Frame 0's depth ``depth0_m`` (H, W) m and the tool's frame-0 region ``tool0`` (H, W) bool (grown by
    ``grow_px``); ``tol_m`` the depth change taken as noise at 1 m, growing with depth squared (stereo and
    time-of-flight noise), never below ``tol_m``."""

    def __init__(
        self,
        depth0_m: np.ndarray,
        tool0: np.ndarray,
        tol_m: float,
        grow_px: int,
        rgb0: np.ndarray | None = None,
    ) -> None:
        self.depth0 = np.asarray(depth0_m, np.float32)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow_px + 1, 2 * grow_px + 1))
        self.tool0 = cv2.dilate(np.asarray(tool0, np.uint8), k).astype(bool)
        # The tool's own frame-0 pixels with depth, one pixel in from the mask's edge (where a mask bleeds).
        core = cv2.erode(np.asarray(tool0, np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        self.core0 = core & (self.depth0 > 0)
        self.rgb0 = None if rgb0 is None else np.asarray(rgb0, np.int16)
        z = self.depth0
        self.tol = np.where(z > 0, tol_m * np.maximum(1.0, z * z), tol_m).astype(np.float32)

    def static(self, depth_m: np.ndarray) -> np.ndarray:
        """(H, W) bool: pixels showing the frame-0 scene unchanged, outside the tool's frame-0 region."""
        same = (depth_m > 0) & (self.depth0 > 0) & (np.abs(depth_m - self.depth0) < self.tol)
        return same & ~self.tool0

    def foreground(self, depth_m: np.ndarray) -> np.ndarray:
        """(H, W) bool: pixels with depth that are new foreground (nearer than frame 0 by more than the noise, or
        without a frame-0 depth) or the tool's frame-0 region with its frame-0 depth."""
        d0 = self.depth0
        nearer = (depth_m > 0) & ((d0 <= 0) | (depth_m < d0 - self.tol))
        kept = self.tool0 & (depth_m > 0) & (np.abs(depth_m - d0) < self.tol)
        return nearer | kept

    def unchanged(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        exclude: np.ndarray | None,
        colour_tol: int,
        min_visible: float,
    ) -> float | None:
        """The share of the tool's visible frame-0 pixels that still show frame 0's colour (every channel within
        ``colour_tol`` of 255) and depth: 1 for a tool lying where it lay, near 0 for one lifted away. Visible:
        with depth, off ``exclude`` (H, W) bool (the hand) and not nearer than frame 0 (something in front).
        None when fewer than ``min_visible`` of the tool's frame-0 pixels are visible, or without ``rgb0``.
        ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) m."""
        if self.rgb0 is None:
            return None
        d0 = self.depth0
        visible = self.core0 & (depth_m > 0) & ~(depth_m < d0 - self.tol)
        if exclude is not None:
            visible &= ~exclude
        n = int(np.count_nonzero(visible))
        if n == 0 or n < min_visible * np.count_nonzero(self.core0):
            return None
        colour = (
            np.abs(np.asarray(rgb, np.int16) - self.rgb0).reshape(*d0.shape, -1).max(axis=2) <= colour_tol
        )
        same = visible & colour & (np.abs(depth_m - d0) < self.tol)
        return np.count_nonzero(same) / n
