"""Sensor noise for simulated RGB-D frames, modelled on an Azure Kinect (time-of-flight) tabletop recording.

Depth becomes 16UC1 millimetres (0 = invalid), quantised to 1 mm, with what a time-of-flight camera registered
to a colour camera shows. Everything follows the return signal ``ir * cos_incidence * (ref_range_m / z)^2``
(the material's infrared return, Lambert's cosine and the fall-off with range; 1 for a matte light surface
facing the camera at ``ref_range_m``), not the RGB colour:

- smooth noise, as from a coarser time-of-flight grid upsampled into the colour image: Gaussian cells
  ``cell_deg`` apart, blurred over 0.8 cell and bilinearly upsampled, redrawn every frame, of std
  ``sigma_m * signal^-sigma_exponent`` (it grows with range as about z^1.4, and on dark or oblique surfaces);
- a slow drift of the whole image, an Ornstein-Uhlenbeck process of std ``drift_std_m`` and time constant
  ``drift_time_s`` carried by :class:`DepthSensor` across a recording's frames (exact for any frame interval,
  so its statistics do not depend on the frame rate);
- clustered dropout where the signal is weak (below ``weak_signal``: black or specular materials, grazing
  incidence, long range) and none on a well-lit surface: no random holes;
- a dropout ring just outside near objects: within ``edge_band_deg`` of a depth jump larger than
  ``edge_jump_m`` pixels fly to a depth between the two sides (``flying_fraction``), and those on the far
  side drop out (``edge_dropout``, clustered); the near side (the object) keeps its depth;
- an occlusion shadow beside near objects: the depth camera sits ``baseline_m`` to the colour camera's left
  (-x), so background it cannot see next to a nearer surface (on the +u side) has no depth. An effective
  baseline, tuned: with the Azure Kinect's 32 mm the ring outside a lifted tool lost 30-45 % (real: 12.5 %);
- invalid pixels outside ``[min_range_m, max_range_m]`` and wherever nothing was hit (the room);
- invalid pixels outside the depth camera's field of view once depth is registered to the colour image
  (``fov_deg``; None: unlimited), its optical axis tilted ``fov_tilt_deg`` = 6 degrees down from the colour
  camera's (the hardware specification). The default is the Azure Kinect's WFOV 2x2-binned mode, 120 x 120
  degrees and 0.25-2.88 m, the mode of the real recording this model is tuned to: it covers the whole
  colour frame, so what is invalid is the background beyond range and weak returns (a demo 40-47 %, the real
  recording 42-46 %). The NFOV mode (75 x 65 degrees, k4arecorder's default; ``mftool sim demo --preset
  kinect-nfov``) covers the middle 73 % of the 1280x720 colour frame's width and leaves a band about
  5 degrees tall at the top, 34 % of the pixels in all (a rectangle: the hexagonal corners of the real
  NFOV are left out); with it a demo is 56-61 % invalid.

Tuned to the real pour recording (issue 7, /work/shared/notes/sim.md) with ``bench/realism.py``, the demo
camera placed as the real one (0.43 m above the table, 67 degrees from its normal): on the sim's wood table
(IR 0.59) 0.54 m deep (incidence cos 0.69, signal 0.35) the per-frame plane residual is 1.65 mm (real
1.6-1.8) with a neighbour correlation of 0.945 at 1280x720 (real 0.95), the per-pixel temporal std 2.2 mm
(2.2-2.6) and the whole patch drifts 1.5 mm std, 6.6 mm range over the video (1.5-2, 5-7); no table pixel
drops out (none). The 5 px ring just outside the mug loses 12.0 % (12.5 %); inside the mug's mask eroded
3 px 0.27 % drop out (0.1 %), nearly all (1,902 of 1,905 pixels over the seed-0 pour) in the edge band on
the far side of its rim and handle (``edge_dropout`` 0.3 gave 15.8 % and 0.39 %). A dark cloth of IR 0.06 gives 7 mm and 17 % holes (6-7 mm, 19 %), a mirror (IR 0) no depth.

Colour gets a slight optical blur and per-pixel read noise. All draws come from the ``numpy.random.Generator``
passed in (a :class:`DepthSensor` draws from the one it was made with), so a seeded generator gives identical
frames.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.special import ndtr, ndtri

from mftool.sim import camera


@dataclass(frozen=True)
class DepthNoise:
    """Parameters of the depth noise model (units in the names; probabilities in [0, 1]; the signal is
    ``ir * cos_incidence * (ref_range_m / z)^2``)."""

    sigma_m: float = 0.0007  # smooth noise std at signal 1 (1.65 mm on the real table patch's 0.35)
    sigma_exponent: float = 0.7  # std grows as signal^-0.7 (a dark cloth of IR 0.06: 7 mm)
    ref_range_m: float = 0.5  # range at which a matte light surface facing the camera has signal 1
    cell_deg: float = 0.35  # pitch of the coarse grid the smooth noise and the hole clusters come from
    drift_std_m: float = 0.0024  # std of the whole image's drift
    drift_time_s: float = 2.5  # its time constant
    weak_signal: float = 0.06  # below it holes appear, (1 - signal / weak_signal)^2 of the pixels
    baseline_m: float = 0.005  # effective depth-colour baseline of the occlusion shadow
    edge_jump_m: float = 0.015  # a depth jump larger than this is an edge
    edge_band_deg: float = 0.2  # width of the band either side of an edge
    edge_dropout: float = 0.2  # share of the band's far side that drops out
    flying_fraction: float = 0.08  # share of the band that flies between the two sides
    min_range_m: float = 0.25
    max_range_m: float = 2.88
    fov_deg: tuple[float, float] | None = (120.0, 120.0)
    fov_tilt_deg: float = 6.0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


class DepthSensor:
    """One depth camera through one recording: the model, the generator its draws come from, and the
    drift of the whole image (m), advanced with each frame's time. Make one per recording."""

    def __init__(self, model: DepthNoise, rng: np.random.Generator) -> None:
        self.model = model
        self._rng = rng
        self._drift_m = model.drift_std_m * float(rng.standard_normal())
        self._t_s: float | None = None

    def depth(
        self,
        depth_m: np.ndarray,
        ir: np.ndarray,
        cos_incidence: np.ndarray,
        t_s: float,
        K: np.ndarray | None = None,
    ) -> np.ndarray:
        """The frame at time ``t_s`` (s, increasing): :func:`noisy_depth` offset by the drift then."""
        if self._t_s is not None:
            decay = np.exp(-(t_s - self._t_s) / self.model.drift_time_s)
            kick = self.model.drift_std_m * np.sqrt(1.0 - decay * decay) * float(self._rng.standard_normal())
            self._drift_m = decay * self._drift_m + kick
        self._t_s = t_s
        return noisy_depth(depth_m, ir, cos_incidence, self._rng, self.model, K, offset_m=self._drift_m)


def _smooth_normal(rng: np.random.Generator, shape: tuple[int, int], cell_px: float) -> np.ndarray:
    """A unit-variance Gaussian field (H, W) float32 correlated over about ``cell_px`` pixels: Gaussian cells
    blurred over 0.8 cell and bilinearly upsampled."""
    h, w = shape
    low = rng.standard_normal((int(h / cell_px) + 3, int(w / cell_px) + 3), dtype=np.float32)
    low = cv2.GaussianBlur(low, (0, 0), 0.8)
    field = cv2.resize(
        low, (round(low.shape[1] * cell_px), round(low.shape[0] * cell_px)), interpolation=cv2.INTER_LINEAR
    )
    field = field[:h, :w]
    return field / np.float32(field.std() + 1e-12)


def _edge_band(depth_m: np.ndarray, jump_m: float, band_px: int) -> np.ndarray:
    """Pixels (H, W) bool within ``band_px`` of a depth jump larger than ``jump_m`` (hit/no-hit included)."""
    big = np.where(depth_m > 0, depth_m, np.float32(10.0))
    kernel = np.ones((3, 3), np.uint8)
    jump = (cv2.dilate(big, kernel) - cv2.erode(big, kernel)) > jump_m
    k = 2 * band_px + 1
    return cv2.dilate(jump.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)


def occluded(depth_m: np.ndarray, disparity_px_m: float) -> np.ndarray:
    """Pixels (H, W) bool that a depth camera ``disparity_px_m`` / fx metres to the colour camera's left
    cannot see, as a nearer surface to their left (-u) hides them: pixel u at disparity d(u) = b fx / z is
    hidden when some j < u has d(j) - d(u) > u - j, i.e. when max over j < u of d(j) + j exceeds d(u) + u."""
    hit = depth_m > 0
    reach = np.divide(np.float32(disparity_px_m), depth_m, out=np.zeros(depth_m.shape, np.float32), where=hit)
    reach += np.arange(depth_m.shape[1], dtype=np.float32)
    before = np.empty_like(reach)
    before[:, 0] = -1.0
    np.maximum.accumulate(reach[:, :-1], axis=1, out=before[:, 1:])
    return (before > reach + np.float32(0.5)) & hit


def in_depth_fov(
    K: np.ndarray, shape: tuple[int, int], fov_deg: tuple[float, float], tilt_deg: float
) -> np.ndarray:
    """Pixels (H, W) bool of a colour image with intrinsics ``K`` (3, 3) whose rays a depth camera at the same
    centre sees: field of view ``fov_deg`` (horizontal, vertical) degrees, optical axis tilted ``tilt_deg``
    down (toward +v) from the colour camera's. Read-only (cached: it is the same for every frame)."""
    return _in_depth_fov(np.asarray(K, float).tobytes(), tuple(shape), tuple(fov_deg), float(tilt_deg))


@lru_cache(maxsize=4)
def _in_depth_fov(
    K_bytes: bytes, shape: tuple[int, int], fov_deg: tuple[float, float], tilt_deg: float
) -> np.ndarray:
    K = np.frombuffer(K_bytes).reshape(3, 3)
    h, w = shape
    x = (np.arange(w) - K[0, 2]) / K[0, 0]
    y = (np.arange(h) - K[1, 2]) / K[1, 1]
    c, s = np.cos(np.radians(tilt_deg)), np.sin(np.radians(tilt_deg))
    den = y * s + c  # each row's ray z in the depth camera (rays with colour z = 1)
    tan_x, tan_y = np.tan(np.radians(np.asarray(fov_deg) / 2.0))
    inside_y = np.abs((y * c - s) / den) <= tan_y
    seen = (np.abs(x[None, :] / den[:, None]) <= tan_x) & inside_y[:, None]
    seen.flags.writeable = False
    return seen


def signal(depth_m: np.ndarray, ir: np.ndarray, cos_incidence: np.ndarray, ref_range_m: float) -> np.ndarray:
    """The time-of-flight return (H, W) float32 relative to a matte light surface facing the camera at
    ``ref_range_m``: ``ir * cos_incidence * (ref_range_m / z)^2`` (0 where nothing was hit)."""
    z = np.maximum(depth_m, np.float32(1e-3))
    return (ir * cos_incidence * (np.float32(ref_range_m) / z) ** 2).astype(np.float32)


def noisy_depth(
    depth_m: np.ndarray,
    ir: np.ndarray,
    cos_incidence: np.ndarray,
    rng: np.random.Generator,
    model: DepthNoise = DepthNoise(),
    K: np.ndarray | None = None,
    *,
    offset_m: float = 0.0,
) -> np.ndarray:
    """A sensor-like depth image (H, W) uint16 in millimetres (0 = invalid) from clean z-depth ``depth_m``
    (H, W) metres (0 = no hit), the surface's infrared return ``ir`` (H, W) in [0, 1] and ``cos_incidence``
    (H, W), registered to a colour camera of intrinsics ``K`` (3, 3; None: the sim's camera.intrinsics at this
    size); ``offset_m`` shifts the whole image (the drift of :class:`DepthSensor`)."""
    z = depth_m.astype(np.float32)
    shape = z.shape
    K = camera.intrinsics(shape[1], shape[0]) if K is None else K
    px_per_deg = float(K[0, 0]) * np.tan(np.radians(1.0))
    valid = (z >= model.min_range_m) & (z <= model.max_range_m)
    if model.fov_deg is not None:
        valid &= in_depth_fov(K, shape, model.fov_deg, model.fov_tilt_deg)
    s = signal(z, ir, cos_incidence, model.ref_range_m)
    sigma = cv2.pow(np.maximum(s, np.float32(0.01)), -model.sigma_exponent) * np.float32(model.sigma_m)
    cell_px = max(1.0, model.cell_deg * px_per_deg)
    out = z + np.float32(offset_m) + sigma * _smooth_normal(rng, shape, cell_px)

    # The edge band: a few pixels fly between the two sides, the far side drops out (clustered, below).
    band_px = max(1, round(model.edge_band_deg * px_per_deg))
    kernel = np.ones((2 * band_px + 1,) * 2, np.uint8)
    band = np.flatnonzero(_edge_band(z, model.edge_jump_m, band_px) & valid)
    near = cv2.erode(np.where(valid, z, np.float32(10.0)), kernel).ravel()[band]
    far = cv2.dilate(z, kernel).ravel()[band]
    fly = rng.random(len(band), dtype=np.float32) < model.flying_fraction
    out.ravel()[band[fly]] = near[fly] + rng.random(int(fly.sum()), dtype=np.float32) * (far - near)[fly]
    behind = band[~fly & (z.ravel()[band] > near + np.float32(model.edge_jump_m))]

    # Holes come in clusters of a cell or so: one smooth Gaussian field against each pixel's normal quantile.
    clustered = _smooth_normal(rng, shape, cell_px).ravel()
    drop = occluded(z, model.baseline_m * float(K[0, 0]))
    drop.ravel()[behind[clustered[behind] < ndtri(model.edge_dropout)]] = True
    weak = np.flatnonzero(valid & (s < model.weak_signal))
    p_weak = (1.0 - s.ravel()[weak] / np.float32(model.weak_signal)) ** 2
    drop.ravel()[weak[ndtr(clustered[weak]) < p_weak]] = True
    mm = np.clip(np.rint(out * np.float32(1000.0)), 1, 65535).astype(np.uint16)
    mm[drop | ~valid] = 0
    return mm


def clean_depth(depth_m: np.ndarray) -> np.ndarray:
    """Noise-free depth (H, W) uint16 millimetres, rounded; 0 where nothing was hit."""
    return np.clip(np.round(depth_m * 1000.0), 0, 65535).astype(np.uint16)


def noisy_color(rgb: np.ndarray, rng: np.random.Generator, *, read_noise: float = 1.8) -> np.ndarray:
    """RGB (H, W, 3) uint8 with an optical blur (sigma 0.6 px) and Gaussian read noise (std in 8-bit levels)."""
    blurred = cv2.GaussianBlur(rgb, (0, 0), 0.6)
    noise = rng.standard_normal(rgb.shape, dtype=np.float32) * np.float32(read_noise)
    return cv2.add(blurred, noise, dtype=cv2.CV_8U)
