"""From a hand found in a colour image (``mftool.backends.hand.Hand2D``) to 21 joints in the camera frame.

Depth at a joint's pixel is often missing (depth 0: 40-50 % of the pixels of a real sensor near a hand) or
belongs to something else (a fingertip pixel on the tool, or past the hand's edge on the background). So the
metric shape of the hand (the backend's world landmarks) is placed in the camera frame by a robust translation
fit to the joints whose depth agrees with it, and the joints without good depth take their depth from the
placed shape. Every joint stays on the ray through its pixel, so the joints project back onto the pixels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import cv2
import numpy as np

from mftool.backends.hand import BONES, NUM_JOINTS, Hand2D
from mftool.geometry import pinhole
from mftool.log import convert
from mftool.log._generated.extract_pb2 import BackendAnswer
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints

# Palm polygon: wrist, thumb CMC, and the four fingers' MCP joints.
PALM = (0, 1, 5, 9, 13, 17)
# Confidence factors: a joint whose own depth agrees with the placed shape, one placed by the shape alone.
MEASURED, FROM_SHAPE = 1.0, 0.5


def joint_depths(pixels: np.ndarray, depth_m: np.ndarray, *, radius_px: int = 3) -> np.ndarray:
    """Depth (21,) in metres at each joint pixel: the median of the valid (non-zero) depths in the
    (2 r + 1)^2 window around it, NaN where the window has none or lies outside the image."""
    depth = np.asarray(depth_m, dtype=float)
    out = np.full(len(pixels), np.nan)
    for j, (u, v) in enumerate(np.round(np.asarray(pixels, dtype=float)).astype(int)):
        win = depth[
            max(v - radius_px, 0) : max(v + radius_px + 1, 0),
            max(u - radius_px, 0) : max(u + radius_px + 1, 0),
        ]
        win = win[win > 0]
        if win.size:
            out[j] = np.median(win)
    return out


def lift_hand(
    hand: Hand2D,
    depth_m: np.ndarray,
    K: pinhole.Intrinsics,
    *,
    radius_px: int = 3,
    inlier_m: float = 0.03,
    scale_range: tuple[float, float] = (0.8, 1.25),
) -> tuple[np.ndarray, np.ndarray]:
    """Joints (21, 3) in the camera frame (metres) and their confidence (21,) in [0, 1].

    depth_m : (H, W) metres, 0 = invalid, registered to the colour image whose pixels ``hand`` has.
    K : (3, 3) the colour camera's intrinsics.

    The world landmarks W (metric, camera-aligned, centred on the hand) are fitted to the backprojected joint
    depths P by a translation t (and a scale s kept within ``scale_range``, 1 unless at least four joints
    agree): t starts at the per-axis median of P - W, joints within ``inlier_m`` of s W + t are inliers, and
    t and s are refitted on those. An inlier keeps its measured depth (confidence ``hand.score``); any other
    joint takes the depth of s W_j + t (confidence ``hand.score / 2``). Joints sit on the visible surface, a
    centimetre in front of the bones. Without any valid depth at the joints: all NaN, confidence 0.
    """
    px, W = hand.pixels, hand.world
    z = joint_depths(px, depth_m, radius_px=radius_px)
    ok = np.isfinite(z)
    if not ok.any():
        return np.full((NUM_JOINTS, 3), np.nan), np.zeros(NUM_JOINTS)
    P = pinhole.backproject(K, px, np.where(ok, z, 1.0))
    s = 1.0
    t = np.median(P[ok] - W[ok], axis=0)
    inlier = ok.copy()
    for _ in range(3):
        residual = np.where(ok, np.linalg.norm(P - (s * W + t), axis=1), np.inf)
        inlier = residual < inlier_m
        if not inlier.any():  # the median fell between two groups: start from the best joint
            inlier = residual == residual.min()
        if inlier.sum() >= 4:
            Pc, Wc = P[inlier] - P[inlier].mean(0), W[inlier] - W[inlier].mean(0)
            s = float(np.clip((Pc * Wc).sum() / max((Wc * Wc).sum(), 1e-12), *scale_range))
        t = (P[inlier] - s * W[inlier]).mean(0)
    shape_z = (s * W + t)[:, 2]
    z_final = np.where(inlier, z, shape_z)
    joints = pinhole.backproject(K, px, z_final)
    confidence = hand.score * np.where(inlier, MEASURED, FROM_SHAPE)
    return joints, confidence


def hand_distance(joints: np.ndarray, points: np.ndarray) -> float:
    """The distance (m) from the nearest known hand joint to the nearest of ``points`` (N, 3); inf if none."""
    j = joints[np.isfinite(joints).all(axis=1)]
    if len(j) == 0 or len(points) == 0:
        return float("inf")
    return float(np.min(np.linalg.norm(j[:, None, :] - points[None, :, :], axis=-1)))


def hand_mask(pixels: np.ndarray, shape: tuple[int, int], radius_px: float) -> np.ndarray:
    """The hand's silhouette (H, W) bool approximated from its 21 joint pixels: the bones drawn as lines
    2 ``radius_px`` thick with round ends, and the palm polygon filled."""
    h, w = shape
    mask = np.zeros((h, w), dtype=np.uint8)
    px = np.asarray(pixels, dtype=float)
    if not np.isfinite(px).all():
        raise ValueError("hand_mask: pixels must be finite")
    pts = np.round(px * 16).astype(np.int32)  # 4 fractional bits
    thickness = max(round(2 * radius_px), 1)
    cv2.fillPoly(mask, [cv2.convexHull(pts[list(PALM)])], 1, lineType=cv2.LINE_8, shift=4)
    for a, b in BONES:
        cv2.line(mask, tuple(pts[a]), tuple(pts[b]), 1, thickness=thickness, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


@dataclass(frozen=True)
class Hand:
    """One hand in one frame, in 3-D: ``joints`` (21, 3) camera frame, metres (NaN where unknown); ``pixels``
    (21, 2); ``confidence`` (21,) in [0, 1]; ``handedness`` "left" | "right"; ``source`` what found it
    ("sim", "mediapipe", ...)."""

    joints: np.ndarray
    pixels: np.ndarray
    confidence: np.ndarray
    handedness: str
    source: str


def lifted(hand: Hand2D, depth_m: np.ndarray, K: pinhole.Intrinsics, *, source: str = "mediapipe") -> Hand:
    """``hand`` with its joints lifted to 3-D by :func:`lift_hand`."""
    joints, confidence = lift_hand(hand, depth_m, K)
    return Hand(joints, np.asarray(hand.pixels, dtype=float), confidence, hand.handedness, source)


def hand_keypoints(hand: Hand, *, t_ns: int, frame_index: int, frame_id: str = "camera") -> HandKeypoints:
    """The /hand/keypoints message of one hand."""
    msg = HandKeypoints(
        timestamp=convert.stamp(t_ns),
        frame_id=frame_id,
        frame_index=frame_index,
        handedness=hand.handedness,
        source=hand.source,
    )
    msg.joints.extend(convert.vec3(p) for p in np.asarray(hand.joints, dtype=float))
    msg.pixels.extend(float(c) for c in np.asarray(hand.pixels, dtype=float).reshape(-1))
    msg.confidence.extend(float(c) for c in np.asarray(hand.confidence, dtype=float))
    return msg


def from_hand_keypoints(msg: HandKeypoints) -> Hand:
    """A /hand/keypoints message (as `mftool sim demo` or an import writes it) as a :class:`Hand`."""
    joints = np.array([convert.from_vec3(v) for v in msg.joints], dtype=float).reshape(-1, 3)
    pixels = np.asarray(msg.pixels, dtype=float).reshape(-1, 2)
    confidence = np.asarray(msg.confidence, dtype=float) if len(msg.confidence) else np.ones(len(joints))
    return Hand(joints, pixels, confidence, msg.handedness or "right", msg.source or "log")


def hands_answer(
    hands: list[Hand2D], *, t_ns: int, frame_index: int, backend: str = "mediapipe"
) -> BackendAnswer:
    """The /extract/backend_answers record of one frame's hand estimate (step "hands")."""
    return BackendAnswer(
        timestamp=convert.stamp(t_ns),
        step="hands",
        backend=backend,
        request_json=json.dumps({"frame_index": frame_index}),
        answer_json=json.dumps([hd.to_json() for hd in hands]),
    )
