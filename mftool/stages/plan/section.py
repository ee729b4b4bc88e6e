"""The held section modelled as a cylinder (a single view sees only its near side): its axis, centre line and
radius from the tool's points near q_grasp, and the Franka Hand's poses that hold its centre line.

The axis is the held points' principal axis; the radius and centre line come from a circle fitted to the
points across it (algebraically, then geometrically: the algebraic fit shrinks a partly seen circle), within
``slice_m`` of q_grasp along the axis. Where part of a handle is missing from the cloud the principal axis
can turn away from the handle: :mod:`.grasp` then samples from the points themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mftool.geometry import se3, so3
from mftool.geometry.target_frame import principal_axes


@dataclass(frozen=True)
class Section:
    """The held part as a cylinder: unit ``axis`` (3,), a point ``centre`` (3,) on its centre line, and
    ``radius_m``."""

    axis: np.ndarray
    centre: np.ndarray
    radius_m: float


def fit_section(held: np.ndarray, q_grasp: np.ndarray, slice_m: float) -> Section:
    """The cylinder of the held points ``held`` (H, 3) around q_grasp (3,); the centre is the centre line's
    point nearest q_grasp."""
    c, axes, _ = principal_axes(held)
    a, e1, e2 = axes[:, 0], axes[:, 1], axes[:, 2]
    near = np.abs((held - q_grasp) @ a) <= slice_m
    if near.sum() >= 5:
        held = held[near]
    uv = np.stack([(held - c) @ e1, (held - c) @ e2], axis=-1)
    A = np.concatenate([2 * uv, np.ones((len(uv), 1))], axis=1)
    (u0, v0, k), *_ = np.linalg.lstsq(A, np.sum(uv**2, axis=1), rcond=None)
    r0 = float(np.sqrt(max(k + u0**2 + v0**2, 1e-12)))
    fit = least_squares(lambda x: np.linalg.norm(uv - x[:2], axis=1) - x[2], [u0, v0, r0], method="lm")
    u0, v0, radius = float(fit.x[0]), float(fit.x[1]), float(abs(fit.x[2]))
    line = c + u0 * e1 + v0 * e2
    return Section(a, line + np.dot(q_grasp - line, a) * a, radius)


def section_frames(
    section: Section, turns: int, offsets_m: tuple[float, ...], backoffs_m: tuple[float, ...]
) -> np.ndarray:
    """End-effector poses (C, 4, 4) holding the section's centre line, the fingers closing across it: from the
    side (every ``turns`` step about the axis) or along it from either end (the fingers either side), at
    ``offsets_m`` along it and ``backoffs_m`` back along the approach (the pads still span the centre line)."""
    x = section.axis
    ref = np.array([1.0, 0.0, 0.0]) if abs(x[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    z0 = np.cross(x, ref)
    z0 /= np.linalg.norm(z0)
    out = []
    for k in range(turns):
        turn = so3.exp(2 * np.pi * k / turns * x)
        z = turn @ z0
        frames = [np.stack([x, np.cross(z, x), z], axis=-1)]
        for end in (x, -x):
            y = turn @ z0
            frames.append(np.stack([np.cross(y, end), y, end], axis=-1))
        for R in frames:
            for d in offsets_m:
                for h in backoffs_m:
                    out.append(se3.make(R, section.centre + d * x - h * R[:, 2]))
    return np.array(out)
