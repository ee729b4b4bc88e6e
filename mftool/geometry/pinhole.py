"""The camera model: pixels to camera-frame points and back (camera frame: x right, y down, z forward).

A :class:`Camera` is the pinhole matrix K and the lens distortion of ``sensor_msgs/CameraInfo`` /
``foxglove.CameraCalibration``: ``plumb_bob`` (k1, k2, p1, p2, k3) and ``rational_polynomial``
(k1, k2, p1, p2, k3, k4, k5, k6) through OpenCV's ``projectPoints`` / ``undistortPoints``, ``equidistant``
(k1, k2, k3, k4) through ``cv2.fisheye``. Every function here also takes a bare K (3, 3): a camera without
distortion. Without distortion (D all zero) the arithmetic is the plain pinhole one, bit for bit.

Every place in mftool that projects or back-projects pixels goes through this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

#: Distortion models -> the numbers of coefficients they take.
MODELS = {"plumb_bob": (4, 5), "rational_polynomial": (8,), "equidistant": (4,)}
#: Undistortion runs until a step moves less than this (normalised units, about 1e-7 px), at most 100 steps.
_UNDISTORT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)


@dataclass(frozen=True, eq=False)
class Camera:
    """Intrinsics ``K`` (3, 3) in pixels, distortion coefficients ``D`` (n,) in OpenCV's order, and the
    ``model`` name (a key of MODELS, unless ``D`` is empty or all zero: no distortion, whatever the name)."""

    K: np.ndarray
    D: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model: str = "plumb_bob"

    def __post_init__(self) -> None:
        K, D = np.asarray(self.K, dtype=float), np.asarray(self.D, dtype=float).reshape(-1)
        if K.shape != (3, 3):
            raise ValueError(f"K: expected shape (3, 3), found {K.shape}")
        if D.any() and self.model not in MODELS:
            raise ValueError(f"distortion model {self.model!r}: expected one of {', '.join(MODELS)}")
        if D.any() and len(D) not in MODELS[self.model]:
            counts = " or ".join(map(str, MODELS[self.model]))
            raise ValueError(f"distortion model {self.model!r} takes {counts} coefficients, found {len(D)}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", D)

    @property
    def distorted(self) -> bool:
        """Whether the lens distorts (some coefficient is not zero)."""
        return bool(self.D.any())


#: A Camera, or a bare K (3, 3) for a camera without distortion.
Intrinsics = Camera | np.ndarray


def camera(intrinsics: Intrinsics) -> Camera:
    """``intrinsics`` as a Camera (a bare K (3, 3) becomes one without distortion)."""
    return intrinsics if isinstance(intrinsics, Camera) else Camera(np.asarray(intrinsics, dtype=float))


def project(intrinsics: Intrinsics, p_cam: np.ndarray) -> np.ndarray:
    """Pixel coordinates (..., 2) [u, v] of camera-frame points ``p_cam`` (..., 3) with z > 0."""
    cam = camera(intrinsics)
    p = np.asarray(p_cam, dtype=float)
    if not cam.distorted:
        uvw = p @ cam.K.T
        return uvw[..., :2] / uvw[..., 2:3]
    flat = p.reshape(-1, 1, 3)
    if len(flat) == 0:
        return np.zeros((*p.shape[:-1], 2))
    rvec = tvec = np.zeros(3)
    if cam.model == "equidistant":
        uv, _ = cv2.fisheye.projectPoints(flat, rvec, tvec, cam.K, cam.D)
    else:
        uv, _ = cv2.projectPoints(flat, rvec, tvec, cam.K, cam.D)
    return uv.reshape(*p.shape[:-1], 2)


def normalised(intrinsics: Intrinsics, uv: np.ndarray) -> np.ndarray:
    """The undistorted normalised image coordinates (..., 2) [x/z, y/z] of pixel coordinates ``uv`` (..., 2)."""
    cam = camera(intrinsics)
    uv = np.asarray(uv, dtype=float)
    if not cam.distorted:
        return np.stack(
            [(uv[..., 0] - cam.K[0, 2]) / cam.K[0, 0], (uv[..., 1] - cam.K[1, 2]) / cam.K[1, 1]], -1
        )
    flat = uv.reshape(-1, 1, 2)
    if len(flat) == 0:
        return np.zeros(uv.shape)
    if cam.model == "equidistant":
        xy = cv2.fisheye.undistortPoints(flat, cam.K, cam.D, criteria=_UNDISTORT)
    else:
        xy = cv2.undistortPoints(flat, cam.K, cam.D, criteria=_UNDISTORT)
    return xy.reshape(uv.shape)


def backproject(intrinsics: Intrinsics, uv: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Camera-frame points (..., 3) from pixel coordinates ``uv`` (..., 2) and depths ``z_m`` (...): the
    pixels are undistorted first, then scaled by their depth along z."""
    z = np.asarray(z_m, dtype=float)
    xy = normalised(intrinsics, uv)
    return np.stack([xy[..., 0] * z, xy[..., 1] * z, z], axis=-1)


def depth_points(
    intrinsics: Intrinsics, depth_m: np.ndarray, mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The valid pixels of a depth image (H, W) in metres (0 = invalid), optionally within ``mask`` (H, W) bool,
    as camera-frame points (N, 3) and their integer pixel coordinates (N, 2) [u, v], in row-major order."""
    valid = np.asarray(depth_m) > 0
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)
    v, u = np.nonzero(valid)
    uv = np.stack([u, v], axis=-1)
    return backproject(intrinsics, uv, np.asarray(depth_m)[v, u]), uv
