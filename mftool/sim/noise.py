"""Sensor noise for simulated RGB-D frames, modelled on an Azure Kinect tabletop recording.

Depth becomes 16UC1 millimetres (0 = invalid) with:

- axial noise, std ``sigma_base_m + sigma_quad_m * z^2`` (z in metres; 1.2 mm at 0.5 m, 1.6 mm at 0.7 m on a
  light surface), multiplied by up to ``1 + dark_sigma_gain`` on dark surfaces (4.5 mm at 0.5 m on black);
- an edge band of ``edge_band_px`` pixels either side of depth discontinuities where pixels drop out
  (``edge_dropout``) or fly to a depth between the two sides (``flying_fraction``);
- clustered dropout on surfaces darker than ``dark_albedo`` (up to ``dark_dropout`` for albedo 0), at grazing
  incidence, and rare random holes (``dropout``);
- invalid pixels outside ``[min_range_m, max_range_m]`` and wherever nothing was hit (the room);
- invalid pixels outside the depth camera's field of view once depth is registered to the colour image
  (``fov_deg``; None: unlimited). The default is the Azure Kinect NFOV mode (k4arecorder's default), 75 x 65
  degrees with its optical axis tilted ``fov_tilt_deg`` = 6 degrees down from the colour camera's (the
  hardware specification), in the 1280x720 colour frame of about 93 x 61 degrees: the depth covers the
  middle 73 % of the width and leaves a band about 5 degrees tall at the top, 34 % of the pixels in all (a
  rectangle: the hexagonal corners of the real NFOV and the 3 cm baseline are left out). The range limits
  stay WFOV's 0.25 m minimum (NFOV is rated from 0.5 m, which would drop the demo's objects 0.43-0.53 m
  away).

Without the field of view, about 35 % of the demo pixels and 45 % of the scene pixels were invalid; with it,
demos measure 47-48 % (45-49 % per frame) and scenes 48 % (5 functions, 640x360), nearly all in the
background (the room, the image borders, the demonstrator's dark shirt), as on a real recording (40-50 %);
inside a light tool's mask 3-6 % (mostly its edge band), on a dark knife handle more, and the layouts keep
tool and target inside the field of view. Colour gets a slight optical blur and per-pixel read noise. All draws come from the
``numpy.random.Generator`` passed in, so a seeded generator gives identical frames.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from mftool.sim import camera


@dataclass(frozen=True)
class DepthNoise:
    """Parameters of the depth noise model (units in the names; probabilities in [0, 1])."""

    sigma_base_m: float = 0.0008
    sigma_quad_m: float = 0.0016
    dark_sigma_gain: float = 3.5
    edge_jump_m: float = 0.015
    edge_band_px: int = 3
    edge_dropout: float = 0.10
    flying_fraction: float = 0.06
    dark_albedo: float = 0.45
    dark_dropout: float = 0.8
    grazing_cos: float = 0.12
    dropout: float = 0.003
    min_range_m: float = 0.25
    max_range_m: float = 2.2
    fov_deg: tuple[float, float] | None = (75.0, 65.0)
    fov_tilt_deg: float = 6.0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _clustered(rng: np.random.Generator, shape: tuple[int, int], cell_px: int = 6) -> np.ndarray:
    """Uniform-like values (H, W) in [0, 1] that are correlated over about ``cell_px`` pixels."""
    h, w = shape
    low = rng.random((h // cell_px + 2, w // cell_px + 2)).astype(np.float32)
    return cv2.resize(low, (w, h), interpolation=cv2.INTER_LINEAR)


def _edge_band(depth_m: np.ndarray, jump_m: float, band_px: int) -> np.ndarray:
    """Pixels (H, W) bool within ``band_px`` of a depth jump larger than ``jump_m`` (hit/no-hit included)."""
    big = np.where(depth_m > 0, depth_m, np.float32(10.0))
    kernel = np.ones((3, 3), np.uint8)
    jump = (cv2.dilate(big, kernel) - cv2.erode(big, kernel)) > jump_m
    k = 2 * band_px + 1
    return cv2.dilate(jump.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)


def in_depth_fov(
    K: np.ndarray, shape: tuple[int, int], fov_deg: tuple[float, float], tilt_deg: float
) -> np.ndarray:
    """Pixels (H, W) bool of a colour image with intrinsics ``K`` (3, 3) whose rays a depth camera at the same
    centre sees: field of view ``fov_deg`` (horizontal, vertical) degrees, optical axis tilted ``tilt_deg``
    down (toward +v) from the colour camera's."""
    h, w = shape
    x = (np.arange(w) - K[0, 2]) / K[0, 0]
    y = (np.arange(h) - K[1, 2]) / K[1, 1]
    c, s = np.cos(np.radians(tilt_deg)), np.sin(np.radians(tilt_deg))
    den = y * s + c  # each row's ray z in the depth camera (rays with colour z = 1)
    tan_x, tan_y = np.tan(np.radians(np.asarray(fov_deg) / 2.0))
    inside_y = np.abs((y * c - s) / den) <= tan_y
    return (np.abs(x[None, :] / den[:, None]) <= tan_x) & inside_y[:, None]


def noisy_depth(
    depth_m: np.ndarray,
    albedo: np.ndarray,
    cos_incidence: np.ndarray,
    rng: np.random.Generator,
    model: DepthNoise = DepthNoise(),
    K: np.ndarray | None = None,
) -> np.ndarray:
    """A sensor-like depth image (H, W) uint16 in millimetres (0 = invalid) from clean z-depth ``depth_m``
    (H, W) metres (0 = no hit), surface ``albedo`` (H, W) in [0, 1] and ``cos_incidence`` (H, W), registered
    to a colour camera of intrinsics ``K`` (3, 3; None: the sim's camera.intrinsics at this size)."""
    z = depth_m.astype(np.float32)
    valid = (z >= model.min_range_m) & (z <= model.max_range_m)
    shape = z.shape
    if model.fov_deg is not None:
        K = camera.intrinsics(shape[1], shape[0]) if K is None else K
        valid &= in_depth_fov(K, shape, model.fov_deg, model.fov_tilt_deg)
    darkness = np.clip(1.0 - albedo / model.dark_albedo, 0.0, 1.0)
    sigma = (model.sigma_base_m + model.sigma_quad_m * z * z) * (1.0 + model.dark_sigma_gain * darkness**2)
    out = z + sigma * rng.standard_normal(shape, dtype=np.float32)

    band = _edge_band(z, model.edge_jump_m, model.edge_band_px) & valid
    u = rng.random(shape, dtype=np.float32)
    kernel = np.ones((2 * model.edge_band_px + 1,) * 2, np.uint8)
    near = cv2.erode(np.where(valid, z, np.float32(10.0)), kernel)
    far = cv2.dilate(z, kernel)
    flying = band & (u < model.flying_fraction)
    mix = rng.random(shape, dtype=np.float32)
    out = np.where(flying, near + mix * (far - near), out)

    drop = band & (u >= model.flying_fraction) & (u < model.flying_fraction + model.edge_dropout)
    drop |= _clustered(rng, shape) < model.dark_dropout * darkness**2
    drop |= (cos_incidence < model.grazing_cos) & (rng.random(shape, dtype=np.float32) < 0.5)
    drop |= rng.random(shape, dtype=np.float32) < model.dropout
    keep = valid & ~drop
    return np.where(keep, np.clip(np.round(out * 1000.0), 1, 65535), 0).astype(np.uint16)


def clean_depth(depth_m: np.ndarray) -> np.ndarray:
    """Noise-free depth (H, W) uint16 millimetres, rounded; 0 where nothing was hit."""
    return np.clip(np.round(depth_m * 1000.0), 0, 65535).astype(np.uint16)


def noisy_color(rgb: np.ndarray, rng: np.random.Generator, *, read_noise: float = 1.8) -> np.ndarray:
    """RGB (H, W, 3) uint8 with an optical blur (sigma 0.6 px) and Gaussian read noise (std in 8-bit levels)."""
    blurred = cv2.GaussianBlur(rgb, (0, 0), 0.6)
    noise = rng.standard_normal(rgb.shape, dtype=np.float32) * np.float32(read_noise)
    return cv2.add(blurred, noise, dtype=cv2.CV_8U)
