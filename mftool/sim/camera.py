"""The simulated RGB-D camera: realistic pinhole intrinsics, camera presets, look-at poses, and the two fixed
camera placements.

Without a preset, intrinsics are those of an Azure Kinect colour camera in its 1280x720 mode (a typical
factory calibration: fx = 605.9, fy = 605.7, cx = 639.6, cy = 366.5 px, about 93 x 61 degrees field of
view, distortion neglected), scaled to the output width; another aspect ratio crops or pads the image rows
about the centre, as the sensor's other modes do. A :class:`CameraPreset` names a real recorder's colour
intrinsics, frame rate and depth footprint (:data:`PRESETS`). Camera frames follow OpenCV: x right, y
down, z forward, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mftool.errors import InputError
from mftool.geometry import se3

#: Azure Kinect colour camera, 1280x720 mode: (width, height, fx, fy, cx, cy) in pixels.
AZURE_KINECT_720P = (1280, 720, 605.9, 605.7, 639.6, 366.5)


@dataclass(frozen=True)
class CameraPreset:
    """A real recorder's colour camera and depth footprint.

    ``width`` x ``height`` px at ``fps`` frames per second is the recorder's own mode; ``fx, fy, cx, cy``
    (px) are the colour intrinsics at that size. The depth camera, registered to the colour image, sees
    ``depth_fov_deg`` (horizontal, vertical) degrees about an axis tilted ``depth_tilt_deg`` down from the
    colour camera's, from ``depth_min_range_m`` to ``depth_max_range_m``. A camera with a narrower view than
    the Azure Kinect's stands ``standoff_m`` farther back (horizontally; same height and axis angle) in
    demos and scenes, so that it frames the same table (:func:`demo_camera`, :func:`scene_camera`).
    """

    name: str
    width: int
    height: int
    fps: float
    fx: float
    fy: float
    cx: float
    cy: float
    depth_fov_deg: tuple[float, float]
    depth_tilt_deg: float
    depth_min_range_m: float
    depth_max_range_m: float
    description: str
    standoff_m: float = 0.0

    def depth_footprint(self) -> dict[str, object]:
        """The fields of a ``noise.DepthNoise`` that this preset sets: field of view, tilt and range."""
        return {
            "fov_deg": self.depth_fov_deg,
            "fov_tilt_deg": self.depth_tilt_deg,
            "min_range_m": self.depth_min_range_m,
            "max_range_m": self.depth_max_range_m,
        }


_KINECT_COLOR = dict(zip(("width", "height", "fx", "fy", "cx", "cy"), AZURE_KINECT_720P, strict=True))

#: The camera presets by name. The Azure Kinect's depth camera is tilted 6 degrees down from its colour
#: camera (hardware specification); the RealSense's depth and colour axes are parallel. The noise model stays
#: the time-of-flight one of :mod:`mftool.sim.noise` for every preset (a D435's stereo depth has its error
#: growing with the square of range and no multipath dropout; that is not modelled).
PRESETS = {
    p.name: p
    for p in (
        CameraPreset(
            name="kinect-720p",
            fps=15.0,
            **_KINECT_COLOR,
            depth_fov_deg=(120.0, 120.0),
            depth_tilt_deg=6.0,
            depth_min_range_m=0.25,
            depth_max_range_m=2.88,
            description="Azure Kinect colour camera with WFOV 2x2-binned depth, which covers the whole colour "
            "frame; its recorders also run at 7.5 fps; the camera used without a preset (there at 640x360)",
        ),
        CameraPreset(
            name="kinect-nfov",
            fps=15.0,
            **_KINECT_COLOR,
            depth_fov_deg=(75.0, 65.0),
            depth_tilt_deg=6.0,
            depth_min_range_m=0.25,
            depth_max_range_m=2.2,
            description="Azure Kinect colour camera with NFOV depth, which leaves the sides and the top of "
            "the colour frame without depth (k4arecorder's default mode)",
        ),
        CameraPreset(
            name="realsense-480p",
            width=640,
            height=480,
            fps=30.0,
            fx=615.0,
            fy=615.0,
            cx=320.0,
            cy=240.0,
            depth_fov_deg=(87.0, 58.0),
            depth_tilt_deg=0.0,
            depth_min_range_m=0.3,
            depth_max_range_m=3.0,
            description="RealSense D435-like colour camera and depth footprint (the depth noise stays the "
            "time-of-flight model); it stands farther back than the Kinect for its narrower colour view",
            standoff_m=0.25,
        ),
    )
}

#: The real tabletop recording's camera: its height above the table plane and its optical axis' angle from
#: the table normal (23 degrees below the horizontal), and how far (horizontally) from the camera that axis
#: meets the table.
REAL_HEIGHT_M = 0.43
REAL_AXIS_FROM_NORMAL_DEG = 67.0
_AXIS_REACH_M = REAL_HEIGHT_M * math.tan(math.radians(REAL_AXIS_FROM_NORMAL_DEG))

#: The human-demo camera in the "table" world (table top z = 0, y away from the camera toward the
#: demonstrator), at the real camera's height and angle: objects about the table origin are 0.6-0.7 m away
#: (the real tool: 0.63 m) in the lower half of the image. Nearer, a cutting board's front edge would leave
#: the bottom of the image (0.47 m back from the origin it stays 2-4 px inside at 640x360).
DEMO_EYE_M = (0.0, -0.47, REAL_HEIGHT_M)
DEMO_LOOK_AT_M = (0.0, -0.47 + _AXIS_REACH_M, 0.0)

#: The robot-scene camera in the "base" frame, at the real camera's height and angle beyond the far end of
#: the workspace (x in [0.35, 0.70] m), looking back toward the robot: the workspace lies in the lower half
#: of the image, 0.6-1.0 m away.
SCENE_EYE_M = (1.15, 0.0, REAL_HEIGHT_M)
SCENE_LOOK_AT_M = (1.15 - _AXIS_REACH_M, 0.0, 0.0)


def preset(name: str) -> CameraPreset:
    """The preset called ``name``; an InputError names the flag and lists the presets."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(
            f"--preset {name}: unknown camera preset; expected one of {', '.join(PRESETS)}"
        ) from None


def parse_size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> (640, 360); an InputError names the bad value."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 640x360") from None
    return w, h


def intrinsics(width: int, height: int, preset: CameraPreset | None = None) -> np.ndarray:
    """K (3, 3) for a ``width`` x ``height`` image from ``preset``'s calibration (None: the Azure Kinect 720p).

    The focal lengths scale with width / the preset's width; the principal point scales about pixel centres,
    and rows are cropped (or padded) symmetrically when the aspect ratio is not the preset's.
    """
    w0, h0, fx, fy, cx, cy = (
        AZURE_KINECT_720P
        if preset is None
        else (preset.width, preset.height, preset.fx, preset.fy, preset.cx, preset.cy)
    )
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


def _stood_back(eye_m: tuple, look_at_m: tuple, preset: CameraPreset | None) -> np.ndarray:
    """look_at of ``eye_m`` (3,) and ``look_at_m`` (3,), both moved ``preset.standoff_m`` back, away from
    where the camera looks (horizontally)."""
    eye, target = np.asarray(eye_m, dtype=float), np.asarray(look_at_m, dtype=float)
    if preset is not None:
        back = (eye - target) * [1.0, 1.0, 0.0]
        back *= preset.standoff_m / np.linalg.norm(back)
        eye, target = eye + back, target + back
    return look_at(eye, target)


def demo_camera(preset: CameraPreset | None = None) -> np.ndarray:
    """T_table_from_cam (4, 4) of the fixed human-demo camera (``preset``: the one that stands back)."""
    return _stood_back(DEMO_EYE_M, DEMO_LOOK_AT_M, preset)


def scene_camera(preset: CameraPreset | None = None) -> np.ndarray:
    """T_base_from_cam (4, 4) of the fixed robot-scene camera (``preset``: the one that stands back)."""
    return _stood_back(SCENE_EYE_M, SCENE_LOOK_AT_M, preset)
