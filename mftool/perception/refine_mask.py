"""A resting tool's mask with the thin parts a detector's mask lost: OpenCV's GrabCut on colour, joined with
the pixels that stand out of the support in depth, both held to the region connected to the mask nearby.

A detector's mask is a pixel or two off the tool's edge (the simulator's :func:`mftool.sim.recording.
detector_mask` erodes or dilates it 1-2 pixels, as a real one does); eroded, a handle three or four pixels
wide is gone from it (the pastry brush's, the ladle's on the samples), and the tool's cloud, its shape and
the grasp then miss the part the hand holds. Two cues bring it back, each where the other fails:

- colour: :func:`cv2.grabCut` initialised from the mask (definite foreground its core, probable foreground
  the mask, probable background a ring ``reach_m`` around it, definite background beyond and on the
  ``exclude`` pixels) keeps the parts that look like the mask's (the ladle's steel handle beside its steel
  cup), not a brown handle beside a white ferrule, which looks like the red table to its colour models;
- depth: the pixels of the ring whose points lie ``standout_m`` or more above the support plane, in one
  connected region with the mask (the brush's wooden handle, 1-2.5 cm high), not a part in the shadow that
  GrabCut would take for the steel.

Only what is 8-connected to the mask, inside the ring and outside ``exclude`` (the target, other objects'
masks) is added; the mask's own pixels all stay."""

from __future__ import annotations

import cv2
import numpy as np

from mftool.geometry import pinhole
from mftool.perception.segment import SupportPlane, standout_mask

#: How far (m, at the mask's depth) around the mask the refinement may add pixels.
REACH_M = 0.10
#: A ring pixel whose (3x3 median-filtered) depth puts it this high (m) above the support stands out.
STANDOUT_M = 0.005
#: GrabCut's iterations.
ITERATIONS = 5
#: Pixels of ``exclude`` grown by this much (px) are definite background: a detector's mask may be 1-2 px in.
EXCLUDE_MARGIN_PX = 2


def _disk(radius_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))


def _joined(region: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The 8-connected components of ``region`` | ``mask`` (H, W) bool that hold a pixel of ``mask``."""
    _, label = cv2.connectedComponents((region | mask).astype(np.uint8), connectivity=8)
    keep = np.unique(label[mask])
    return np.isin(label, keep[keep > 0])


def _opened(mask: np.ndarray) -> np.ndarray:
    """``mask`` (H, W) bool less what no 2x2 square inside it covers: the single-pixel specks and threads of a
    depth image's noise go, a handle two pixels wide or more stays where it is. (The anchors are explicit: an
    even kernel's default anchor shifts OpenCV's opening by a pixel.)"""
    square = np.ones((2, 2), np.uint8)
    inner = cv2.erode(mask.astype(np.uint8), square, anchor=(0, 0))
    return cv2.dilate(inner, square, anchor=(1, 1)).astype(bool)


def reach_px(K: pinhole.Intrinsics, depth_m: np.ndarray, mask: np.ndarray, reach_m: float = REACH_M) -> int:
    """``reach_m`` in pixels at the median depth (m) of the pixels of ``mask`` (H, W) bool with depth (H, W);
    0 when none has depth."""
    z = np.asarray(depth_m)[mask & (np.asarray(depth_m) > 0)]
    if len(z) == 0:
        return 0
    return round(pinhole.camera(K).K[0, 0] * reach_m / float(np.median(z)))


def refine_mask(
    rgb: np.ndarray,
    depth_m: np.ndarray,
    K: pinhole.Intrinsics,
    plane: SupportPlane,
    mask: np.ndarray,
    exclude: np.ndarray,
    *,
    reach_m: float = REACH_M,
    standout_m: float = STANDOUT_M,
    iterations: int = ITERATIONS,
) -> np.ndarray:
    """The object's mask (H, W) bool grown from ``mask`` (H, W) bool in the image ``rgb`` (H, W, 3) uint8 RGB
    with ``depth_m`` (H, W) m (0 = invalid), pinhole ``K`` and the support ``plane`` (camera frame): ``mask``
    with the pixels GrabCut takes for foreground or that stand out of ``plane`` by ``standout_m``, within
    ``reach_m`` of it, outside ``exclude`` (H, W) bool, joined to it. Deterministic (OpenCV's RNG is
    seeded)."""
    mask = np.asarray(mask, bool)
    r = reach_px(K, depth_m, mask, reach_m)
    if r == 0 or not mask.any():
        return mask.copy()
    zone = cv2.dilate(mask.astype(np.uint8), _disk(r)).astype(bool)
    banned = cv2.dilate(np.asarray(exclude, np.uint8), _disk(EXCLUDE_MARGIN_PX)).astype(bool) & ~mask
    zone &= ~banned
    core = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    gc = np.full(mask.shape, cv2.GC_BGD, np.uint8)
    gc[zone] = cv2.GC_PR_BGD
    gc[mask] = cv2.GC_PR_FGD
    gc[core] = cv2.GC_FGD
    cv2.setRNGSeed(0)
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    bgr = np.ascontiguousarray(np.asarray(rgb, np.uint8)[..., ::-1])
    cv2.grabCut(bgr, gc, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    colour = (gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD)
    smooth = cv2.medianBlur(np.asarray(depth_m, np.float32), 3)
    standing = _opened(standout_mask(K, smooth, plane, standout_m))
    return _joined((colour | standing) & zone, mask)
