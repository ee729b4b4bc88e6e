"""The held section modelled as a cylinder (a single view sees only its near side): its axis, centre line and
radius from the tool's points near q_grasp, and the Franka Hand's poses that hold its centre line.

The axis is the held points' principal axis. Across it, within ``slice_m`` of q_grasp:

- with the camera's view (:func:`round_section`), the diameter is the width of the tool's outline across
  the view (:func:`mftool.stages.plan.silhouette.outline_extent` on the depth-refined outline through the
  centre line, the median of ``slices`` cuts along the axis), centred where the outline is; the centre
  lies that radius behind the seen front. A single view's depth is a few millimetres noisy, so a circle
  fitted to the quarter or half of it that the camera sees has no stable radius (a 71 mm bottle came out
  127 mm, a 24 mm handle 141 mm); the outline's width is measured across the view, where a depth offset
  does not move it. The section is taken as round when the seen points lie within ``roundness_m``
  (median) of that circle. Its uncertainty: the cuts' spread, the outline's pixel grain and how far the
  seen points' own extent across the view disagrees with the outline's;
- without a view (:func:`fit_section`), a circle fitted to the points across the axis (algebraically, then
  geometrically: the algebraic fit shrinks a partly seen circle).

Where part of a handle is missing from the cloud the principal axis can turn away from the handle:
:mod:`.grasp` then samples from the points themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mftool.geometry import se3, so3
from mftool.geometry.target_frame import principal_axes
from mftool.stages.plan.silhouette import View, outline_extent, pixel_m


@dataclass(frozen=True)
class Section:
    """The held part as a cylinder: unit ``axis`` (3,), a point ``centre`` (3,) on its centre line, and
    ``radius_m``; how uncertain the measurement is (m, one standard deviation): ``diameter_sd_m`` of the
    diameter and ``centre_sd_m`` of the centre line across the fingers."""

    axis: np.ndarray
    centre: np.ndarray
    radius_m: float
    diameter_sd_m: float = 0.0
    centre_sd_m: float = 0.0


def robust_sd(x: np.ndarray) -> float:
    """The standard deviation of ``x`` (n,) from its median absolute deviation (0 for fewer than two)."""
    x = np.asarray(x, dtype=float)
    return 1.4826 * float(np.median(np.abs(x - np.median(x)))) if len(x) > 1 else 0.0


def _near(
    held: np.ndarray, q_grasp: np.ndarray, slice_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The held points (H, 3) within ``slice_m`` of q_grasp (3,) along their principal axis (all of them
    when fewer than 5 are), the held points' centroid (3,), the axis (3,) and the two directions across it
    (2, 3)."""
    c, axes, _ = principal_axes(held)
    a = axes[:, 0]
    near = np.abs((held - q_grasp) @ a) <= slice_m
    return (held[near] if near.sum() >= 5 else held), c, a, axes[:, 1:].T


def fit_section(held: np.ndarray, q_grasp: np.ndarray, slice_m: float) -> Section:
    """The cylinder of the held points ``held`` (H, 3) around q_grasp (3,), fitted to the points alone; the
    centre is the centre line's point nearest q_grasp."""
    held, c, a, (e1, e2) = _near(held, q_grasp, slice_m)
    uv = np.stack([(held - c) @ e1, (held - c) @ e2], axis=-1)
    A = np.concatenate([2 * uv, np.ones((len(uv), 1))], axis=1)
    (u0, v0, k), *_ = np.linalg.lstsq(A, np.sum(uv**2, axis=1), rcond=None)
    r0 = float(np.sqrt(max(k + u0**2 + v0**2, 1e-12)))
    fit = least_squares(lambda x: np.linalg.norm(uv - x[:2], axis=1) - x[2], [u0, v0, r0], method="lm")
    u0, v0, radius = float(fit.x[0]), float(fit.x[1]), float(abs(fit.x[2]))
    line = c + u0 * e1 + v0 * e2
    # The fit's covariance: the residuals' variance through the inverse of the Gauss-Newton normal matrix.
    dof = max(len(uv) - 3, 1)
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * float(np.sum(fit.fun**2)) / dof
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return Section(a, line + np.dot(q_grasp - line, a) * a, radius, 2 * float(sd[2]), float(max(sd[:2])))


def round_section(
    held: np.ndarray,
    q_grasp: np.ndarray,
    slice_m: float,
    view: View,
    *,
    slices: int = 7,
    reach_m: float = 0.06,
    step_m: float = 0.0005,
    roundness_m: float = 0.002,
) -> Section | None:
    """The cylinder of the held points ``held`` (H, 3, base frame) around q_grasp (3,) in ``view``: its
    diameter the outline's width across the view, its centre line behind the seen front (see the module
    docstring); None when the seen points do not lie on it (not round) or the outline is not found."""
    held, _, a, _ = _near(held, q_grasp, slice_m)
    cam = view.camera_base
    t = (held - q_grasp) @ a
    cuts = [np.abs(t - s) <= slice_m / (2 * slices) for s in np.linspace(-slice_m / 2, slice_m / 2, slices)]
    starts = np.array([np.median(held[c], axis=0) for c in cuts if c.any()]).reshape(-1, 3)
    w = np.cross(a, starts - cam)
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    v = np.cross(w, a)  # across the axis, away from the camera
    r = 0.0
    # At the seen front, then through the centre line: the outline narrows toward the camera.
    for _ in range(2):
        lo, hi = outline_extent(view, starts + r * v, w, reach_m, step_m)
        found = hi - lo > 0
        if not found.any():
            return None
        r = 0.5 * float(np.median((hi - lo)[found]))
    k = np.flatnonzero(found)[np.argsort((hi - lo)[found], kind="stable")[found.sum() // 2]]
    mids = starts + r * v + 0.5 * (lo + hi)[:, None] * w  # each cut's centre, on the centre line's height
    mid = mids[k]
    mid -= np.dot(mid - q_grasp, a) * a
    w = np.cross(a, mid - cam)
    w /= np.linalg.norm(w)
    v = np.cross(w, a)  # across the axis, away from the camera
    d = held - mid
    dw, dv = d @ w, d @ v
    front = np.abs(dw) <= 0.7 * r
    if not front.any():
        return None
    centre = mid + float(np.median(dv[front] + np.sqrt(r**2 - dw[front] ** 2))) * v
    d = held - centre
    off = np.linalg.norm(d - np.outer(d @ a, a), axis=1) - r
    if np.median(np.abs(off)) > roundness_m:
        return None
    # The cuts' spread along the held segment, with the outline's own grain: each edge is somewhere in its
    # pixel (a uniform error of a pixel's width, sd 1 / sqrt(12) of it), so the width's sd is 1 / sqrt(6)
    # pixel and the centre's 1 / sqrt(24). The seen points span the section across the view too (the
    # camera sees its front half, from silhouette edge to edge): half their disagreement with the outline
    # (the sample mallet's 22 mm handle: outline 28 mm, points 20 mm) joins the width's uncertainty.
    px = pixel_m(view, centre)
    seen = np.diff(np.percentile((held - centre) @ w, [2.0, 98.0]))[0]
    diameter_sd = float(np.linalg.norm([robust_sd((hi - lo)[found]), px / np.sqrt(6), 0.5 * (seen - 2 * r)]))
    centre_sd = float(np.hypot(robust_sd((mids[found] - centre) @ w), px / np.sqrt(24)))
    return Section(a, centre, r, diameter_sd, centre_sd)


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
