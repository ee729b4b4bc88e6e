"""The pinhole camera model: pixels to camera-frame points and back (camera frame: x right, y down, z forward)."""

from __future__ import annotations

import numpy as np


def project(K: np.ndarray, p_cam: np.ndarray) -> np.ndarray:
    """Pixel coordinates (..., 2) [u, v] of camera-frame points ``p_cam`` (..., 3) with z > 0."""
    p = np.asarray(p_cam, dtype=float)
    uvw = p @ np.asarray(K, dtype=float).T
    return uvw[..., :2] / uvw[..., 2:3]


def backproject(K: np.ndarray, uv: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Camera-frame points (..., 3) from pixel coordinates ``uv`` (..., 2) and depths ``z_m`` (...)."""
    uv, z = np.asarray(uv, dtype=float), np.asarray(z_m, dtype=float)
    K = np.asarray(K, dtype=float)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0] * z
    y = (uv[..., 1] - K[1, 2]) / K[1, 1] * z
    return np.stack([x, y, z], axis=-1)


def depth_points(
    K: np.ndarray, depth_m: np.ndarray, mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The valid pixels of a depth image (H, W) in metres (0 = invalid), optionally within ``mask`` (H, W) bool,
    as camera-frame points (N, 3) and their integer pixel coordinates (N, 2) [u, v], in row-major order."""
    valid = np.asarray(depth_m) > 0
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)
    v, u = np.nonzero(valid)
    uv = np.stack([u, v], axis=-1)
    return backproject(K, uv, np.asarray(depth_m)[v, u]), uv
