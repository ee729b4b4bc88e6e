"""The simulated RGB-D camera: realistic pinhole intrinsics, look-at poses, and the two fixed camera placements.

Intrinsics are those of an Azure Kinect colour camera in its 1280x720 mode (a typical factory calibration:
fx = 605.9, fy = 605.7, cx = 639.6, cy = 366.5 px, about 93 x 61 degrees field of view, distortion
neglected), scaled to the output width; another aspect ratio crops or pads the image rows about the centre,
as the sensor's other modes do. Camera frames follow OpenCV: x right, y down, z forward, metres.
"""

from __future__ import annotations

import numpy as np

from mftool.errors import InputError
from mftool.geometry import se3

#: Azure Kinect colour camera, 1280x720 mode: (width, height, fx, fy, cx, cy) in pixels.
AZURE_KINECT_720P = (1280, 720, 605.9, 605.7, 639.6, 366.5)

#: The human-demo camera in the "table" world (table top z = 0, y away from the camera toward the
#: demonstrator): 0.34 m above the table, 0.40 m in front of the workspace centre, about 40 degrees down.
DEMO_EYE_M = (0.0, -0.36, 0.33)
DEMO_LOOK_AT_M = (0.0, 0.10, 0.0)

#: The robot-scene camera in the "base" frame: in front of the workspace (x in [0.35, 0.70] m), 0.48 m above
#: the table, looking back toward the robot about 48 degrees down.
SCENE_EYE_M = (0.95, 0.0, 0.48)
SCENE_LOOK_AT_M = (0.52, 0.0, 0.0)


def parse_size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> (640, 360); an InputError names the bad value."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 640x360") from None
    return w, h


def intrinsics(width: int, height: int) -> np.ndarray:
    """K (3, 3) for a ``width`` x ``height`` image from the Azure Kinect 720p calibration.

    The focal lengths scale with width / 1280; the principal point scales about pixel centres, and rows are
    cropped (or padded) symmetrically when the aspect ratio is not 16:9.
    """
    w0, h0, fx, fy, cx, cy = AZURE_KINECT_720P
    s = width / w0
    return np.array(
        [
            [fx * s, 0.0, (cx + 0.5) * s - 0.5],
            [0.0, fy * s, (cy + 0.5) * s - 0.5 - (h0 * s - height) / 2.0],
            [0.0, 0.0, 1.0],
        ]
    )


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_from_cam (4, 4) for an OpenCV camera at ``eye`` (3,) looking at ``target`` (3,); image rows
    point along -``up`` (3,)."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: viewing direction is parallel to up")
    x /= np.linalg.norm(x)
    return se3.make(np.stack([x, np.cross(z, x), z], axis=-1), eye)


def demo_camera() -> np.ndarray:
    """T_table_from_cam (4, 4) of the fixed human-demo camera."""
    return look_at(DEMO_EYE_M, DEMO_LOOK_AT_M)


def scene_camera() -> np.ndarray:
    """T_base_from_cam (4, 4) of the fixed robot-scene camera."""
    return look_at(SCENE_EYE_M, SCENE_LOOK_AT_M)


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
