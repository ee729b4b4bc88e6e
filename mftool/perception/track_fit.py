"""Candidate fits and scores for :mod:`mftool.perception.track`: the hand's rigid motion, a projective depth
check of a pose against the frame's depth, and point-to-plane ICP.

Poses are motions M (4, 4) in the camera frame since frame 0 (p_t = M p_0), as in the tracker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import pycolmap

from mftool.geometry import pinhole, se3, so3

#: The hand joints that move rigidly with the palm: wrist, thumb CMC, index/middle/ring/pinky MCP.
PALM = (0, 1, 5, 9, 13, 17)
#: Coloured ICP is a local refinement: a fit that turned further than this from its start ran off.
COLOUR_MAX_TURN_DEG = 15.0
#: The joints that touch a held tool: the palm's and the fingers' (MCP to tip).
GRIP = tuple(range(21))


def cloud(points: np.ndarray, colours: np.ndarray | None = None) -> o3d.geometry.PointCloud:
    """An Open3D cloud of ``points`` (N, 3), with ``colours`` (N, 3) in [0, 1] when given."""
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.asarray(points, dtype=float))
    if colours is not None:
        pc.colors = o3d.utility.Vector3dVector(np.asarray(colours, dtype=float))
    return pc


def hand_motion(P_a: np.ndarray, P_b: np.ndarray, max_error_m: float, seed: int) -> np.ndarray | None:
    """The rigid motion T (4, 4) with P_b ~ T P_a of the palm's joints (21, 3) between two frames (NaN joints
    left out), by pycolmap's LO-RANSAC (a joint off by more than ``max_error_m`` is an outlier); None with
    fewer than four joints known in both or fewer than four inliers."""
    idx = np.array(PALM)
    ok = np.isfinite(P_a[idx]).all(axis=1) & np.isfinite(P_b[idx]).all(axis=1)
    if np.count_nonzero(ok) < 4:
        return None
    a, b = P_a[idx][ok], P_b[idx][ok]
    opts = pycolmap.RANSACOptions()
    opts.max_error = max_error_m
    opts.random_seed = seed
    opts.num_threads = 1  # a fixed order of trials: the same input gives the same fit
    opts.min_num_trials = 30
    opts.max_num_trials = 200
    res = pycolmap.estimate_rigid3d_robust(a, b, opts)
    if res is None or int(np.count_nonzero(res["inlier_mask"])) < 4:
        return None
    return np.vstack([res["tgt_from_src"].matrix(), [0.0, 0.0, 0.0, 1.0]])


def palm_shift(P_a: np.ndarray, P_b: np.ndarray) -> float:
    """The distance (m) between the palm joints' centres in two frames (joints known in both); 0 if none."""
    idx = np.array(PALM)
    ok = np.isfinite(P_a[idx]).all(axis=1) & np.isfinite(P_b[idx]).all(axis=1)
    if not ok.any():
        return 0.0
    return float(np.linalg.norm(P_a[idx][ok].mean(axis=0) - P_b[idx][ok].mean(axis=0)))


@dataclass(frozen=True)
class DepthCheck:
    """How the frame's depth sees a posed model: of the ``n`` model points projected into the image, ``agree``
    lie within the tolerance of the measured depth, ``through`` lie in front of measured depth by more (the
    camera sees past where the tool would be: evidence against), ``hand`` fall on the hand's pixels, the rest
    are hidden behind something else or without depth."""

    n: int
    agree: int
    through: int
    hand: int = 0  # projected onto the hand's pixels

    @property
    def support(self) -> float:
        return self.agree / self.n if self.n else 0.0

    @property
    def contradiction(self) -> float:
        seen = self.agree + self.through
        return self.through / seen if seen else 0.0

    @property
    def score(self) -> float:
        """Agreeing minus (twice) contradicting points, per projected model point."""
        return (self.agree - 2 * self.through) / self.n if self.n else 0.0


def depth_check(
    K: pinhole.Intrinsics,
    M: np.ndarray,
    points: np.ndarray,
    depth_m: np.ndarray,
    exclude: np.ndarray | None,
    tol_m: float,
    static: np.ndarray | None = None,
    slack_px: int = 0,
) -> DepthCheck:
    """Project the model ``points`` (N, 3, frame 0) moved by ``M`` into the depth image and compare (see
    :class:`DepthCheck`); points on ``exclude`` (the hand) count as hidden, and so do points agreeing with the
    depth of ``static`` pixels (the unchanged frame-0 scene: a pose lying on the table is no evidence).
    ``slack_px`` > 0 compares each point with the pixels within that many pixels of its own: it agrees when any
    of them does and contradicts only when the camera sees past it at all of them, so that a thin tool seen
    edge-on (a knife's spine, a handle a few pixels wide) is not judged by a one-pixel misalignment."""
    h, w = depth_m.shape
    p = se3.apply(M, points)
    p = p[p[:, 2] > 1e-3]
    if len(p) == 0:
        return DepthCheck(0, 0, 0, 0)
    uv = np.round(pinhole.project(K, p)).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    p, uv = p[inside], uv[inside]
    on_hand = np.zeros(len(p), bool) if exclude is None else exclude[uv[:, 1], uv[:, 0]]
    r = np.arange(-slack_px, slack_px + 1)
    du, dv = (a.ravel() for a in np.meshgrid(r, r))
    cu = np.clip(uv[:, :1] + du, 0, w - 1)  # (N, W) window pixels
    cv = np.clip(uv[:, 1:] + dv, 0, h - 1)
    z = depth_m[cv, cu]
    known = (z > 0) & ~on_hand[:, None]
    if exclude is not None:
        known &= ~exclude[cv, cu]
    d = z - p[:, 2:]
    close = known & (np.abs(d) < tol_m)
    if static is not None:
        close &= ~static[cv, cu]
    agree = close.any(axis=1)
    through = known.any(axis=1) & np.where(known, d >= tol_m, True).all(axis=1)
    return DepthCheck(len(p), int(agree.sum()), int(through.sum()), int(on_hand.sum()))


def icp(
    src: o3d.geometry.PointCloud,
    model: o3d.geometry.PointCloud,
    M0: np.ndarray,
    max_distance_m: float,
    iterations: int,
    lambda_geometric: float = 1.0,
) -> tuple[np.ndarray, float, float]:
    """Point-to-plane ICP (Tukey loss) of the frame's points ``src`` onto the ``model`` (with normals) from the
    motion ``M0``: (M, fitness = share of ``src`` matched, inlier rmse m). With ``lambda_geometric`` < 1 and
    colours on both clouds, Open3D's coloured ICP (Park et al. 2017) instead: the photometric term, weighted
    1 - ``lambda_geometric``, holds a textured tool that the geometry alone lets slide (a mug about its axis).
    Where coloured ICP finds no match or runs off (the model's centre moved more than ``max_distance_m``, or it
    turned more than COLOUR_MAX_TURN_DEG), the geometric fit is returned."""
    reg = o3d.pipelines.registration
    kernel = reg.TukeyLoss(k=max_distance_m / 2)
    if lambda_geometric < 1.0 and src.has_colors() and model.has_colors():
        est = reg.TransformationEstimationForColoredICP(lambda_geometric, kernel)
        try:
            out = _registration(reg.registration_colored_icp, src, model, max_distance_m, M0, est, iterations)
        except RuntimeError:  # no source point within reach of the model
            out = None
        c = np.asarray(model.points).mean(axis=0)
        if out is not None:
            ang, dist = pose_gap(out[0], M0, c)
            if dist < max_distance_m and ang < COLOUR_MAX_TURN_DEG:
                return out
    est = reg.TransformationEstimationPointToPlane(kernel)
    return _registration(reg.registration_icp, src, model, max_distance_m, M0, est, iterations)


def _registration(run, src, model, max_distance_m, M0, est, iterations) -> tuple[np.ndarray, float, float]:
    # Open3D's parallel reductions sum in a varying order: on one thread the same input gives the same fit.
    threads = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(1)
    try:
        out = run(
            src,
            model,
            max_distance_m,
            se3.inverse(M0),
            est,
            o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iterations),
        )
    finally:
        o3d.utility.set_max_threads(threads)
    return se3.inverse(np.asarray(out.transformation)), float(out.fitness), float(out.inlier_rmse)


def pose_gap(M_a: np.ndarray, M_b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    """(rotation angle deg, distance m of the point ``c`` (3,) moved by each) between two motions."""
    ang = float(np.degrees(so3.angle(M_a[:3, :3], M_b[:3, :3])))
    return ang, float(np.linalg.norm(se3.apply(M_a, c) - se3.apply(M_b, c)))
