"""Functional keypoint transfer by registration (paper section 3.3, appendix B, algorithm 1): align the demo
tool's points to the test tool's and carry p_func and p_grasp through the alignment.

Both tools rest on a support and are seen in their own target frame (z up): the only motion between them is a
turn about z (the yaw), a translation and a change of size. Each cloud is scaled by its principal horizontal
extent (its length; :func:`normalise`), so a teapot meets a mug at the same size. :func:`register` then tries
``YAWS`` starting yaws round the circle (a grid that holds the principal-axis guess and its flip, so no
RANSAC is needed for one angle), refines each by a trimmed, symmetric ICP restricted to yaw and translation
(:func:`icp`, closed-form 2D Procrustes), and keeps the one with the smallest symmetric, truncated chamfer
distance (:func:`chamfer`): what each view sees of the other. A demo keypoint goes through the kept alignment
and snaps to the nearest test point, or stays where it maps when no test point is near (a part the camera
does not see). This keeps the keypoint's place on the tool's whole shape, where the box coordinates of
:mod:`mftool.perception.correspondence` keep only its place on the box.

What this cannot see: a tool whose two ends look alike from the camera (a symmetric block: a sponge, a
stone), a test tool whose proportions differ much from the demo's (a cleaver's blade to a knife's), parts
neither view shows. The confidence falls with the kept alignment's chamfer distance and with a rival
alignment about as good at another yaw.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mftool.errors import InputError
from mftool.perception.correspondence import ToolView, region_points
from mftool.perception.keypoints import Keypoint

#: Starting yaws of the search, evenly round the circle.
YAWS = 12
#: ICP iterations per starting yaw, and the pairs it keeps: those nearer than this (share of the tool's length).
ITERATIONS = 15
TRIM = 0.15
#: Voxel (share of the tool's length) the clouds are thinned to before the search.
VOXEL = 0.04
#: A mapped keypoint snaps to the nearest test point nearer than this (share of the test tool's length).
SNAP = 0.08
#: Sizes of the demo tool tried against the test tool's (its length's normalisation is only a first guess).
SCALES = (0.6, 0.8, 1.0, 1.25, 1.6)
#: Fewest points a tool needs.
MIN_POINTS = 20


@dataclass(frozen=True)
class Normalised:
    """A cloud's normalisation: ``p`` (M, 3) = (points - ``origin``) / ``scale_m``; ``origin`` (3,) is the xy
    centroid on the lowest point's height, ``scale_m`` the length along the principal horizontal axis."""

    p: np.ndarray
    origin: np.ndarray
    scale_m: float


@dataclass(frozen=True)
class Alignment:
    """Normalised demo to normalised test: q = R_z(``yaw``) p + ``t`` (3,); ``chamfer`` its symmetric
    truncated chamfer distance and ``rival`` the best one at a yaw at least 45 degrees away (share of the
    length)."""

    yaw: float
    t: np.ndarray
    chamfer: float
    rival: float
    scale: float = 1.0

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Normalised demo points (..., 3) in the normalised test cloud."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return self.scale * np.asarray(p, dtype=float) @ R.T + self.t


def normalise(points: np.ndarray, scale_m: float | None = None) -> Normalised:
    """The normalisation of a resting tool's points (M, 3) (target frame, z up), by ``scale_m`` or else its
    length. InputError with fewer than MIN_POINTS finite points."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < MIN_POINTS:
        raise InputError(f"keypoint transfer: the tool has {len(p)} points; need at least {MIN_POINTS}")
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    w, V = np.linalg.eigh(xy.T @ xy)
    along = xy @ V[:, int(np.argmax(w))]
    scale = max(float(along.max() - along.min()), 1e-3) if scale_m is None else scale_m
    origin = np.array([*p[:, :2].mean(axis=0), p[:, 2].min()])
    return Normalised((p - origin) / scale, origin, scale)


def thinned(p: np.ndarray, voxel: float = VOXEL) -> np.ndarray:
    """The first point (in order) of each occupied voxel of ``p`` (M, 3): a deterministic thinning."""
    _, first = np.unique(np.floor(p / voxel).astype(np.int64), axis=0, return_index=True)
    return p[np.sort(first)]


def chamfer(a: np.ndarray, tree_b: cKDTree, b: np.ndarray, trim: float = TRIM) -> float:
    """Symmetric chamfer distance of clouds ``a`` (A, 3) and ``b`` (B, 3) (``tree_b`` its tree), each
    nearest distance truncated at ``trim``."""
    da = np.minimum(tree_b.query(a)[0], trim)
    db = np.minimum(cKDTree(a).query(b)[0], trim)
    return float(0.25 * da.mean() + 0.75 * db.mean())


def _procrustes_yaw(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray]:
    """The yaw and translation (3,) that best move ``src`` (K, 3) onto ``dst`` (K, 3) in least squares."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    a, b = src[:, :2] - cs[:2], dst[:, :2] - cd[:2]
    yaw = float(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b)))
    c, s = np.cos(yaw), np.sin(yaw)
    t = cd - np.array([c * cs[0] - s * cs[1], s * cs[0] + c * cs[1], cs[2]])
    return yaw, t


def icp(demo: np.ndarray, test: np.ndarray, tree: cKDTree, yaw: float) -> tuple[float, np.ndarray]:
    """Trimmed symmetric ICP in yaw and translation of normalised ``demo`` (N, 3) onto ``test`` (M, 3)
    (``tree`` its tree), from ``yaw`` and the centroids' offset; returns the yaw and translation (3,)."""
    t = test.mean(axis=0) - Alignment(yaw, np.zeros(3), 0, 0).apply(demo).mean(axis=0)
    for _ in range(ITERATIONS):
        moved = Alignment(yaw, t, 0, 0).apply(demo)
        d_fw, i_fw = tree.query(moved)
        d_bw, i_bw = cKDTree(moved).query(test)
        keep_fw, keep_bw = d_fw < TRIM, d_bw < TRIM
        src = np.concatenate([demo[keep_fw], demo[i_bw[keep_bw]]])
        dst = np.concatenate([test[i_fw[keep_fw]], test[keep_bw]])
        if len(src) < 3:
            break
        yaw, t = _procrustes_yaw(src, dst)
    return yaw, t


def register(demo: np.ndarray, test: np.ndarray) -> Alignment:
    """The best yaw-and-translation alignment of normalised ``demo`` (N, 3) onto normalised ``test`` (M, 3)
    over YAWS starting yaws and the demo's SCALES."""
    demo, test = thinned(demo), thinned(test)
    tree = cKDTree(test)
    found = []
    for scale in SCALES:
        for yaw0 in np.arange(YAWS) * (2 * np.pi / YAWS):
            yaw, t = icp(scale * demo, test, tree, float(yaw0))
            moved = Alignment(yaw, t, 0, 0, scale).apply(demo)
            found.append((chamfer(moved, tree, test), yaw, t, scale))
    best = min(range(len(found)), key=lambda i: (found[i][0], i))
    score, yaw, t, scale = found[best]
    apart = [f[0] for f in found if abs(np.angle(np.exp(1j * (f[1] - yaw)))) > np.pi / 4]
    return Alignment(yaw, t, score, min(apart, default=np.inf), scale)


def confidence(alignment: Alignment) -> float:
    """How much to trust a transferred point, in [0.05, 0.9]: high when the alignment's chamfer distance is
    small (0.02 of the length or less) and no alignment at another yaw comes close to it."""
    fit = np.clip(1.0 - (alignment.chamfer - 0.02) / 0.06, 0.0, 1.0)
    unique = np.clip((alignment.rival - alignment.chamfer) / max(alignment.chamfer, 1e-9), 0.0, 1.0)
    return float(np.clip(0.9 * fit * (0.4 + 0.6 * unique), 0.05, 0.9))


def align(demo_points: np.ndarray, test_points: np.ndarray) -> tuple[Normalised, Normalised, Alignment]:
    """The demo tool's points (N, 3) registered onto the test tool's (M, 3), both in their target frames:
    the two normalisations (by the demo's length) and the alignment between them."""
    d = normalise(demo_points)
    s = normalise(test_points, d.scale_m)
    return d, s, register(d.p, s.p)


def transfer_point(
    keypoint: str,
    demo_keypoints: dict[str, np.ndarray],
    demo_points: np.ndarray,
    test_points: np.ndarray,
    allowed: np.ndarray | None = None,
    aligned: tuple[Normalised, Normalised, Alignment] | None = None,
) -> Keypoint:
    """q_<keypoint> on the test tool's points (M, 3) for the demo's ``demo_keypoints`` p_func and p_grasp
    (3,) on ``demo_points`` (N, 3), all in their target frames, by registration (``aligned``: what
    :func:`align` gives for these points, to reuse it); ``allowed`` (M,) bool limits the points it snaps to
    (a proposed region; ignored when it allows none). ``keypoint``: "func" or "grasp"."""
    if keypoint not in ("func", "grasp"):
        raise ValueError(f"keypoint: expected 'func' or 'grasp', got {keypoint!r}")
    d, s, alignment = aligned or align(demo_points, test_points)
    q = alignment.apply((np.asarray(demo_keypoints[f"p_{keypoint}"], float) - d.origin) / d.scale_m)
    q = s.origin + s.scale_m * q
    test = np.asarray(test_points, dtype=float).reshape(-1, 3)
    candidates = np.flatnonzero(np.all(np.isfinite(test), axis=1))
    region = allowed is not None and np.any(allowed)
    if region:
        candidates = candidates[np.asarray(allowed, bool)[candidates]]
    dist = np.linalg.norm(test[candidates] - q, axis=1)
    i = int(np.argmin(dist))
    snapped = region or dist[i] < SNAP * s.scale_m
    p = test[candidates[i]] if snapped else q
    source = "registered-region" if region else ("registered" if snapped else "registered-unseen")
    return Keypoint(p, confidence(alignment), source)


class RegisteredTransfer:
    """The "registered" backend of kind "keypoint_transfer": :func:`transfer_point` on the two tools' points;
    called as :class:`mftool.perception.correspondence.GeometricTransfer` is. It keeps the last alignment,
    so q_func and q_grasp of one scene register once."""

    answer = None

    def __init__(self) -> None:
        self._last: tuple[bytes, tuple[Normalised, Normalised, Alignment]] | None = None

    def __call__(
        self,
        *,
        keypoint: str,
        demo_keypoints: dict[str, np.ndarray],
        demo: ToolView,
        scene: ToolView,
        region: np.ndarray | None = None,
    ) -> Keypoint:
        key = hashlib.sha256(np.ascontiguousarray(demo.points, float).tobytes()).digest()
        key += hashlib.sha256(np.ascontiguousarray(scene.points, float).tobytes()).digest()
        if self._last is None or self._last[0] != key:
            self._last = (key, align(demo.points, scene.points))
        allowed = None if region is None else region_points(scene, region)
        return transfer_point(keypoint, demo_keypoints, demo.points, scene.points, allowed, self._last[1])
