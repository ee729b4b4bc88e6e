"""6-DoF grasps for the Franka Hand around q_grasp (paper section 3.4): sampled, checked, ranked.

The part the human held is the tool's points within ``held_radius_m`` of the one nearest q_grasp (a
single view may not see the point itself: a hand holds a bottle round its far side; with no point within
``max_unseen_m`` the part is not in view, and there is no grasp). A single view sees only
its near side, so its section is modelled: a cylinder along the points' principal axis a, its radius and
centre line from a circle fitted to the points across a (handles, a bottle's body; a box-like handle gets
the circle through its corners), fitted within ``slice_m`` of q_grasp along a. The end-effector frame is
:mod:`mftool.robot`'s (+z the approach, +y the closing direction, origin midway between the finger pads);
candidates hold the centre line with the fingers closing across it, at ``offsets_m`` along it from
q_grasp's foot and ``backoffs_m`` back along the approach (the pads still span the centre line, so
the section between them is the full diameter, and a fingertip stays off the table under a thin handle),
coming in from the side (every ``turns`` step about a) or along a from either end (the
fingers either side of the part, closing at every step), opened ``clearance_m`` wider than the fitted
diameter. A candidate is kept when

- it approaches within ``max_tilt_deg`` of straight down (the robot base's -z);
- the section fits the hand: its diameter within the hand's opening (0-80 mm);
- the fingers and their way in along the approach (``approach_m`` back) hold no tool point (beyond
  ``contact_m``) and no target point, and stay ``table_clearance_m`` above the table (the scene's lowest
  point in the base frame).

Kept candidates rank by how straight down they approach and how near q_grasp they hold. Deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mftool import robot
from mftool.geometry import se3, so3
from mftool.geometry.target_frame import principal_axes
from mftool.stages.plan.problem import PlanInfeasible


@dataclass(frozen=True)
class GraspConfig:
    """Sampling and checks; lengths in m, angles in degrees (see the module docstring)."""

    held_radius_m: float = 0.035
    max_unseen_m: float = 0.08
    slice_m: float = 0.03
    turns: int = 24
    offsets_m: tuple[float, ...] = (-0.01, -0.005, 0.0, 0.005, 0.01)
    backoffs_m: tuple[float, ...] = (0.0, 0.004, 0.008)
    max_tilt_deg: float = 60.0
    clearance_m: float = 0.004
    approach_m: float = 0.1
    contact_m: float = 0.0015
    table_clearance_m: float = 0.003
    voxel_m: float = 0.002


@dataclass(frozen=True)
class Grasp:
    """One candidate: the end effector ``T_frame_from_ee`` (4, 4), the opening ``width_m``, its ``score``
    (higher is better; -inf when rejected) and ``rejected``, why not ("" when kept)."""

    T_frame_from_ee: np.ndarray
    width_m: float
    score: float
    rejected: str = ""


@dataclass(frozen=True)
class Section:
    """The held part as a cylinder: unit ``axis`` (3,), a point ``centre`` (3,) on its centre line, and
    ``radius_m``."""

    axis: np.ndarray
    centre: np.ndarray
    radius_m: float


def voxel_subsample(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point (the first) of ``points`` (P, 3) per cube of ``voxel_m``, in their original order."""
    if not len(points):
        return points
    _, first = np.unique(np.floor(points / voxel_m).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


def fit_section(held: np.ndarray, q_grasp: np.ndarray, slice_m: float) -> Section:
    """The cylinder (:class:`Section`) of the held points ``held`` (H, 3): its axis their principal axis, its
    cross-section the circle fitted (algebraically, then geometrically) to those within ``slice_m`` along the axis of q_grasp
    (3,), projected across it; the centre is the centre line's point nearest q_grasp."""
    c, axes, _ = principal_axes(held)
    a, e1, e2 = axes[:, 0], axes[:, 1], axes[:, 2]
    near = np.abs((held - q_grasp) @ a) <= slice_m
    if near.sum() >= 5:
        held = held[near]
    uv = np.stack([(held - c) @ e1, (held - c) @ e2], axis=-1)
    A = np.concatenate([2 * uv, np.ones((len(uv), 1))], axis=1)
    (u0, v0, k), *_ = np.linalg.lstsq(A, np.sum(uv**2, axis=1), rcond=None)
    r0 = float(np.sqrt(max(k + u0**2 + v0**2, 1e-12)))
    # The algebraic fit shrinks a partly seen circle; the geometric one (distances to it) does not.
    fit = least_squares(lambda x: np.linalg.norm(uv - x[:2], axis=1) - x[2], [u0, v0, r0], method="lm")
    u0, v0, radius = float(fit.x[0]), float(fit.x[1]), float(abs(fit.x[2]))
    line = c + u0 * e1 + v0 * e2
    return Section(a, line + np.dot(q_grasp - line, a) * a, radius)


def candidates(section: Section, config: GraspConfig) -> np.ndarray:
    """Candidate end-effector poses (C, 4, 4) holding the section's centre line."""
    x = section.axis
    ref = np.array([1.0, 0.0, 0.0]) if abs(x[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    z0 = np.cross(x, ref)
    z0 /= np.linalg.norm(z0)
    out = []
    for k in range(config.turns):
        turn = so3.exp(2 * np.pi * k / config.turns * x)
        z = turn @ z0  # from the side: across the centre line
        frames = [np.stack([x, np.cross(z, x), z], axis=-1)]
        for end in (x, -x):  # from either end: along it, the fingers either side
            y = turn @ z0
            frames.append(np.stack([np.cross(y, end), y, end], axis=-1))
        for R in frames:
            for d in config.offsets_m:
                for h in config.backoffs_m:
                    out.append(se3.make(R, section.centre + d * x - h * R[:, 2]))
    return np.array(out)


def _finger_hits(q: np.ndarray, opening: float, inset_m: float, config: GraspConfig) -> np.ndarray:
    """(C,) how many of the points ``q`` (C, P, 3, in each candidate's EE frame) lie in either finger, opened
    ``opening`` apart, or on its way in, with the fingers' inner faces ``inset_m`` further out."""
    tip = robot.PAD_LENGTH_M / 2
    z_lo = tip - robot.FINGER_LENGTH_M - config.approach_m
    inner = opening / 2 + inset_m
    y = np.abs(q[..., 1])
    inside = (np.abs(q[..., 0]) <= robot.FINGER_WIDTH_M / 2) & (q[..., 2] >= z_lo) & (q[..., 2] <= tip)
    inside &= (y >= inner) & (y <= inner + robot.FINGER_THICKNESS_M)
    return inside.sum(axis=1)


def _in_ee(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (P, 3) in each candidate's EE frame: (C, P, 3)."""
    T_inv = se3.inverse(T)
    return np.einsum("cij,pj->cpi", T_inv[:, :3, :3], points) + T_inv[:, None, :3, 3]


def _lowest_tip_z(T_base_from_ee: np.ndarray, opening: float) -> np.ndarray:
    """(C,) the lowest base-frame z of the fingertips' corners, the fingers ``opening`` apart."""
    w, t, tip = robot.FINGER_WIDTH_M / 2, robot.FINGER_THICKNESS_M, robot.PAD_LENGTH_M / 2
    y = opening / 2 + np.array([0.0, t])
    corners = np.array([[sx, sy * yy, tip] for sx in (-w, w) for sy in (-1, 1) for yy in y])
    z = np.einsum("cj,pj->cp", T_base_from_ee[:, 2, :3], corners) + T_base_from_ee[:, 2, 3][:, None]
    return z.min(axis=1)


def sample_grasps(
    tool_points: np.ndarray,
    target_points: np.ndarray,
    q_grasp: np.ndarray,
    T_base_from_frame: np.ndarray,
    config: GraspConfig = GraspConfig(),
) -> list[Grasp]:
    """Every candidate grasp on the tool, best first (rejected ones last, with why). ``tool_points`` (P, 3),
    ``target_points`` (Q, 3) and ``q_grasp`` (3,) in one frame (the target frame); ``T_base_from_frame``
    (4, 4) places it in the robot base (down, and the table under the lowest point)."""
    tool = voxel_subsample(np.asarray(tool_points, dtype=float), config.voxel_m)
    target = voxel_subsample(np.asarray(target_points, dtype=float).reshape(-1, 3), config.voxel_m)
    q_grasp = np.asarray(q_grasp, dtype=float)
    d = np.linalg.norm(tool - q_grasp, axis=1)
    if not len(d) or d.min() > config.max_unseen_m:
        raise PlanInfeasible(
            "grasp",
            f"no grasp: the nearest tool point is {d.min() * 100:.1f} cm from q_grasp (at most"
            f" {config.max_unseen_m * 100:g} cm): the part the human held is not in view",
        )
    held = tool[d <= d.min() + config.held_radius_m]
    if len(held) < 5:
        raise PlanInfeasible(
            "grasp", f"no grasp: {len(held)} tool points near q_grasp, too few to fit (at least 5)"
        )
    section = fit_section(held, q_grasp, config.slice_m)
    width = 2 * section.radius_m + config.clearance_m
    T = candidates(section, config)
    T_base = T_base_from_frame @ T
    scene_z = se3.apply(T_base_from_frame, np.concatenate([tool, target]))[:, 2]
    table_z = float(scene_z.min())
    tool_hits = _finger_hits(_in_ee(T, tool), width, config.contact_m, config)
    target_hits = (
        _finger_hits(_in_ee(T, target), width, 0.0, config) if len(target) else np.zeros(len(T), int)
    )
    tips = _lowest_tip_z(T_base, width)
    approach = -T_base[:, 2, 2]  # the approach's share of straight down
    offset = np.linalg.norm(T[:, :3, 3] - q_grasp, axis=1)
    score = approach - 10.0 * offset
    out = []
    for i in range(len(T)):
        why = ""
        if approach[i] < np.cos(np.radians(config.max_tilt_deg)):
            why = f"approach more than {config.max_tilt_deg:g} degrees from straight down"
        elif width > robot.HAND_OPENING_M[1]:
            why = f"section {width * 1000:.0f} mm wider than the hand's {robot.HAND_OPENING_M[1] * 1000:g} mm"
        elif tool_hits[i]:
            why = f"a finger passes through the tool ({tool_hits[i]} points)"
        elif target_hits[i]:
            why = f"a finger passes through the target ({target_hits[i]} points)"
        elif tips[i] < table_z + config.table_clearance_m:
            why = (
                f"a fingertip {(table_z + config.table_clearance_m - tips[i]) * 1000:.0f} mm too low (table)"
            )
        out.append(Grasp(T[i], float(width), float(score[i]) if not why else -np.inf, why))
    order = sorted(range(len(out)), key=lambda i: (bool(out[i].rejected), -score[i], i))
    return [out[i] for i in order]
