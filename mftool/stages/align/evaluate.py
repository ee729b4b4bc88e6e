"""The state evaluator of the refinement loop (paper section 3.3): is the predicted function keyframe
functionally valid, and if not, which interaction primitive is at fault?

The paper asks a VLM about the rendered keyframe; that is a plug-in (backend kind ``keyframe_evaluator``,
docs/backends.md). The default, :class:`GeometricEvaluator`, checks the keyframe against the target's points
in the target frame (z up from the support), one check per primitive, in the order the paper's VLM inspects
them, and names the first that fails:

- point: the function point where the function happens (pour: over the target's opening, above its rim;
  cut: on the target's top; scoop: inside its cavity; brush: on its surface; pound: on its highest point);
- axis: the function axis' direction (pour: tilted toward the target, the opening below the tool's centre
  and nearer the target's axis; cut: the blade across, not pointing into the target; scoop, brush and
  pound: not pointing up away from the target);
- plane: the working side facing the target: no part of the tool reaches further below the function point
  than the function allows (the lip, edge, face or bowl is the tool's lowest part); for cut also the blade
  upright (its thinnest direction near the function point within ``blade_max_deg`` of horizontal: a leaning
  blade slides in flat, not edge first);
- collision: no tool point outside the function's contact region touches the target (blamed on the point).
- support: no tool point below the support the target stands on (blamed on the point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import pinhole
from mftool.geometry.function_frame import FunctionFrame
from mftool.geometry.target_frame import principal_axes
from mftool.perception.keypoints import nearest_distances
from mftool.stages.align.symmetry import target_symmetry

#: A tool point this near a target point (m) touches it.
TOUCH_M = 0.004
#: How far below the target's lowest point a tool point may reach before the keyframe sinks it into the
#: support (m): depth noise on both clouds.
SUPPORT_TOLERANCE_M = 0.003
#: More touching points than this outside the contact region is a collision (a few are depth noise).
COLLISION_POINTS = 3
#: The target's highest part (a nail's head) is what lies within PEAK_BAND_M below its PEAK_RANK-th highest
#: point: a nail's head is a handful of points among a block's thousand, which any percentile misses, and the
#: rank skips a stray pixel or two above it.
PEAK_RANK = 3
PEAK_BAND_M = 0.004
#: The function point lies on the highest part when its horizontal distance from that part's centre is at
#: most this (m): a face 1.5 cm or more across still covers a nail's head.
PEAK_REACH_M = 0.01
#: The blade is the tool's points within BLADE_RADIUS_M of the function point, read when at least
#: BLADE_POINTS of them are seen.
BLADE_RADIUS_M = 0.03
BLADE_POINTS = 10


@dataclass(frozen=True)
class KeyframeState:
    """A candidate keyframe as an evaluator sees it, in the target frame: ``frame`` the candidate Pi_func
    (fields (3,)), ``center`` q_center at the keyframe (3,), the test tool's points at the keyframe
    ``tool_points`` (P, 3) and the target's ``target_points`` (Q, 3); for a renderer, the intrinsics ``K``
    (3, 3), ``image_size`` (width, height) pixels and ``T_cam_from_target`` (4, 4)."""

    function: str
    frame: FunctionFrame
    center: np.ndarray
    tool_points: np.ndarray
    target_points: np.ndarray
    K: pinhole.Intrinsics
    image_size: tuple[int, int]
    T_cam_from_target: np.ndarray


@dataclass(frozen=True)
class Verdict:
    """An evaluator's answer: ``valid``; ``reason`` in words; ``blamed`` the primitive at fault ("point",
    "axis" or "plane"; "" when valid); ``score`` in [0, 1], how near valid (1 when valid; the loop keeps the
    best-scoring candidate when none is valid)."""

    valid: bool
    reason: str
    blamed: str = ""
    score: float = 1.0


@dataclass(frozen=True)
class TargetShape:
    """What the checks read off the target's points (target frame, m): the height of its top ``top_z``
    and of its bottom ``floor_z``; its vertical axis ``axis_xy`` (2,) (the centre of its top's outline where
    that is round, else the frame's z axis) and the radius of its opening about it (the top ring)
    ``rim_r``; the horizontal box of its top face ``top_lo``, ``top_hi`` (2,); the horizontal centre of its
    highest part ``peak_xy`` (2,) and that part's height ``peak_z`` (see PEAK_RANK)."""

    top_z: float
    floor_z: float
    axis_xy: np.ndarray
    rim_r: float
    top_lo: np.ndarray
    top_hi: np.ndarray
    peak_xy: np.ndarray
    peak_z: float

    @classmethod
    def of(cls, points: np.ndarray) -> TargetShape:
        """The shape of ``points`` (Q, 3), Q >= 1."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        top = float(np.percentile(p[:, 2], 99))
        face = p[p[:, 2] >= top - 0.01]
        k = len(p) - min(PEAK_RANK, len(p))  # the PEAK_RANK-th highest
        peak_z = float(np.partition(p[:, 2], k)[k])
        peak = p[p[:, 2] >= peak_z - PEAK_BAND_M]
        _, axis = target_symmetry(p)
        return cls(
            top_z=top,
            floor_z=float(np.percentile(p[:, 2], 1)),
            axis_xy=axis,
            rim_r=float(np.percentile(np.linalg.norm(face[:, :2] - axis, axis=1), 90)),
            top_lo=np.percentile(face[:, :2], 2, axis=0),
            top_hi=np.percentile(face[:, :2], 98, axis=0),
            peak_xy=np.median(peak[:, :2], axis=0),
            peak_z=peak_z,
        )

    def height(self, rule: Rule) -> float:
        """The height (m) the function point's height is measured from: the highest part's for a point function
        (pound: the nail's head), else the top's."""
        return self.peak_z if rule.region == "peak" else self.top_z


@dataclass(frozen=True)
class Rule:
    """One function's checks (lengths m). Point: the region (``"opening"``, ``"top"``, ``"cavity"``,
    ``"peak"``) and the function point's height above the target's top, in [``above_lo_m``,
    ``above_hi_m``]. Axis: the function axis' upward component at most ``axis_max_up`` (sine of the angle
    above horizontal); with ``toward`` the opening must also be nearer the target's axis than the tool's
    centre. Plane: no tool point more than ``below_m`` below the function point. Collision: tool points within
    ``contact_m`` of the function point may touch the target. With ``place`` the point primitive's goal is
    put on the region (:func:`region_point`): where the function needs the point on the target itself (a
    nail's head, a block's top), the demo's point, read off another target, would miss it. Plane: the blade
    (see BLADE_RADIUS_M) leans at most ``blade_max_deg`` from upright (90: not checked)."""

    region: str
    above_lo_m: float
    above_hi_m: float
    axis_max_up: float
    below_m: float
    contact_m: float
    toward: bool = False
    place: bool = False
    blade_max_deg: float = 90.0


RULES: dict[str, Rule] = {
    "pour": Rule("opening", 0.0, 0.15, -0.17, 0.02, 0.0, toward=True),
    "cut": Rule("top", -0.03, 0.015, 0.5, 0.01, 0.10, place=True, blade_max_deg=20.0),
    "scoop": Rule("cavity", -0.2, 0.03, 0.5, 0.045, 0.05),
    "brush": Rule("top", -0.015, 0.015, 0.5, 0.01, 0.08),
    "pound": Rule("peak", -0.03, 0.015, 0.5, 0.01, 0.04, place=True),
}


#: A check that fails by this much (its own unit) still earns half its share of the score: 1 cm for lengths,
#: 0.1 for the axis' sine, 10 for touching points.
HALF_SCORE_M = 0.01
HALF_SCORE_SINE = 0.1
HALF_SCORE_POINTS = 10.0

#: A check's answer: "" and 0 when it passes, else why not and by how much (as a share of HALF_SCORE_*).
Finding = tuple[str, float]
PASS: Finding = ("", 0.0)


def _region_miss(rule: Rule, shape: TargetShape, q: np.ndarray) -> tuple[str, float]:
    """Where the function point q (3,) lies off the function's region of the target, and how far (m); ("", 0)
    when it lies over it."""
    if rule.region in ("opening", "cavity"):
        r = float(np.linalg.norm(q[:2] - shape.axis_xy))
        rim = shape.rim_r - (0.005 if rule.region == "cavity" else 0.0)
        where = f"{1e2 * r:.1f} cm from the target's axis, outside its {rule.region} ({1e2 * rim:.1f} cm)"
        return ("", 0.0) if r <= rim else (where, r - rim)
    if rule.region == "top":
        off = np.maximum(shape.top_lo - 0.005 - q[:2], 0.0) + np.maximum(q[:2] - shape.top_hi - 0.005, 0.0)
        d = float(np.linalg.norm(off))
        return ("", 0.0) if d == 0.0 else (f"{1e2 * d:.1f} cm off the target's top face", d)
    d = float(np.linalg.norm(q[:2] - shape.peak_xy))
    return (
        ("", 0.0)
        if d <= PEAK_REACH_M
        else (f"{1e2 * d:.1f} cm from the target's highest part", d - PEAK_REACH_M)
    )


def region_point(rule: Rule, shape: TargetShape, point: np.ndarray) -> np.ndarray:
    """The point (3,) of the function's region of the target nearest ``point`` (3,), at a height within the
    middle half of the rule's band (clear of its edges, where a resampled point would fall out): the point
    primitive's goal on this target. Regions "peak" (pound: on the nail's head) and "top" (cut: on the
    block's top, the edge in it)."""
    q = np.asarray(point, dtype=float).reshape(3).copy()
    if rule.region == "peak":
        q[:2] = shape.peak_xy
    elif rule.region == "top":
        q[:2] = np.clip(q[:2], shape.top_lo, shape.top_hi)
    else:
        raise ValueError(f"region {rule.region!r}: a goal is placed on a 'peak' or a 'top' only")
    base, margin = shape.height(rule), (rule.above_hi_m - rule.above_lo_m) / 4.0
    q[2] = np.clip(q[2], base + rule.above_lo_m + margin, base + rule.above_hi_m - margin)
    return q


def check_point(rule: Rule, shape: TargetShape, state: KeyframeState) -> Finding:
    """Whether the function point is over the function's region at the right height."""
    q = np.asarray(state.frame.origin, float)
    miss, d = _region_miss(rule, shape, q)
    if miss:
        return f"function point {miss}", d / HALF_SCORE_M
    above = q[2] - shape.height(rule)
    if not rule.above_lo_m <= above <= rule.above_hi_m:
        lo, hi = 1e2 * rule.above_lo_m, 1e2 * rule.above_hi_m
        off = max(rule.above_lo_m - above, above - rule.above_hi_m)
        part = "highest part" if rule.region == "peak" else "top"
        return (
            f"function point {1e2 * above:+.1f} cm from the target's {part} (wants {lo:+.1f}..{hi:+.1f})",
            off / HALF_SCORE_M,
        )
    return PASS


def check_axis(rule: Rule, shape: TargetShape, state: KeyframeState) -> Finding:
    """Whether the function axis points as the function needs."""
    v = np.asarray(state.frame.v, float)
    if v[2] > rule.axis_max_up:
        deg = np.degrees(np.arcsin(np.clip(v[2], -1, 1)))
        return f"function axis {deg:+.0f} deg from horizontal: points away", (
            v[2] - rule.axis_max_up
        ) / HALF_SCORE_SINE
    q, c = np.asarray(state.frame.origin, float), np.asarray(state.center, float)
    away = float(np.linalg.norm(q[:2] - shape.axis_xy) - np.linalg.norm(c[:2] - shape.axis_xy))
    if rule.toward and away >= 0:
        why = "tilted away: the function point is no nearer the target's axis than the tool's centre"
        return why, max(away, 1e-6) / HALF_SCORE_M
    return PASS


def check_plane(rule: Rule, shape: TargetShape, state: KeyframeState) -> Finding:
    """Whether no part of the tool hangs below the function point by more than the function allows."""
    below = float(state.frame.origin[2] - np.min(state.tool_points[:, 2]))
    if below > rule.below_m:
        why = f"the tool reaches {1e2 * below:.1f} cm below its function point: the working side faces away"
        return why, (below - rule.below_m) / HALF_SCORE_M
    if rule.blade_max_deg >= 90.0:  # not checked: a lean is at most 90
        return PASS
    lean = blade_lean_deg(state.tool_points, state.frame.origin)
    if lean > rule.blade_max_deg:
        why = (
            f"the blade leans {lean:.0f} deg from upright (at most {rule.blade_max_deg:.0f}): it goes in flat"
        )
        return why, (np.sin(np.radians(lean)) - np.sin(np.radians(rule.blade_max_deg))) / HALF_SCORE_SINE
    return PASS


def blade_lean_deg(tool_points: np.ndarray, q: np.ndarray) -> float:
    """How far (degrees) the blade at the function point q (3,) leans from upright: the angle above horizontal
    of the thinnest principal axis of the tool's points (P, 3) within BLADE_RADIUS_M of q (the blade's
    normal); 0 when fewer than BLADE_POINTS lie there."""
    P = np.asarray(tool_points, dtype=float).reshape(-1, 3)
    near = P[np.linalg.norm(P - np.asarray(q, dtype=float), axis=1) < BLADE_RADIUS_M]
    if len(near) < BLADE_POINTS:
        return 0.0
    normal = principal_axes(near)[1][:, 2]
    return float(np.degrees(np.arcsin(min(1.0, abs(normal[2])))))


def check_collision(rule: Rule, shape: TargetShape, state: KeyframeState) -> Finding:
    """Whether no tool point outside the contact region touches the target's points."""
    P = np.asarray(state.tool_points, float)
    free = np.linalg.norm(P - np.asarray(state.frame.origin, float), axis=1) > rule.contact_m
    touching = int(np.sum(nearest_distances(P[free], state.target_points) < TOUCH_M))
    if touching > COLLISION_POINTS:
        return f"{touching} tool points collide with the target", touching / HALF_SCORE_POINTS
    return PASS


def check_support(rule: Rule, shape: TargetShape, state: KeyframeState) -> Finding:
    """Whether the tool stays above the support the target stands on (its points' lowest ``floor_z``, less
    SUPPORT_TOLERANCE_M of depth noise): a keyframe that sinks the tool into the table cannot be reached."""
    below = shape.floor_z - float(np.min(np.asarray(state.tool_points, float)[:, 2]))
    if below > SUPPORT_TOLERANCE_M:
        why = f"the tool reaches {1e3 * below:.0f} mm below the support the target stands on"
        return why, below / HALF_SCORE_M
    return PASS


CHECKS = (
    ("point", check_point),
    ("axis", check_axis),
    ("plane", check_plane),
    ("point", check_collision),
    ("point", check_support),
)


class GeometricEvaluator:
    """The default ``keyframe_evaluator``: :data:`RULES` per function on the target's points. Its score is
    the mean over the checks of 1 for a pass and 1 / (1 + shortfall) for a failure, so of two invalid
    keyframes the nearer to valid scores higher."""

    def __call__(self, state: KeyframeState) -> Verdict:
        rule = RULES[state.function]
        shape = TargetShape.of(state.target_points)
        found = [(primitive, *check(rule, shape, state)) for primitive, check in CHECKS]
        failures = [(primitive, why) for primitive, why, _ in found if why]
        if not failures:
            return Verdict(True, f"{state.function}: every check passed", "", 1.0)
        score = float(np.mean([1.0 / (1.0 + short) if why else 1.0 for _, why, short in found]))
        primitive, why = failures[0]
        return Verdict(False, why, primitive, score)
