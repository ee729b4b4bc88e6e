"""Functional keypoints K_H = [p_func, p_grasp, p_center] from geometry (paper section 3.2), and their tracks.

Each finder works on one keyframe's points in the target frame (z up, away from the support) and returns a
:class:`Keypoint` saying how it was found; :func:`carry` takes a point found at frame k to every frame by the
tool's rigid motion. The paper's learned steps have geometric defaults here: the grasp point from the hand's
joints (HaMeR's fingertips in the paper) or, without a hand, from where the other foreground touches the
tool; the function point from the tool-target geometry at t_f (a VLM in the paper).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mftool.errors import InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import se3
from mftool.geometry.target_frame import box_in_frame, principal_axes

#: MANO joint indices: each finger's two distal joints (thumb, index, middle, ring, pinky).
FINGER_DISTAL = (3, 4, 7, 8, 11, 12, 15, 16, 19, 20)
#: A hand joint this close to a tool point (m) touches it; a wider reach when no fingertip touches.
TOUCH_M = 0.02
#: A hand this near (m) the tool's seen points holds a part of it that was hidden at t_0.
NEAR_HAND_M = 0.07
#: The grip's centre: the fingers' MCP and PIP joints, which wrap round what the hand holds.
GRIP_CENTRE = (5, 6, 9, 10, 13, 14, 17, 18)
#: A touched tool point farther than this (m) from the hand's centre means the gripped part was hidden at t_0.
UNSEEN_GRIP_M = 0.02
REACH_M = 0.04
#: The function point: tool points within this much (m) of the nearest approach make the contact region.
CONTACT_BAND_M = 0.006
#: The part of a tool that meets the target along the target's z (a brush's bristles, a blade's lower edge, a
#: hammer's face): its points within this much (m) of the nearest approach. Over the 25 tools' seed-0 demos
#: (320x180, the true motion), median (max) p_func error for cut, brush and pound: 0.5 (0.6), 1.6 (3.8) and
#: 1.6 (2.1) cm, against 0.6 (1.0), 2.5 (4.7) and 1.3 (3.2) for the 6 mm contact region snapped to the seen
#: points; bands of 1-2 cm give the same within 0.1 cm.
FOOTPRINT_BAND_M = 0.015


@dataclass(frozen=True)
class Keypoint:
    """One functional keypoint: ``p`` (3,) in the frame of the points it came from, ``confidence`` in [0, 1],
    and ``source``, how it was found (the FunctionalKeypoints ``source_*`` field)."""

    p: np.ndarray
    confidence: float
    source: str


def nearest_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each point of ``a`` (A, 3), the distance (m) to the nearest point of ``b`` (B, 3); inf when B = 0."""
    a, b = np.asarray(a, dtype=float).reshape(-1, 3), np.asarray(b, dtype=float).reshape(-1, 3)
    if len(b) == 0:
        return np.full(len(a), np.inf)
    return cKDTree(b).query(a)[0]


def upright_box(points: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The bounding box of ``points`` (M, 3) in the frame whose z is ``up`` (3,) and whose x, y are the
    principal axes of the points across it: (origin (3,), axes R (3, 3) columns, lo (3,), hi (3,))."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    z = np.asarray(up, dtype=float) / np.linalg.norm(up)
    flat = p - np.outer(p @ z, z)
    _, V, _ = principal_axes(flat + z * 1e-9)  # the flat cloud's first axis lies across z
    x = V[:, 0] - (V[:, 0] @ z) * z
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z], axis=-1)
    c = p.mean(axis=0)
    lo, hi = box_in_frame(p, R, c)
    return c, R, lo, hi


def center_point(
    tool_points0: np.ndarray, *, up: np.ndarray | None = None, floor_m: float | None = None
) -> Keypoint:
    """p_center: the centre of the 3D bounding box of the tool's points at t_0 (M, 3).

    The box is taken in the tool's own principal frame; with ``up`` (3,) (the support's normal, (0, 0, 1) in
    the target frame) in the frame whose z is ``up`` and whose x, y are the principal axes of the points across
    it (:func:`upright_box`), and with ``floor_m`` (the support's height along ``up``) it reaches down to the
    support, as the hidden underside of a tool resting there does."""
    p = np.asarray(tool_points0, dtype=float)
    if up is None:
        c, R, _ = principal_axes(p)
        lo, hi = box_in_frame(p, R, c)
        return Keypoint(c + R @ ((lo + hi) / 2), 0.9, "bbox-pca")
    c, R, lo, hi = upright_box(p, up)
    if floor_m is not None:
        lo[2] = min(lo[2], float(floor_m) - float(c @ R[:, 2]))
    return Keypoint(c + R @ ((lo + hi) / 2), 0.9, "bbox-support")


def contact_points(tool_points: np.ndarray, other_points: np.ndarray, radius_m: float) -> np.ndarray:
    """The tool's points (M, 3) within ``radius_m`` of any of ``other_points`` (Q, 3) (for example the
    non-tool foreground, a hand without joints): (K, 3), K >= 0."""
    return _within(np.asarray(tool_points, dtype=float).reshape(-1, 3), other_points, radius_m)


def _within(tool: np.ndarray, other: np.ndarray, radius_m: float) -> np.ndarray:
    # grasp_point's ``contact_points`` argument shadows the public name: it calls this.
    return tool[nearest_distances(tool, other) <= radius_m]


def _snap(tool: np.ndarray, q: np.ndarray) -> np.ndarray:
    return tool[int(np.argmin(np.linalg.norm(tool - q, axis=1)))]


def grasp_point(
    tool_points_tg: np.ndarray,
    hand_joints_tg: np.ndarray | None,
    contact_points: np.ndarray | None = None,
    *,
    t_g: int | None = None,
) -> Keypoint:
    """p_grasp at t_g: the centre of where the hand touches the tool, on the tool (the paper intersects
    HaMeR's fingertips with the tool).

    With ``hand_joints_tg`` (21, 3) (MANO order): the tool points within TOUCH_M of the fingertips and distal
    joints (within REACH_M of any joint when none is that close), their centre snapped to the nearest tool
    point; with no joint that close and no ``contact_points``, the tool point nearest the hand (confidence
    0.2). Otherwise ``contact_points`` (K, 3) (:func:`contact_points` of the other foreground), their centre
    snapped to the tool. InputError, naming ``t_g``, when neither gives a contact."""
    tool = np.asarray(tool_points_tg, dtype=float).reshape(-1, 3)
    at = f"t_g = {t_g}" if t_g is not None else "t_g"
    if len(tool) == 0:
        raise InputError(f"grasp point at {at}: the tool has no points")
    if hand_joints_tg is not None:
        joints = np.asarray(hand_joints_tg, dtype=float).reshape(-1, 3)
        if len(joints) == 21 and np.all(np.isfinite(joints)):
            for idx, radius, conf in ((FINGER_DISTAL, TOUCH_M, 0.8), (tuple(range(21)), REACH_M, 0.5)):
                touched = _within(tool, joints[list(idx)], radius)
                if len(touched):
                    # The grip's centre on the tool: the tool point nearest the hand's centre, which lies in
                    # the handle the fingers wrap (the mean of the touched points can fall off the handle,
                    # e.g. between a mug's handle and its body; the touched point nearest the centre can lie
                    # on the handle's far side, 1-2 cm from the palm's).
                    centre = joints[list(GRIP_CENTRE)].mean(axis=0)
                    on_tool = _snap(tool, centre)
                    if (
                        np.linalg.norm(on_tool - centre) > UNSEEN_GRIP_M
                    ):  # the gripped part was not seen at t_0
                        return Keypoint(centre, conf * 0.6, "hand-centre")
                    return Keypoint(on_tool, conf, "hand-keypoints")
            if contact_points is None or not len(contact_points):
                centre = joints[list(GRIP_CENTRE)].mean(axis=0)
                if nearest_distances(joints, tool).min() < NEAR_HAND_M:  # the held part was hidden at t_0
                    return Keypoint(centre, 0.3, "hand-centre")
                # No joint comes near the tool (a poor track or a far hand): the tool point nearest the hand.
                return Keypoint(_snap(tool, centre), 0.2, "hand-nearest")
    if contact_points is not None and len(contact_points):
        c = np.asarray(contact_points, dtype=float).reshape(-1, 3).mean(axis=0)
        return Keypoint(_snap(tool, c), 0.4, "contact")
    raise InputError(
        f"grasp point at {at}: no hand joints touch the tool and no foreground contact was given;"
        " pass hand keypoints or the contact points of the hand's mask"
    )


def grip_frame(
    t_g: int,
    t_f: int,
    times_s: np.ndarray,
    hand_joints: Sequence[np.ndarray | None],
    tool_at: Callable[[int], np.ndarray],
    window_s: float,
) -> int:
    """The frame to read the grasp point at: of ``t_g`` and the frames up to ``window_s`` after it (and before
    ``t_f``) where the hand (``hand_joints``: (21, 3) per frame, None where none was found) has closed on the
    tool's seen points ``tool_at(t)`` (M, 3) (its grip's centre within UNSEEN_GRIP_M of them), the one whose
    grip's centre comes nearest them; ``t_g`` when no frame in the window has such a hand (a grip on a part
    unseen at t_0 is read at t_g, as is a poorly lifted hand). ``times_s`` (N,) are the frames' times. A t_g
    read a few frames early from the evidence sees the hand still closing, its grip's centre several cm off
    the tool; the hand holds the tool from t_g on, so the tightest grip shortly after is the same grasp,
    closed."""
    last = t_g
    while last + 1 < t_f and times_s[last + 1] - times_s[t_g] <= window_s:
        last += 1
    best, best_d = t_g, np.inf
    for t in range(t_g, last + 1):
        joints = hand_joints[t]
        if joints is None or not np.all(np.isfinite(joints)):
            continue
        d = float(nearest_distances(np.asarray(joints)[list(GRIP_CENTRE)].mean(axis=0), tool_at(t))[0])
        if d <= UNSEEN_GRIP_M and d < best_d - 1e-9:
            best, best_d = t, d
    return best


def function_point(
    function: str, tool_points_tf: np.ndarray, target_points: np.ndarray, *, up: Sequence[float] = (0, 0, 1)
) -> Keypoint:
    """p_func at t_f from the tool's points (M, 3) and the target's (P, 3), both in the target frame.

    pour: the tool point nearest the centre of the target's opening (the top of its points' footprint, along
    ``up``): the lip or spout over it. cut, brush, pound: the centre of the contact face, which faces the
    target and is unseen: the centre of the footprint across ``up`` (:func:`upright_box`) of the tool's part
    nearest the target (points within FOOTPRINT_BAND_M of the nearest approach), at the height of the nearest
    approach. scoop: the centre of the tool region in or nearest contact with the target (points within
    CONTACT_BAND_M of the nearest approach), snapped to the tool."""
    if function not in FUNCTIONS:
        raise InputError(f"function {function!r}: expected one of {', '.join(FUNCTIONS)}")
    tool = np.asarray(tool_points_tf, dtype=float).reshape(-1, 3)
    target = np.asarray(target_points, dtype=float).reshape(-1, 3)
    if len(tool) == 0 or len(target) == 0:
        raise InputError(f"function point ({function}): the tool or the target has no points at t_f")
    z = np.asarray(up, dtype=float) / np.linalg.norm(up)
    if function == "pour":
        h = target @ z
        top = target[h >= np.quantile(h, 0.9)]
        flat = top - np.outer(top @ z, z)
        opening = flat.mean(axis=0) + z * h.max()
        return Keypoint(_snap(tool, opening), 0.6, "pour-opening")
    d = nearest_distances(tool, target)
    conf = 0.7 if d.min() < 0.01 else 0.4
    if function == "scoop":
        region = tool[d <= d.min() + CONTACT_BAND_M]
        return Keypoint(_snap(tool, region.mean(axis=0)), conf, "contact-region")
    # The contact face itself faces the target and is hidden from the camera; the tool's part above it is
    # seen, so the face is placed by that part's footprint across z, at the height of the nearest approach.
    c, R, lo, hi = upright_box(tool[d <= d.min() + FOOTPRINT_BAND_M], z)
    centre = c + R @ ((lo + hi) / 2)
    nearest = tool[int(np.argmin(d))]
    return Keypoint(centre + z * float((nearest - centre) @ z), conf, "contact-footprint")


def carry(p: np.ndarray, M: np.ndarray, k: int) -> np.ndarray:
    """The point ``p`` (3,) found at frame ``k`` carried to every frame by the tool's motion ``M`` (N, 4, 4)
    (p_t = M_t p_0): (N, 3)."""
    M = np.asarray(M, dtype=float)
    p0 = se3.apply(se3.inverse(M[k]), np.asarray(p, dtype=float))
    return se3.apply(M, p0)


class GeometricFunctionPoint:
    """The default "function_point" backend: :func:`function_point` from the tool-target geometry at t_f.

    A backend of this kind is called with keywords ``function``, ``tool_points`` (M, 3) and ``target_points``
    (P, 3) in the target frame at t_f, ``rgb`` (H, W, 3) and ``depth_m`` (H, W) of the t_f frame, ``K`` (3, 3)
    and ``T_cam_from_target`` (4, 4), and returns a :class:`Keypoint`. A VLM fits here: ask it for the pixel
    of the function point on the t_f frame and lift it onto the tool's points; put what it answered in
    ``self.answer`` (JSON-ready) and the stage records it on /extract/backend_answers.
    """

    answer = None
    needs_image = False  # the stage reads the t_f frame again only for a finder that needs it

    def __call__(
        self, *, function: str, tool_points: np.ndarray, target_points: np.ndarray, **_: object
    ) -> Keypoint:
        return function_point(function, tool_points, target_points)
