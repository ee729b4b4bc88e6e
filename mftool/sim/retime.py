"""Time scaling of a sampled end-effector path to the Panda's Cartesian limits (the expert's retiming).

The path keeps its shape and only its timing changes: each stretch of it that moves too fast is slowed by a
smooth factor, and the slowed path is resampled at the plan's frame rate.

1. The samples (t_s, T) are joined by a C2 curve: a cubic spline through the positions and a rotation
   spline (continuous angular rate and acceleration) through the rotations.
2. Each interval i of the original samples lasts k[i] times as long (k >= 1, all 1 at first); the new time
   of every sample is the running sum, and the intervals between the samples to keep (keyframes, the first
   and the last) are stretched a little more so that each lasts a whole number of frames: the kept samples
   land exactly on frames.
3. The curve is sampled at the new frames through a monotone (PCHIP) map from new to original time, and
   its rates measured as the gates measure them (:func:`mftool.robot.ee_rates`). Where a rate exceeds
   MARGIN times its limit, k grows there by the ratio (by its square root for an acceleration, which scales
   with the square of time), widened and smoothed over SMOOTH_S so the slowing fades in and out; repeat.

Deterministic: the same samples give the same retimed path.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator
from scipy.ndimage import gaussian_filter1d, maximum_filter1d
from scipy.spatial.transform import Rotation, RotationSpline

from mftool import robot
from mftool.geometry import se3

#: The share of each Cartesian limit the retimed path may use.
MARGIN = 0.9
#: How gradually a slowing fades in and out (s, the smoothing's standard deviation).
SMOOTH_S = 0.04
#: Each step grows k by this much beyond the measured ratio, so the iteration ends in a few steps.
OVERSHOOT = 1.02
MAX_ITERATIONS = 30


def excess(rates: robot.EeRates, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """How many times too fast the path is: per interval (N-1,), the larger of its speed and turn rate over
    ``margin`` times their limits; per inner sample (N-2,), the square root of the larger acceleration
    ratio (the slowing that would bring it to the limit)."""
    v = np.maximum(
        rates.speed_mps / (margin * robot.MAX_SPEED_MPS),
        rates.turn_rps / (margin * robot.MAX_ANGULAR_SPEED_RPS),
    )
    a = np.maximum(
        rates.accel_mps2 / (margin * robot.MAX_ACCEL_MPS2),
        rates.angular_accel_rps2 / (margin * robot.MAX_ANGULAR_ACCEL_RPS2),
    )
    return v, np.sqrt(a)


def _frames(tau: np.ndarray, keep: np.ndarray, fps: float) -> np.ndarray:
    """New sample times ``tau`` (N,) with each interval between kept samples stretched to whole frames."""
    out = tau.copy()
    start = 0.0
    for a, b in itertools.pairwise(keep):
        d = tau[b] - tau[a]
        d_frames = np.ceil(d * fps - 1e-6) / fps
        out[a : b + 1] = start + (tau[a : b + 1] - tau[a]) * (d_frames / d if d > 0 else 1.0)
        start += d_frames
    return out


def retime(
    t_s: np.ndarray,
    T: np.ndarray,
    keep: Sequence[int],
    *,
    fps: float,
    margin: float = MARGIN,
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The path of poses ``T`` (N, 4, 4) at times ``t_s`` (N,) s, slowed where it exceeds ``margin`` times
    the Panda's Cartesian limits and resampled at ``fps``: times (M,) from 0, poses (M, 4, 4), and the new
    indices of the samples ``keep`` (indices into the N samples, in increasing order), whose poses are
    unchanged."""
    t_s, T = np.asarray(t_s, dtype=float), np.asarray(T, dtype=float)
    keep_all = np.unique(np.concatenate([[0, len(t_s) - 1], np.asarray(keep, dtype=int)]))
    pos = CubicSpline(t_s, T[:, :3, 3], axis=0)
    rot = RotationSpline(t_s, Rotation.from_matrix(T[:, :3, :3]))
    dt = np.diff(t_s)
    k = np.ones(len(dt))
    width = max(1, round(3 * SMOOTH_S / float(np.median(dt))))  # in original intervals
    for _ in range(MAX_ITERATIONS):
        tau = _frames(np.concatenate([[0.0], np.cumsum(k * dt)]), keep_all, fps)
        n = round(float(tau[-1]) * fps) + 1
        new_t = np.arange(n) / fps
        orig_t = np.clip(PchipInterpolator(tau, t_s)(new_t), t_s[0], t_s[-1])
        T_new = se3.make(rot(orig_t).as_matrix(), pos(orig_t))
        index = np.round(tau[keep_all] * fps).astype(int)
        T_new[index] = T[keep_all]
        v, a = excess(robot.ee_rates(new_t, T_new), margin)
        if max(v.max(initial=0.0), a.max(initial=0.0)) <= 1.0:
            return new_t, T_new, [int(index[np.searchsorted(keep_all, i)]) for i in keep]
        # Back to the original intervals: each new interval's and inner sample's ratio, at its original time.
        grow = np.ones(len(dt))
        at_v = np.clip(np.searchsorted(t_s, 0.5 * (orig_t[:-1] + orig_t[1:])) - 1, 0, len(dt) - 1)
        at_a = np.clip(np.searchsorted(t_s, orig_t[1:-1]) - 1, 0, len(dt) - 1)
        np.maximum.at(grow, at_v, v)
        np.maximum.at(grow, at_a, a)
        grow = np.where(grow > 1.0, grow * OVERSHOOT, 1.0)
        k *= np.maximum(1.0, gaussian_filter1d(maximum_filter1d(grow, 2 * width + 1), width / 3))
    raise RuntimeError(f"retiming did not reach the Cartesian limits in {MAX_ITERATIONS} steps")
