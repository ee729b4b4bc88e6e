"""Feature tracks for :mod:`mftool.perception.track`: Shi-Tomasi corners on the tool, moved frame to frame by
pyramidal LK (forward-backward checked, on a crop), each paired with its tool point at frame 0, and the
robust rigid fit (pycolmap's LO-RANSAC) of those points onto the current depth.

Poses are motions M (4, 4) in the camera frame since frame 0 (p_t = M p_0), as in the tracker.
"""

from __future__ import annotations

import cv2
import numpy as np
import pycolmap

from mftool.geometry import pinhole, se3


def box(uv: np.ndarray, margin: int, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """Integer crop (x0, y0, x1, y1) round pixels ``uv`` (N, 2) grown by ``margin``, clipped to ``shape``."""
    h, w = shape
    if len(uv) == 0:
        return 0, 0, w, h
    lo = np.floor(uv.min(axis=0)).astype(int) - margin
    hi = np.ceil(uv.max(axis=0)).astype(int) + margin + 1
    return max(lo[0], 0), max(lo[1], 0), min(max(hi[0], 1), w), min(max(hi[1], 1), h)


class FeatureTracks:
    """Live feature tracks: pixel positions in the previous frame ``uv`` (N, 2) float32 and their tool points
    at frame 0 ``X0`` (N, 3). ``config`` is the tracker's :class:`~mftool.perception.track.TrackConfig`."""

    def __init__(self, K: pinhole.Intrinsics, shape: tuple[int, int], config) -> None:
        self.K, self.shape, self.config = K, shape, config
        self.uv = np.zeros((0, 2), np.float32)
        self.X0 = np.zeros((0, 3))

    def __len__(self) -> int:
        return len(self.uv)

    def keep(self, ok: np.ndarray) -> None:
        self.uv, self.X0 = self.uv[ok], self.X0[ok]

    def pixels(self) -> np.ndarray:
        """The tracks' pixels (N, 2) as int (column, row), clipped into the image."""
        h, w = self.shape
        return np.clip(np.round(self.uv).astype(int), 0, [w - 1, h - 1])

    def seed(self, gray: np.ndarray, depth_m: np.ndarray, mask: np.ndarray, M: np.ndarray) -> None:
        """Add Shi-Tomasi corners inside ``mask`` with depth, their frame-0 points from the pose ``M``."""
        c = self.config
        want = c.features_max - len(self.uv)
        if want <= 0 or not mask.any():
            return
        ys, xs = np.nonzero(mask)
        x0, y0, x1, y1 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
        sub = mask[y0:y1, x0:x1].astype(np.uint8)
        for uv in self.uv.astype(int):  # keep new corners away from live ones
            cv2.circle(sub, (int(uv[0]) - x0, int(uv[1]) - y0), c.feature_min_distance_px, 0, -1)
        corners = cv2.goodFeaturesToTrack(
            gray[y0:y1, x0:x1], want, c.feature_quality, c.feature_min_distance_px, mask=sub, blockSize=5
        )
        if corners is None:
            return
        uv = corners.reshape(-1, 2) + np.array([x0, y0])
        ui = np.round(uv).astype(int)
        z = depth_m[ui[:, 1], ui[:, 0]]
        ok = z > 0
        X = se3.apply(se3.inverse(M), pinhole.backproject(self.K, uv[ok], z[ok]))
        self.uv = np.concatenate([self.uv, uv[ok].astype(np.float32)])
        self.X0 = np.concatenate([self.X0, X])

    def flow(self, gray_prev: np.ndarray, gray: np.ndarray) -> np.ndarray:
        """Move the tracks from ``gray_prev`` into ``gray`` by LK on a crop (forward-backward checked); returns
        the mask of tracks that survived (the tracks' pixels are updated in place)."""
        c = self.config
        if len(self.uv) == 0:
            return np.zeros(0, bool)
        x0, y0, x1, y1 = box(self.uv, c.crop_margin_px + 2 * c.lk_window_px, self.shape)
        a, b = gray_prev[y0:y1, x0:x1], gray[y0:y1, x0:x1]
        p0 = (self.uv - np.array([x0, y0])).astype(np.float32).reshape(-1, 1, 2)
        lk = dict(winSize=(c.lk_window_px, c.lk_window_px), maxLevel=c.lk_levels)
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, **lk)
        pb, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, None, **lk)
        fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
        uv = p1.reshape(-1, 2) + np.array([x0, y0])
        h, w = self.shape
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w - 0.5) & (uv[:, 1] >= 0) & (uv[:, 1] < h - 0.5)
        ok = st1.ravel().astype(bool) & st2.ravel().astype(bool) & (fb < c.fb_max_px) & inside
        self.uv = uv.astype(np.float32)
        return ok

    def fit(self, depth_m: np.ndarray, exclude: np.ndarray | None) -> tuple[np.ndarray | None, int, float]:
        """Robust rigid fit (pycolmap's LO-RANSAC) of the tracks' frame-0 points onto their current depth
        points: (M or None, the number of inliers, the inlier ratio). Tracks on ``exclude`` or without depth
        are left out of the fit; those that disagree with it are dropped."""
        c = self.config
        ui = np.round(self.uv).astype(int)
        z = depth_m[ui[:, 1], ui[:, 0]]
        use = z > 0
        if exclude is not None:
            use &= ~exclude[ui[:, 1], ui[:, 0]]
        n = int(np.count_nonzero(use))
        if n < c.min_inliers:
            return None, 0, 0.0
        Y = pinhole.backproject(self.K, self.uv[use], z[use])
        opts = pycolmap.RANSACOptions()
        opts.max_error = c.ransac_max_error_m
        opts.random_seed = c.seed
        opts.num_threads = 1  # a fixed order of trials: the same input gives the same fit
        opts.min_num_trials = 50
        opts.max_num_trials = 1000
        res = pycolmap.estimate_rigid3d_robust(self.X0[use], Y, opts)
        if res is None:
            return None, 0, 0.0
        inl = np.asarray(res["inlier_mask"], bool)
        k = int(inl.sum())
        keep = np.ones(len(self.uv), bool)
        keep[np.flatnonzero(use)[~inl]] = False
        self.keep(keep)
        if k < c.min_inliers:
            return None, k, k / n
        return np.vstack([res["tgt_from_src"].matrix(), [0.0, 0.0, 0.0, 1.0]]), k, k / n

    def motion(self, uv_before: np.ndarray, ok: np.ndarray, off: np.ndarray | None) -> float | None:
        """The median image motion (px) since ``uv_before`` of the tracks LK kept (``ok``) off the pixels
        ``off``; None with fewer than five."""
        use = ok.copy()
        if off is not None and len(self.uv):
            ui = self.pixels()
            use &= ~off[ui[:, 1], ui[:, 0]]
        if np.count_nonzero(use) < 5:
            return None
        return float(np.median(np.linalg.norm(self.uv[use] - uv_before[use], axis=1)))

    def agree(self, M: np.ndarray) -> float:
        """The share of tracks whose frame-0 points the motion ``M`` projects within 3 px of them."""
        if len(self.uv) == 0:
            return 0.0
        p = se3.apply(M, self.X0)
        ok = p[:, 2] > 1e-3
        err = np.linalg.norm(pinhole.project(self.K, p[ok]) - self.uv[ok], axis=1)
        return float(np.count_nonzero(err < 3.0)) / len(self.uv)
