"""Change detection against frame 0 for :mod:`mftool.perception.track`: what in a frame is new foreground.

A pixel whose depth is nearer than frame 0's by more than the noise (the hand, the arm, the moved tool) is new
foreground; one whose depth equals frame 0's is the static scene (table, target, clutter), except inside the
tool's own frame-0 region, where an unchanged depth is the tool still lying where it was. Pixels without a
frame-0 depth are foreground too (nothing says they are static). The tracker keeps the static scene out of
ICP's source cloud, does not count agreement with it as evidence for a pose, drops feature tracks that sit on
it, and seeds no features there.
"""

from __future__ import annotations

import cv2
import numpy as np


class SceneChange:
    """Frame 0's depth ``depth0_m`` (H, W) m and the tool's frame-0 region ``tool0`` (H, W) bool (grown by
    ``grow_px``); ``tol_m`` the depth change taken as noise at 1 m, growing with depth squared (stereo and
    time-of-flight noise), never below ``tol_m``."""

    def __init__(self, depth0_m: np.ndarray, tool0: np.ndarray, tol_m: float, grow_px: int) -> None:
        self.depth0 = np.asarray(depth0_m, np.float32)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow_px + 1, 2 * grow_px + 1))
        self.tool0 = cv2.dilate(np.asarray(tool0, np.uint8), k).astype(bool)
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
