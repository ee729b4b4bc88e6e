"""6-DoF grasps for the Franka Hand around q_grasp (paper section 3.4): sampled, checked, ranked.

The part the human held is the tool's points within ``held_radius_m`` of the one nearest q_grasp (a
single view may not see the point itself: a hand holds a bottle round its far side; with no point within
``max_unseen_m`` the part is not in view, and there is no grasp). The end-effector frame is
:mod:`mftool.robot`'s (+z the approach, +y the closing direction, origin midway between the finger pads).
A single view does not see a tool's underside: the tool rests on the table, so what lies under a seen
point, down to the table (the scene's lowest point), is taken as material (``fill_step_m`` apart).

With a camera view, the tool mask's edge is first moved to the depth image's
(:func:`.silhouette.depth_outline`), the tool's points where the camera saw past the tool (outside
:func:`.silhouette.unseen_outline`: their pixel's depth on the table or behind) are dropped (points the
transfer lifted onto a plane 1 cm above the table, :mod:`mftool.perception.footprint`, land beside a taller
part: beside the sample cleaver's 24 mm handle they made it 38 mm across the pads), and the depth image's
points within the outline join the tool's. Candidates
come first from the held section taken as a cylinder (:mod:`.section`: measured on the outline across the
view, or without a view fitted to the points), holding its centre line, opened ``clearance_m`` wider than
its diameter. When none of those is kept (the section is not round, or part of a handle missing from the
cloud turns the fitted axis), they are sampled from the points:

- anchors: held points, one per cube of ``anchor_m``, the ``anchors`` nearest q_grasp;
- approaches (+z, in the robot base): straight down and tilted by each of ``tilts_deg`` toward
  ``azimuths`` directions, +y turned about +z in ``yaws`` steps over half a turn (the hand is symmetric
  under a half turn);
- depth: the pads' centre ``depth_m`` past the first material met along the approach near the anchor,
  raised so that the fingertips keep ``table_clearance_m`` above the table;
- opening: the material between the pads across them (up to ``reach_m`` either side), the side the camera
  sees from the points, the far side where the tool's outline in the image ends (:mod:`.silhouette`; without
  a view, as far from the section's ridge as the near side), ``margin_m`` wider; the fingers centred on it.

A candidate is kept when it approaches within ``max_tilt_deg`` of straight down, the section fits the hand
(0-80 mm), the fingers and their way in along the approach (``approach_m`` back) hold no tool point (beyond
``contact_m``) and no target point, and the fingertips keep above the table. Kept candidates rank by how
straight down they approach, how near q_grasp they hold and how narrow the section is (across a handle
rather than along it). Deterministic.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields

import numpy as np

from mftool import robot
from mftool.geometry import se3, so3
from mftool.stages.plan.carve import section_reach
from mftool.stages.plan.problem import PlanInfeasible
from mftool.stages.plan.section import fit_section, round_section, section_frames
from mftool.stages.plan.silhouette import (
    View,
    depth_outline,
    outline_extent,
    outline_points,
    pixel_m,
    table_height,
    unseen_outline,
)

#: Fewer held points than this give no section to fit (its axis needs three, its width a few more).
MIN_HELD_POINTS = 5


@dataclass(frozen=True)
class GraspConfig:
    """Sampling and checks; lengths in m, angles in degrees (see the module docstring)."""

    held_radius_m: float = 0.035
    max_unseen_m: float = 0.08
    anchor_m: float = 0.01
    anchors: int = 6
    slice_m: float = 0.03
    turns: int = 24
    offsets_m: tuple[float, ...] = (-0.01, -0.005, 0.0, 0.005, 0.01)
    backoffs_m: tuple[float, ...] = (0.0, 0.004, 0.008)
    max_tilt_deg: float = 60.0
    clearance_m: float = 0.003
    tilts_deg: tuple[float, ...] = (20.0, 40.0, 60.0)
    azimuths: int = 8
    yaws: int = 12
    depth_m: float = 0.01
    margin_m: float = 0.003
    reach_m: float = 0.06
    column_m: float = 0.03
    ridge_m: float = 0.003
    top_m: float = 0.006
    approach_m: float = 0.1
    contact_m: float = 0.0015
    table_clearance_m: float = 0.003
    fill_step_m: float = 0.004
    voxel_m: float = 0.002
    tilt_weight: float = 1.0
    offset_weight: float = 10.0
    width_weight: float = 5.0
    epsilon_sd: float = 2.0


@dataclass(frozen=True)
class Grasp:
    """One candidate: the end effector ``T_frame_from_ee`` (4, 4); the grasp as libfranka runs it: the hand
    opened to ``pregrasp_width_m`` on the way in, then closed on ``width_m`` (the section the fingers are
    expected to stop on), held when they stop within (width_m - epsilon_inner_m, width_m +
    epsilon_outer_m); its ``score`` (higher is better; -inf when rejected) and ``rejected``, why not ("" when
    kept)."""

    T_frame_from_ee: np.ndarray
    width_m: float
    pregrasp_width_m: float
    epsilon_inner_m: float
    epsilon_outer_m: float
    score: float
    rejected: str = ""


@dataclass(frozen=True)
class Opening:
    """How candidates (C of them) close, as libfranka runs the Franka Hand: ``width_m`` (C,), the section's
    width across the fingers, where they stop (the first to touch pushes the tool toward the other until
    both do), its uncertainty as libfranka's ``epsilon_inner_m`` and ``epsilon_outer_m`` (C,), and
    ``pregrasp_width_m`` (C,), how far the hand opens on the way in: wide enough for both fingers to pass
    outside the section wherever its middle lies within the uncertainty of its centre, and a clearance (as
    much of it as the hand's widest opening leaves)."""

    width_m: np.ndarray
    pregrasp_width_m: np.ndarray
    epsilon_inner_m: np.ndarray
    epsilon_outer_m: np.ndarray

    @classmethod
    def measured(
        cls,
        width_m: np.ndarray,
        diameter_sd_m: np.ndarray,
        centre_sd_m: np.ndarray,
        clearance_m: float,
        k: float,
    ) -> Opening:
        """From the measured section: its width (C,) and the standard deviations (C,) of the width and of
        its centre across the fingers (m); the window and the pre-grasp opening cover ``k`` of them (the
        opening must pass a section off the fingers' middle by c: its width plus 2 |c|)."""
        eps = k * np.asarray(diameter_sd_m, dtype=float)
        width = np.asarray(width_m, dtype=float)
        reach = width + k * np.hypot(diameter_sd_m, 2 * np.asarray(centre_sd_m, dtype=float))
        # The clearance gives way where the hand's widest opening is nearer (the fingers open fully).
        pregrasp = np.minimum(reach + clearance_m, np.maximum(reach, robot.HAND_OPENING_M[1]))
        return cls(width, pregrasp, eps, eps)

    def past(self, reach_m: np.ndarray, clearance_m: float) -> Opening:
        """This opening with the pre-grasp opening wide enough for a section that may reach ``reach_m`` (C,)
        from the fingers' middle either way, and a clearance; as wide as the hand opens where that is
        wider (a bound, not material seen: the fingers' way in is checked on the points)."""
        pregrasp = np.minimum(2 * np.asarray(reach_m, dtype=float) + clearance_m, robot.HAND_OPENING_M[1])
        return dataclasses.replace(self, pregrasp_width_m=np.maximum(self.pregrasp_width_m, pregrasp))

    def __getitem__(self, i: int) -> Opening:
        """Candidate ``i``'s opening (its fields 0-d arrays)."""
        return Opening(*(np.asarray(getattr(self, f.name)[i]) for f in fields(self)))


def voxel_subsample(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point (the first) of ``points`` (P, 3) per cube of ``voxel_m``, in their original order."""
    if not len(points):
        return points
    _, first = np.unique(np.floor(points / voxel_m).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


def fill_down(points: np.ndarray, floor_z: float, step_m: float) -> np.ndarray:
    """``points`` (P, 3, base frame) and what may lie under them, unseen, down to ``floor_z``, one point per
    cube of ``step_m``: (P', 3)."""
    depth = points[:, 2] - floor_z
    steps = range(1, int(np.ceil(depth.max(initial=0.0) / step_m)) + 1)
    fill = [points[depth > k * step_m] - [0.0, 0.0, k * step_m] for k in steps]
    return np.concatenate([points, voxel_subsample(np.concatenate([np.zeros((0, 3)), *fill]), step_m)])


def approach_rotations(config: GraspConfig) -> np.ndarray:
    """End-effector orientations (A, 3, 3) in the base: +z straight down or tilted by ``tilts_deg`` toward
    ``azimuths`` directions, +y turned about +z in ``yaws`` steps over half a turn."""
    down = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # +z along the base's -z
    tilts = [np.eye(3)]
    for tilt in config.tilts_deg:
        for k in range(config.azimuths):
            phi = 2 * np.pi * k / config.azimuths
            tilts.append(so3.exp(np.radians(tilt) * np.array([np.cos(phi), np.sin(phi), 0.0])))
    yaws = [so3.exp([0.0, 0.0, np.pi * k / config.yaws]) for k in range(config.yaws)]
    return np.array([T @ down @ Y for T in tilts for Y in yaws])


def _finger_hits(q: np.ndarray, opening: np.ndarray, inset_m: float, config: GraspConfig) -> np.ndarray:
    """(C,) how many of the points ``q`` (C, P, 3, in each candidate's EE frame) lie in either finger, the
    fingers opened ``opening`` (C,) apart, or on its way in, with their inner faces ``inset_m`` further out."""
    tip = robot.PAD_LENGTH_M / 2
    z_lo = tip - robot.FINGER_LENGTH_M - config.approach_m
    inner = (opening / 2 + inset_m)[:, None]
    y = np.abs(q[..., 1])
    inside = (np.abs(q[..., 0]) <= robot.FINGER_WIDTH_M / 2) & (q[..., 2] >= z_lo) & (q[..., 2] <= tip)
    inside &= (y >= inner) & (y <= inner + robot.FINGER_THICKNESS_M)
    return inside.sum(axis=1)


def _lowest_tip_z(R: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """(C,) the lowest base-frame z of the fingertips' corners relative to the end effector's origin, for
    orientations ``R`` (C, 3, 3) and the fingers ``opening`` (C,) apart."""
    w, t, tip = robot.FINGER_WIDTH_M / 2, robot.FINGER_THICKNESS_M, robot.PAD_LENGTH_M / 2
    corners = np.array([[sx, sy * yy, tip] for sx in (-w, w) for sy in (-1, 1) for yy in (0.0, t)])
    corners = np.broadcast_to(corners, (len(R), 8, 3)).copy()
    corners[..., 1] += np.sign(corners[..., 1]) * (opening / 2)[:, None]
    return np.einsum("cj,cpj->cp", R[:, 2, :], corners).min(axis=1)


def _section(
    q: np.ndarray,
    depth: np.ndarray,
    frames: tuple[np.ndarray, np.ndarray],
    view: View | None,
    config: GraspConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The material between the pads with their centre ``depth`` (C,) along the approach, from the points
    ``q`` (C, P, 3) in each candidate's frame (``frames``: their orientations (C, 3, 3) and origins (3,)
    or (C, 3) in the base): its lowest and highest y (C,) (NaN: no material), and whether it reaches ``reach_m``
    (C,). The points give the side the camera sees; the far side ends where the tool's outline in ``view``
    ends, along y through the section's ridge (the material met first along the approach, at the height of
    the seen points within ``top_m`` of it: the outline's far edge moves 2-3 times as far as that height is
    off at the camera's 20-30 degrees), or, without a view, as far from the ridge as the near side."""
    between = (np.abs(q[..., 0]) <= robot.FINGER_WIDTH_M / 2) & (np.abs(q[..., 1]) <= config.reach_m)
    between &= np.abs(q[..., 2] - depth[:, None]) <= robot.PAD_LENGTH_M / 2
    first = np.where(between, q[..., 2], np.inf).min(axis=1)
    ridge = between & (q[..., 2] <= first[:, None] + config.ridge_m)
    with np.errstate(invalid="ignore"):
        centre = np.where(ridge, q[..., 1], 0.0).sum(axis=1) / ridge.sum(axis=1)
    top = first + config.top_m / 2
    for _ in range(3):  # the seen top's height: the median of the points near it, not its highest noise
        band = between & (np.abs(q[..., 2] - top[:, None]) <= config.top_m / 2)
        has = band.any(axis=1)
        top[has] = np.nanmedian(np.where(band[has], q[has][..., 2], np.nan), axis=1)
    lo = np.where(between, q[..., 1], np.inf).min(axis=1)
    hi = np.where(between, q[..., 1], -np.inf).max(axis=1)
    R, origin = frames
    if view is None:
        half = np.maximum(centre - lo, hi - centre)
        far_lo, far_hi = centre - half, centre + half
    else:
        ridge_base = origin + np.einsum("cij,cj->ci", R, np.stack([0 * centre, centre, top], axis=1))
        lo_o, hi_o = outline_extent(
            view, np.nan_to_num(ridge_base), R[:, :, 1], config.reach_m, config.voxel_m / 2
        )
        far_lo, far_hi = centre + lo_o, centre + hi_o
    to_camera = np.broadcast_to((view.camera_base if view else origin) - origin, R[:, :, 1].shape)
    facing = np.einsum("ci,ci->c", R[:, :, 1], to_camera) > 0
    lo = np.where(facing | (view is None), np.minimum(lo, far_lo), lo)
    hi = np.where(~facing | (view is None), np.maximum(hi, far_hi), hi)
    lo, hi = np.where(np.isfinite(centre), lo, np.nan), np.where(np.isfinite(centre), hi, np.nan)
    return lo, hi, np.maximum(-lo, hi) >= config.reach_m - config.voxel_m


def _in_frames(R: np.ndarray, anchor: np.ndarray, points: np.ndarray, config: GraspConfig) -> np.ndarray:
    """``points`` (P, 3, base frame) within reach of the hand at ``anchor`` (3,), in each frame of
    orientation ``R`` (C, 3, 3) with its origin at the anchor: (C, P', 3)."""
    reach = config.approach_m + robot.FINGER_LENGTH_M + config.reach_m
    near = points[np.linalg.norm(points - anchor, axis=1) <= reach]
    return np.einsum("cji,pj->cpi", R, near - anchor)


def _first_material(q: np.ndarray, config: GraspConfig) -> np.ndarray:
    """(C,) how far along each approach the hand first meets material around its anchor: the nearest of the
    points ``q`` (C, P, 3) within the finger width and ``column_m`` of the anchor's line (0 at the anchor)."""
    column = (np.abs(q[..., 0]) <= robot.FINGER_WIDTH_M / 2) & (np.abs(q[..., 1]) <= config.column_m)
    column &= q[..., 2] >= -config.column_m
    return np.minimum(np.where(column, q[..., 2], np.inf).min(axis=1), 0.0)


def _fit_depth(
    q: np.ndarray,
    frames: tuple[np.ndarray, np.ndarray],
    depth: np.ndarray,
    table_z: float,
    view: View | None,
    config: GraspConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pads' depth (C,) along each approach: ``depth`` (C,), raised where the fingertips, opened on the
    section there, would come within ``table_clearance_m`` of the table at ``table_z``; and the section at
    that depth (see :func:`_section`)."""
    R, anchor = frames
    lo, hi, _ = _section(q, depth, frames, view, config)
    width = np.nan_to_num(hi - lo) + config.margin_m
    room = anchor[2] + depth * R[:, 2, 2] + _lowest_tip_z(R, width) - (table_z + config.table_clearance_m)
    down = -R[:, 2, 2]
    lift = (room < 0) & (down > 1e-6)
    depth = np.where(lift, depth + room / np.where(lift, down, 1.0), depth)
    return (depth, *_section(q, depth, frames, view, config))


def _from_points(
    anchor: np.ndarray, tool_b: np.ndarray, table_z: float, view: View | None, config: GraspConfig
) -> tuple[np.ndarray, Opening, list[str]]:
    """Candidates at ``anchor`` (3,) fitted to the tool's points ``tool_b`` (P, 3, base frame, filled down to
    the table at ``table_z``): poses (C, 4, 4) in the base, how they close and why each is rejected already
    ("" when not)."""
    R = approach_rotations(config)
    q = _in_frames(R, anchor, tool_b, config)
    first = _first_material(q, config)
    depth, lo, hi, edge = _fit_depth(q, (R, anchor), first + config.depth_m, table_z, view, config)
    ok = np.isfinite(lo)
    # The section's spread along the held segment: measured again half a finger's width either side of the
    # pads' middle (along x), the spread of the three widths and centres; with the grain of what it is
    # measured on: each edge somewhere in its pixel of the outline (or voxel of the points, without a view),
    # sd 1 / sqrt(12) of it. Where a neighbour holds no material no spread is measured: the candidate is
    # rejected.
    cuts = [(lo, hi)]
    for dx in (-robot.FINGER_WIDTH_M / 2, robot.FINGER_WIDTH_M / 2):
        shifted = (R, anchor + dx * R[:, :, 0])
        cuts.append(_section(q - [dx, 0.0, 0.0], depth, shifted, view, config)[:2])
    widths = np.array([b - a for a, b in cuts])
    centres = np.array([0.5 * (a + b) for a, b in cuts])
    known = np.all(np.isfinite(widths), axis=0)
    grain = pixel_m(view, anchor) if view is not None else config.voxel_m
    spread_w = np.where(known, np.std(np.nan_to_num(widths), axis=0, ddof=1), 0.0)
    spread_c = np.where(known, np.std(np.nan_to_num(centres), axis=0, ddof=1), 0.0)
    # The pads are flat across their width: they stop on the widest of the section along it, a handle
    # crossed obliquely (the sample ladle's 10 mm handle 18 degrees off the pads' x measured 12 mm at their
    # middle, 18 mm between the fingers).
    lo = np.where(known, np.min([a for a, _ in cuts], axis=0), lo)
    hi = np.where(known, np.max([b for _, b in cuts], axis=0), hi)
    width = Opening.measured(
        np.where(ok, hi - lo, 0.0),
        np.hypot(spread_w, grain / np.sqrt(6)),
        np.hypot(spread_c, grain / np.sqrt(24)),
        config.margin_m,
        config.epsilon_sd,
    )
    origin = np.stack([np.zeros(len(R)), np.where(ok, 0.5 * (lo + hi), 0.0), depth], axis=1)
    T = se3.make(R, anchor + np.einsum("cij,cj->ci", R, origin))
    why = [
        "no material between the pads above the table"
        if not ok[i]
        else f"the section reaches {config.reach_m * 100:g} cm from the pads' centre"
        if edge[i]
        else "no material half a finger's width beside the pads' middle: the section's spread unknown"
        if not known[i]
        else ""
        for i in range(len(R))
    ]
    return T, width, why


def _judge(
    T: np.ndarray,
    opening: Opening,
    why: list[str],
    scene: tuple[np.ndarray, np.ndarray, float, np.ndarray],
    view: View | None,
    config: GraspConfig,
) -> list[tuple[np.ndarray, Opening, float, str]]:
    """Check and score the candidates ``T`` (C, 4, 4, base frame) closing as ``opening`` says (the fingers
    checked opened to its pre-grasp width, along their way in), with ``why`` (C,) they are rejected already;
    ``scene``: the tool's and target's points (base frame, filled down), the table's height and q_grasp
    (base frame). With ``view`` (its mask the depth outline) the pre-grasp opening also passes as far as
    the section may reach (:func:`.carve.section_reach`): for a section from the points, whose far side
    the view does not see (a round section's is its near side's mirror). (pose, its opening, score, why not) per
    candidate."""
    tool_b, target_b, table_z, q_base = scene
    if view is not None:
        reach = section_reach(view, T, opening.width_m, table_z, reach_m=config.reach_m)
        opening = opening.past(reach, config.clearance_m)
    width = opening.pregrasp_width_m
    eps = np.maximum(opening.epsilon_inner_m, opening.epsilon_outer_m)
    R, p = T[:, :3, :3], T[:, :3, 3]
    hits, target_hits = np.zeros(len(T), int), np.zeros(len(T), int)
    reach = config.approach_m + robot.FINGER_LENGTH_M + config.reach_m
    for i in range(len(T)):  # one candidate at a time: the points near it, in its frame
        near = tool_b[np.linalg.norm(tool_b - p[i], axis=1) <= reach]
        q = ((near - p[i]) @ R[i])[None]
        hits[i] = _finger_hits(q, width[i : i + 1], config.contact_m, config)[0]
        near = target_b[np.linalg.norm(target_b - p[i], axis=1) <= reach]
        target_hits[i] = _finger_hits(((near - p[i]) @ R[i])[None], width[i : i + 1], 0.0, config)[0]
    tips = p[:, 2] + _lowest_tip_z(R, width)
    down = -R[:, 2, 2]
    score = (
        config.tilt_weight * down
        - config.offset_weight * np.linalg.norm(p - q_base, axis=1)
        - config.width_weight * opening.width_m
    )
    out = []
    for i in range(len(T)):
        reason = why[i]
        if reason:
            pass
        elif down[i] < np.cos(np.radians(config.max_tilt_deg)) - 1e-9:
            reason = f"approach more than {config.max_tilt_deg:g} degrees from straight down"
        elif width[i] > robot.HAND_OPENING_M[1]:
            reason = f"opening {width[i] * 1000:.0f} mm wider than the hand's {robot.HAND_OPENING_M[1] * 1000:g} mm"
        elif eps[i] > robot.GRASP_EPSILON_M:
            reason = (
                f"the section known to within {eps[i] * 1000:.1f} mm only (libfranka's window: at most"
                f" {robot.GRASP_EPSILON_M * 1000:g} mm either way)"
            )
        elif hits[i]:
            reason = f"a finger passes through the tool ({hits[i]} points)"
        elif target_hits[i]:
            reason = f"a finger passes through the target ({target_hits[i]} points)"
        elif tips[i] < table_z + config.table_clearance_m - 1e-6:
            reason = (
                f"a fingertip {(table_z + config.table_clearance_m - tips[i]) * 1000:.0f} mm too low (table)"
            )
        out.append((T[i], opening[i], float(score[i]), reason))
    return out


def sample_grasps(
    tool_points: np.ndarray,
    target_points: np.ndarray,
    q_grasp: np.ndarray,
    T_base_from_frame: np.ndarray,
    config: GraspConfig = GraspConfig(),
    view: View | None = None,
) -> list[Grasp]:
    """Every candidate grasp on the tool, best first (rejected ones last, with why). ``tool_points`` (P, 3),
    ``target_points`` (Q, 3) and ``q_grasp`` (3,) in one frame (the target frame); ``T_base_from_frame``
    (4, 4) places it in the robot base (down, and the table under the lowest point); ``view``, the camera,
    the tool's mask and the depth image, bounds the far side of a section (without it, a section is
    symmetric about its ridge)."""
    tool = voxel_subsample(np.asarray(tool_points, dtype=float), config.voxel_m)
    target = voxel_subsample(np.asarray(target_points, dtype=float).reshape(-1, 3), config.voxel_m)
    q_grasp = np.asarray(q_grasp, dtype=float)
    tool_b, target_b = se3.apply(T_base_from_frame, tool), se3.apply(T_base_from_frame, target)
    table_z = float(np.concatenate([tool_b, target_b])[:, 2].min())
    if view is not None:
        table_z = table_height(view) or table_z
        view = depth_outline(view, table_z)
        if view.depth_m is not None:
            seen = unseen_outline(view).in_mask(tool_b)
            if seen.any():
                tool, tool_b = tool[seen], tool_b[seen]
    d = np.linalg.norm(tool - q_grasp, axis=1)
    if not len(d) or d.min() > config.max_unseen_m:
        raise PlanInfeasible(
            "grasp",
            f"no grasp: the nearest tool point is {d.min() * 100:.1f} cm from q_grasp (at most"
            f" {config.max_unseen_m * 100:g} cm): the part the human held is not in view",
        )
    held = tool[d <= d.min() + config.held_radius_m]
    if len(held) < MIN_HELD_POINTS:
        raise PlanInfeasible(
            "grasp",
            f"no grasp: {len(held)} tool points within {config.held_radius_m * 100:g} cm of q_grasp's nearest"
            f" (at least {MIN_HELD_POINTS}): the part the human held is barely in view",
        )
    order = np.argsort(np.linalg.norm(held - q_grasp, axis=1), kind="stable")
    anchors = se3.apply(T_base_from_frame, voxel_subsample(held[order], config.anchor_m)[: config.anchors])
    if view is not None:
        tool_b = np.concatenate([tool_b, voxel_subsample(outline_points(view), config.voxel_m)])
    tool_b = fill_down(tool_b, table_z, config.fill_step_m)
    target_b = fill_down(target_b, table_z, config.fill_step_m)
    q_base = se3.apply(T_base_from_frame, q_grasp)
    scene = (tool_b, target_b, table_z, q_base)
    if view is None:
        section = fit_section(held, q_grasp, config.slice_m)
        T = T_base_from_frame @ section_frames(section, config.turns, config.offsets_m, config.backoffs_m)
    else:
        section = round_section(se3.apply(T_base_from_frame, held), q_base, config.slice_m, view)
        T = np.zeros((0, 4, 4))
        if section is not None:
            T = section_frames(section, config.turns, config.offsets_m, config.backoffs_m)
    out = []
    if len(T):
        n = np.ones(len(T))
        opening = Opening.measured(
            n * 2 * section.radius_m,
            n * section.diameter_sd_m,
            n * section.centre_sd_m,
            config.clearance_m,
            config.epsilon_sd,
        )
        out = _judge(T, opening, [""] * len(T), scene, None, config)
    if not any(not why for *_, why in out):
        for a in anchors:
            out += _judge(*_from_points(a, tool_b, table_z, view, config), scene, view, config)
    T_frame_from_base = se3.inverse(T_base_from_frame)
    grasps = [
        Grasp(
            T_frame_from_base @ T,
            float(o.width_m),
            float(o.pregrasp_width_m),
            float(o.epsilon_inner_m),
            float(o.epsilon_outer_m),
            sc if not why else -np.inf,
            why,
        )
        for T, o, sc, why in out
    ]
    ranked = sorted(range(len(grasps)), key=lambda i: (bool(grasps[i].rejected), -out[i][2], i))
    return [grasps[i] for i in ranked]
