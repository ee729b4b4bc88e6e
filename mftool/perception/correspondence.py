"""Functional keypoint transfer by geometry (paper section 3.3 and appendix B, algorithm 1): carry the demo
tool's p_func and p_grasp to a test tool of the same function whose shape may differ a lot (a mug's lip to a
teapot's spout tip, a knife's edge to a cleaver's), with no learned model.

Both tools rest on a support and are seen in their own target frame (z up, away from the support). Each gets a
canonical frame (:class:`ToolFrame`): z up, a1 the horizontal principal axis pointing from the handle end to
the head end, a2 = z x a1, and the box of the tool's points in it. The test tool's a1 points from its thinner
end (the handle: a mug's or a teapot's loop, a spoon's or a hammer's shaft) to the other; the demo's by a vote
of its keypoints and its shape (:func:`demo_frame`: the hand held the handle end). A keypoint is described by
its box coordinates u in [-1, 1]^3 (a1, a2, z). On the axes where it lies at the box's edge (|u| >= EXTREME)
it is an extremity (a lip, a spout tip, a blade's edge, a hammer's face), on the others a position (the middle
of the blade, the handle's middle): the test point is the test tool's point that goes farthest along the
extremities while keeping the positions (:func:`match`). Where the test tool has a handle
(:func:`handle_split`), q_grasp is found on it and q_func on the rest, so an extract's slip (a p_func on the
handle beside p_grasp) cannot put the grasp on a blade or the bristles (:func:`part_coords`).

What this cannot see: what one view does not show (a handle behind a mug's body, a steel head or blade whose
depth a time-of-flight camera drops, a thin handle seen end-on), which face of a symmetric block scrubs (a
sponge), where a round bottle is held, a cavity's opening when the tool lies with it sideways (a ladle on its
side). The confidence drops with the mismatch of the two tools' width and height profiles along a1
(:func:`profile`) and with ends of about the same width, where the orientation is a guess; it ranks the
errors only weakly (bench/transfer.py prints how well).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.perception.keypoints import Keypoint

#: A keypoint whose box coordinate is at least this (in [0, 1]) on an axis is an extremity along it.
EXTREME = 0.75
#: Bins of the width and height profile along a1, and how many of them at each end tell the handle's end.
BINS = 12
END_BINS = 3
#: The ends' relative difference in width below which a tool has no handle end to tell.
MIN_MARGIN = 0.1
#: Fewest points a tool needs for a canonical frame.
MIN_POINTS = 20
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ToolView:
    """One RGB-D view of a resting tool: ``points`` (M, 3) in the target frame (z up; the cloud without
    flying pixels that extract and transfer log), the camera's ``K`` (3, 3) and ``T_cam_from_target`` (4, 4),
    the colour image ``rgb`` (H, W, 3) uint8, the depth ``depth_m`` (H, W) m (0 = invalid; to lift a matched
    pixel) and the tool's ``mask`` (H, W) bool, for backends that work on pixels."""

    points: np.ndarray
    K: pinhole.Intrinsics
    T_cam_from_target: np.ndarray
    rgb: np.ndarray
    depth_m: np.ndarray
    mask: np.ndarray

    def pixels(self, p: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) [u, v] of target-frame points ``p`` (..., 3)."""
        return pinhole.project(self.K, se3.apply(self.T_cam_from_target, np.asarray(p, dtype=float)))


@dataclass(frozen=True)
class ToolFrame:
    """A tool's canonical frame: ``R`` (3, 3) with columns a1 (handle to head), a2 = z x a1, z (up), the box
    ``centre`` (3,) and ``half`` extents (3,) (m) of its points in that frame."""

    R: np.ndarray
    centre: np.ndarray
    half: np.ndarray

    def coords(self, p: np.ndarray) -> np.ndarray:
        """Box coordinates (..., 3) in [-1, 1] (inside the box) of points ``p`` (..., 3)."""
        return ((np.asarray(p, dtype=float) - self.centre) @ self.R) / self.half

    def flipped(self) -> ToolFrame:
        """The same box with a1 (and so a2) reversed."""
        return ToolFrame(self.R * np.array([-1.0, -1.0, 1.0]), self.centre, self.half)


def tool_frame(points: np.ndarray) -> ToolFrame:
    """The canonical frame of a resting tool's points (M, 3) (target frame, z up) with an arbitrary but
    deterministic sign of a1 (its largest component positive). InputError with fewer than MIN_POINTS."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < MIN_POINTS:
        raise InputError(f"keypoint transfer: the tool has {len(p)} points; need at least {MIN_POINTS}")
    flat = p[:, :2] - p[:, :2].mean(axis=0)
    w, V = np.linalg.eigh(flat.T @ flat)
    a = V[:, int(np.argmax(w))]
    a = a if a[np.argmax(np.abs(a))] > 0 else -a
    a1 = np.array([a[0], a[1], 0.0])
    R = np.stack([a1, np.cross(UP, a1), UP], axis=-1)
    q = p @ R
    lo, hi = q.min(axis=0), q.max(axis=0)
    return ToolFrame(R, R @ ((lo + hi) / 2), np.maximum((hi - lo) / 2, 1e-3))


def profile(frame: ToolFrame, points: np.ndarray) -> np.ndarray:
    """(BINS, 2): the tool's width across a2 (5th to 95th percentile) and its top's height above its lowest
    point along z, per bin of a1 from the -a1 end, both as shares of the box (0 where a bin is empty)."""
    c = frame.coords(points)
    k = np.clip(((c[:, 0] + 1) / 2 * BINS).astype(int), 0, BINS - 1)
    out = np.zeros((BINS, 2))
    for b in range(BINS):
        cb = c[k == b]
        if len(cb):
            lo, hi = np.percentile(cb[:, 1], [5, 95])
            out[b] = (hi - lo) / 2, (cb[:, 2].max() + 1) / 2
    return out


def demo_frame(points: np.ndarray, p_func: np.ndarray, p_grasp: np.ndarray) -> ToolFrame:
    """The demo tool's canonical frame, a1 pointing from the end the hand held toward the other. Three cues
    vote: where ``p_grasp`` (3,) lies along the tool (the hand, the surest of the two keypoints), where
    ``p_func`` (3,) lies (opposite, at half the weight: a tracking slip moves it most) and which end is
    thinner (the handle's, as on the test tool), each clipped to [-1, 1]."""
    f = tool_frame(points)
    lo, hi = end_widths(f, points)
    thin = (hi - lo) / max(hi + lo, 1e-9) / 0.2
    g, fn = f.coords(p_grasp)[0], f.coords(p_func)[0]
    vote = -np.clip(g / 0.5, -1, 1) + 0.5 * np.clip(fn / 0.5, -1, 1) + np.clip(thin, -1, 1)
    return f if vote >= 0 else f.flipped()


def end_widths(frame: ToolFrame, points: np.ndarray) -> tuple[float, float]:
    """The tool's median width (share of the box) over the END_BINS bins at its -a1 and its +a1 end."""
    w = profile(frame, points)[:, 0]
    ends = (w[:END_BINS], w[-END_BINS:])
    return tuple(float(np.median(e[e > 0])) if np.any(e > 0) else 0.0 for e in ends)


def oriented(
    demo: ToolFrame, demo_points: np.ndarray, test_points: np.ndarray
) -> tuple[ToolFrame, float, float]:
    """The test tool's canonical frame with its handle, the thinner end, at -a1 as the demo's is; the
    profiles' mean difference after that (0 = same shape up to scale) and the orientation's margin in [0, 1]
    (the ends' relative difference in width; 0 for a round or symmetric tool)."""
    f = tool_frame(test_points)
    lo, hi = end_widths(f, test_points)
    if hi < lo:
        f, lo, hi = f.flipped(), hi, lo
    margin = (hi - lo) / max(hi + lo, 1e-9)
    mismatch = float(np.mean(np.abs(profile(f, test_points) - profile(demo, demo_points))))
    return f, mismatch, margin


def handle_split(frame: ToolFrame, points: np.ndarray) -> float | None:
    """Where the handle ends along a1 (a box coordinate in [-1, 1]) of a tool in its oriented ``frame`` (the
    handle at -a1), from its width profile: the first bin, from the -a1 end, wider than halfway between the
    handle end's width and the widest bin. None when the -a1 end is not thinner than the +a1 end
    (:func:`end_widths`) by a relative MIN_MARGIN: a tool without a thinner end (a bottle, a stone) has no
    handle to tell."""
    lo, hi = end_widths(frame, points)
    if (hi - lo) / max(hi + lo, 1e-9) < MIN_MARGIN:
        return None
    w = profile(frame, points)[:, 0]
    wide = np.flatnonzero(w > (lo + w.max()) / 2)
    return None if len(wide) == 0 else float(-1.0 + 2.0 * max(int(wide[0]), 1) / BINS)


def part_coords(
    u: np.ndarray, demo_split: float, test_split: float, keypoint: str
) -> tuple[np.ndarray, bool]:
    """The demo's box coordinates ``u`` (3,) of p_<keypoint> with its a1 coordinate carried from its part on
    the demo tool (the handle, a1 up to ``demo_split``, for "grasp"; the head beyond it for "func") to the
    same share of that part on the test tool (split at ``test_split``), and whether the demo point lay in its
    part. One outside it (an extract's slip put it on the other part) goes to the part's middle, its other
    coordinates as unknown as its place (the middle of the box across)."""
    u = np.asarray(u, dtype=float).copy()
    lo, hi = (-1.0, demo_split) if keypoint == "grasp" else (demo_split, 1.0)
    tlo, thi = (-1.0, test_split) if keypoint == "grasp" else (test_split, 1.0)
    inside = bool(lo <= u[0] <= hi)
    if not inside:
        return np.array([(tlo + thi) / 2, 0.0, 0.0]), False
    u[0] = tlo + (u[0] - lo) / max(hi - lo, 1e-9) * (thi - tlo)
    return u, True


def match(u: np.ndarray, coords: np.ndarray) -> int:
    """The index of the row of ``coords`` (M, 3) (box coordinates of the test points) that corresponds to the
    demo's box coordinates ``u`` (3,): farthest along the axes where ``u`` is extreme, nearest ``u`` on the
    others."""
    u = np.asarray(u, dtype=float)
    ext = np.abs(u) >= EXTREME
    score = coords[:, ext] @ np.sign(u[ext]) - np.abs(coords[:, ~ext] - u[~ext]).sum(axis=1)
    return int(np.argmax(score))


def confidence(mismatch: float, margin: float) -> float:
    """How much to trust a transferred point: high when the profiles agree (``mismatch`` near 0) and tell
    the orientation apart (``margin`` 0.2 or more), in [0.05, 0.8]."""
    similar = max(0.0, 1.0 - 4.0 * mismatch)
    return float(np.clip(0.8 * similar * min(1.0, 0.5 + 2.5 * margin), 0.05, 0.8))


def transfer_point(
    keypoint: str,
    demo_keypoints: dict[str, np.ndarray],
    demo_points: np.ndarray,
    test_points: np.ndarray,
    allowed: np.ndarray | None = None,
) -> Keypoint:
    """q_<keypoint> on the test tool's points (M, 3) for the demo's ``demo_keypoints`` p_func and p_grasp
    (3,) on ``demo_points`` (N, 3), all in their target frames; ``allowed`` (M,) bool limits the candidates (a
    proposed region; ignored when it allows none). ``keypoint``: "func" or "grasp".

    Where the test tool has a handle (:func:`handle_split`), q_grasp is looked for on it and q_func on the
    rest, at the share of the part where the demo's keypoint lies on the demo's when the demo tool has one
    too (:func:`part_coords`). A demo keypoint off its part (or a p_func not beyond p_grasp) goes to the
    middle of the part, at half the confidence."""
    if keypoint not in ("func", "grasp"):
        raise ValueError(f"keypoint: expected 'func' or 'grasp', got {keypoint!r}")
    test = np.asarray(test_points, dtype=float).reshape(-1, 3)
    demo = demo_frame(demo_points, demo_keypoints["p_func"], demo_keypoints["p_grasp"])
    frame, mismatch, margin = oriented(demo, demo_points, test)
    candidates = np.arange(len(test))
    if allowed is not None and np.any(allowed):
        candidates = candidates[np.asarray(allowed, bool)]
    region = len(candidates) < len(test)
    u = demo.coords(demo_keypoints[f"p_{keypoint}"])
    trust = 1.0
    test_split = handle_split(frame, test)
    if test_split is not None:
        demo_split = handle_split(demo, demo_points)
        if demo_split is not None:
            u, inside = part_coords(u, demo_split, test_split, keypoint)
        else:  # a demo tool whose ends look alike (a knife's handle and blade): p_func beyond the hand
            inside = keypoint == "grasp" or u[0] > demo.coords(demo_keypoints["p_grasp"])[0]
            u = u if inside else np.array([(1.0 + test_split) / 2, 0.0, 0.0])
        along = frame.coords(test[candidates])[:, 0]
        part = along <= test_split if keypoint == "grasp" else along >= test_split
        candidates = candidates[part] if np.any(part) else candidates
        trust = 1.0 if inside else 0.5
    i = candidates[match(u, frame.coords(test[candidates]))]
    source = "geometric-region" if region else "geometric"
    return Keypoint(test[i], trust * confidence(mismatch, margin), source)


def region_points(view: ToolView, region: np.ndarray) -> np.ndarray:
    """(M,) bool: which of ``view.points`` (M, 3) project into ``region`` ((H, W) bool on its image)."""
    region = np.asarray(region, bool)
    uv = np.round(view.pixels(view.points)).astype(int)
    h, w = region.shape
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    allowed = np.zeros(len(uv), bool)
    allowed[inside] = region[uv[inside, 1], uv[inside, 0]]
    return allowed


class GeometricTransfer:
    """The default "keypoint_transfer" backend: :func:`transfer_point` on the two tools' points.

    A backend of this kind (the paper's dense semantic correspondence, SD-DINO) is called with keywords
    ``keypoint`` ("func" or "grasp"), ``demo_keypoints`` (p_func, p_grasp (3,) in the demo's target frame at
    frame 0), ``demo`` and ``scene`` (:class:`ToolView`) and ``region`` ((H, W) bool on the scene image, or
    None without a region proposer), and returns a :class:`Keypoint` in the scene's target frame. A learned one
    projects the demo keypoint with ``demo.pixels``, matches features of ``demo.rgb`` and ``scene.rgb`` inside
    ``region`` and lifts the matched pixel onto ``scene.points``; what it answered goes in ``self.answer``.
    """

    answer = None

    def __call__(
        self,
        *,
        keypoint: str,
        demo_keypoints: dict[str, np.ndarray],
        demo: ToolView,
        scene: ToolView,
        region: np.ndarray | None = None,
    ) -> Keypoint:
        allowed = None if region is None else region_points(scene, region)
        return transfer_point(keypoint, demo_keypoints, demo.points, scene.points, allowed)
