"""`mftool sim demo`: a simulated human demonstration, shaped like a real RGB-D recording.

The demonstrator stands at a side of the table, facing across it, on the side from which their right hand's
grip leaves the tool in view: at the left (as seen by the camera) for a mug's loop handle, as in the real
recording (the hand pinches the handle, which points back to the shoulder, from outside it, the back of
the hand turned up to the camera), at the right for a straight handle (a fist round it
from the left would hold the handle toward the camera, the hand in front of the tool). The tool rests on
the table nearest them, turned so that the right hand takes its handle with the forearm pointing back
toward the right shoulder, and the target lies beyond it. The right
hand reaches from its rest at the table's edge, closes on the handle at t_g (a pinch on a mug's loop, a
fist round a straight handle: :func:`mftool.sim.hand.tool_grip`), the tool follows the scripted human
motion of :func:`mftool.sim.motions.function_motion` at a pace drawn from the seed (transport, function at
t_f, back to its start; in use the tool faces the way that keeps the forearm pointing to the shoulder),
then the hand opens and withdraws. In some demos (``second_hand``) the left hand holds the target's rim from
the approach to the release, on the far side unless that arm would hide the right hand from the camera. The scene is lit from the camera's side (:func:`front_lit`). The world is the
"table" frame (table top z = 0, y from the camera toward the far side of the table); all ground truth is
written in the camera frame.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import asdict, dataclass

import mujoco
import numpy as np
from tqdm import tqdm

from mftool.errors import InputError
from mftool.geometry import pinhole, se3, so3
from mftool.log import convert
from mftool.log._generated.function_plan_pb2 import FunctionPlan, FunctionStep
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import assets, backdrop, camera, hand, noise, physics, recording, shapes, skin
from mftool.sim.motions import function_motion, human_pace, min_jerk
from mftool.sim.render import Light, Table, hidden_by, render
from mftool.sim.trajectory import ee_path

#: The demonstrator stands at a side of the table facing across it: the middle of their hips in the table
#: frame (m; x = -0.50 at the camera's left, facing +x, or mirrored, +0.50 facing -x), moved by up to
#: DEMONSTRATOR_JITTER_M per seed. In the body frame (x to their right, y forward, z up;
#: :func:`mftool.sim.skin.torso_mesh`'s frame) the shoulders, and where each hand rests, on the table's edge
#: in front of the body (m).
DEMONSTRATOR_M = (-0.50, 0.10, -0.16)
DEMONSTRATOR_JITTER_M = 0.03
RIGHT_SHOULDER_M = (0.19, 0.0, 0.56)
LEFT_SHOULDER_M = (-0.19, 0.0, 0.56)
RIGHT_HOME_M = (0.02, 0.26, 0.24)
LEFT_HOME_M = (-0.22, 0.20, 0.21)
#: How far a hand backs off before closing (m).
PREGRASP_M = 0.06
#: The share of demos in which the left hand steadies the target (``DemoConfig.second_hand`` None).
SECOND_HAND_SHARE = 0.3
#: The steadying hand's rim points are tried this far apart round the target (degrees), each within this
#: reach of the left shoulder (m; the arm, 0.56 m to the wrist, leaning a little) unless it is the far side.
STEADY_STEP_DEG = 30.0
STEADY_REACH_M = 0.7
RELEASE_S = 0.3
WITHDRAW_S = 0.9
#: Estimator-like noise on /hand/keypoints: a per-frame offset and per-joint jitter (std, m).
KEYPOINT_OFFSET_STD_M = 0.003
KEYPOINT_JITTER_STD_M = 0.004
#: Particles (pour, scoop, brush) are moved by MuJoCo at this time step, after settling this long with the
#: tool at rest. Colours: pour beads are roasted coffee beans (dark brown against the light bowl), scoop
#: beans brown, brush crumbs the beige of bread; each particle's shade varies a little.
PARTICLE_DT_S = 0.004
PARTICLE_SETTLE_S = 0.5
#: Particles slower than this (MuJoCo's sleep_tolerance) fall asleep until something touches them: a resting
#: heap then costs nothing (scoop demo physics 14 s -> 6.5 s; at the default 1e-3 the heap never sleeps).
PARTICLE_SLEEP_TOLERANCE = 0.01
PARTICLE_RGB = {"pour": (74, 46, 28), "scoop": (132, 80, 44), "brush": (222, 196, 150)}
#: A scoop's fist, once the spoon is LIFT_ROLL_M off the table, turns this far about the handle from palm
#: down (rad): the back of the hand faces out from the body and the forearm rises toward the shoulder, as a
#: person scoops with the wrist turned out; a level overhand fist seen end-on from the back is not found by a
#: hand detector (issue 7: MediaPipe missed the scoop's drag through the target).
SCOOP_ROLL_RAD = np.deg2rad(35.0)
LIFT_ROLL_M = 0.03


@dataclass(frozen=True)
class DemoConfig(recording.RecordingConfig):
    """Everything that determines a demo log: the shared recording options plus timing and hands;
    ``second_hand`` True/False forces the left hand steadying the target on or off (None: drawn from the
    seed, in SECOND_HAND_SHARE of demos); ``particles`` overrides the function's particle count (None:
    ``physics.PARTICLES``)."""

    seed: int = 0
    fps: float = 15.0
    hand_keypoints: bool = True
    second_hand: bool | None = None
    particles: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.5 <= self.fps <= 120:
            raise InputError(f"--fps {self.fps}: expected 0.5 to 120 frames per second")
        if self.particles is not None and self.particles < 0:
            raise InputError(f"--particles {self.particles}: expected a count >= 0")


@dataclass(frozen=True)
class _HandTrack:
    """Per-frame pose of one hand: grip frames (N, 4, 4) in the world and closure (N,)."""

    T_world_from_grip: np.ndarray
    closure: np.ndarray


def _body_pose(rng: np.random.Generator, side: float) -> np.ndarray:
    """T_table_from_body (4, 4): the demonstrator at DEMONSTRATOR_M (``side`` -1, the camera's left, facing
    +x) or its mirror image (``side`` +1, facing -x), moved a little."""
    p = np.array(DEMONSTRATOR_M) * [-side, 1.0, 1.0]
    p[:2] += rng.uniform(-DEMONSTRATOR_JITTER_M, DEMONSTRATOR_JITTER_M, 2)
    return se3.make(so3.exp(np.array([0.0, 0.0, side * np.pi / 2])), p)


def _forearm_yaw(R_table_from_tool: np.ndarray, grip: hand.Grip) -> float:
    """The heading (rad) of the holding forearm, which leaves the wrist along the grip's -z, for the tool
    at rotation ``R_table_from_tool`` (3, 3)."""
    d = -(R_table_from_tool @ grip.T_obj_from_grip[:3, 2])
    return float(np.arctan2(d[1], d[0]))


def _palm_up_roll(R_table_from_tool: np.ndarray, grip: hand.Grip) -> float:
    """The roll (rad) about a power grip's rod that turns its palm side (+y) most nearly up with the tool at
    rotation ``R_table_from_tool`` (3, 3): a hand takes a knife lying flat from above, palm down, forearm
    level (0 for a pinch or hook, which holds its loop as it is)."""
    if grip.style != "power":
        return 0.0
    up = (R_table_from_tool @ grip.T_obj_from_grip[:3, :3]).T @ np.array([0.0, 0.0, 1.0])
    return float(np.arctan2(up[2], up[1]))


def _rolled(grip: hand.Grip, roll_rad: float) -> hand.Grip:
    """``grip`` turned by ``roll_rad`` about its rod (+x)."""
    T = grip.T_obj_from_grip @ se3.make(so3.exp(np.array([roll_rad, 0.0, 0.0])), np.zeros(3))
    return dataclasses.replace(grip, T_obj_from_grip=T)


def _grip_track(
    T_tool: np.ndarray, grip: hand.Grip, carried: int, lifted_roll_rad: float = 0.0
) -> np.ndarray:
    """T_world_from_grip (N, 4, 4) of the hand on a tool at poses ``T_tool`` (N, 4, 4): palm up
    (:func:`_palm_up_roll`) while the tool rests, rolling to ``grip`` as the tool turns to the pose it is
    carried in (frame ``carried``), and back as it returns: the fingers roll the handle as a wrist turns a
    knife from flat onto its edge. ``lifted_roll_rad`` turns the palm-up fist further about the handle as
    the tool, still as it lay, is lifted off the table (SCOOP_ROLL_RAD)."""
    R0 = T_tool[0, :3, :3]
    full = float(np.linalg.norm(so3.log(R0.T @ T_tool[carried, :3, :3])))
    turned = np.array([np.linalg.norm(so3.log(R0.T @ T[:3, :3])) for T in T_tool])
    w = np.clip(1.0 - turned / full, 0.0, 1.0) if full > 1e-3 else np.ones(len(T_tool))
    if grip.style == "pinch":
        # The back of the hand turned up toward the camera while the tool stands; as the tool tips toward
        # 90 degrees (a pour) the wrist turns it the other way, so the back still faces the camera.
        bar = np.einsum("nij,j->ni", T_tool[:, :3, :3], grip.T_obj_from_grip[:3, 0])
        w = np.clip(1.0 - np.arccos(np.clip(bar[:, 2], -1.0, 1.0)) / (np.pi / 2), 0.0, 1.0)
        roll = hand.PINCH_ROLL_RAD * w + hand.PINCH_TIPPED_ROLL_RAD * (1.0 - w)
        turn = [se3.make(so3.exp(np.array([0.0, 0.0, r])), np.zeros(3)) for r in roll]
        return np.array([T @ grip.T_obj_from_grip @ Ti for T, Ti in zip(T_tool, turn, strict=True)])
    # Lifted off the table but still held as it lay, the fist may turn further about the handle
    # (``lifted_roll_rad``), in full once the tool is LIFT_ROLL_M above where it rested: on the table the
    # fingers wrap under the handle.
    lift = np.clip((T_tool[:, 2, 3] - T_tool[0, 2, 3]) / LIFT_ROLL_M, 0.0, 1.0)
    roll = (_palm_up_roll(R0, grip) + lifted_roll_rad * lift) * w
    return np.array([T @ _rolled(grip, r).T_obj_from_grip for T, r in zip(T_tool, roll, strict=True)])


def _yaw_toward(p: np.ndarray, shoulder: np.ndarray) -> float:
    """The heading (rad) from ``p`` (2,) or (3,) to ``shoulder`` (3,) in the table plane."""
    d = np.asarray(shoulder)[:2] - np.asarray(p)[:2]
    return float(np.arctan2(d[1], d[0]))


def _layout(
    tool: assets.ObjectModel,
    target: assets.ObjectModel,
    grip: hand.Grip,
    shoulder: np.ndarray,
    side: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """T_table_from_tool0 and T_table_from_target (4, 4): the target near the middle of the table, the tool
    on the demonstrator's ``side`` of it (-1: -x, +1: +x), turned so that the right hand holding it at
    ``grip`` points its forearm back to the right ``shoulder`` (3,), give or take 10 degrees, and as near the
    target as leaves a 2-4 cm gap between the tool and the target's footprint."""
    target_v = se3.apply(target.T_rest, assets.render_mesh(target).vertices)
    target_half = float(np.max(np.linalg.norm(target_v[:, :2], axis=1)))
    p_target = np.array([-side * rng.uniform(0.02, 0.08), rng.uniform(0.03, 0.09)])
    away = np.array([side, rng.uniform(-0.3, 0.2)])
    away /= np.linalg.norm(away)
    clear = target_half + rng.uniform(0.02, 0.04)
    noise = np.deg2rad(rng.normal(0.0, 10.0))
    tool_v = se3.apply(tool.T_rest, assets.render_mesh(tool).vertices)[:, :2]
    p_tool = p_target + away * clear
    at_rest = _rolled(grip, _palm_up_roll(tool.T_rest[:3, :3], grip))
    for _ in range(2):  # the yaw faces the shoulder from where the tool ends up
        yaw = _yaw_toward(p_tool, shoulder) - _forearm_yaw(tool.T_rest[:3, :3], at_rest) + noise
        v = tool_v @ so3.exp(np.array([0.0, 0.0, yaw]))[:2, :2].T
        # The nearest distance along ``away`` at which every vertex clears the target's footprint.
        along, across = v @ away, v @ np.array([-away[1], away[0]])
        inside = np.abs(across) < clear
        reach = np.sqrt(np.maximum(clear**2 - across[inside] ** 2, 0.0)) - along[inside]
        p_tool = p_target + away * max(float(reach.max(initial=0.0)), clear)
    T_tool = se3.make(so3.exp(np.array([0.0, 0.0, yaw])), [*p_tool, 0.0]) @ tool.T_rest
    T_target = se3.make(so3.exp(np.array([0.0, 0.0, rng.uniform(-0.5, 0.5)])), [*p_target, 0.0])
    return T_tool, T_target @ target.T_rest


def _steadying_grip(
    T_target: np.ndarray,
    target: assets.ObjectModel,
    shoulder: np.ndarray,
    right_joints: np.ndarray,
    eye: np.ndarray,
    skin_rgb: tuple[int, int, int],
) -> hand.Grip:
    """The left hand's grip on the rim of the target at ``T_target`` (4, 4), its arm reaching from the left
    ``shoulder`` (3,). By default the far side of the rim, toward the demonstrator, so the arm stays behind
    the tool; when that arm hides any of the right hand's joints ``right_joints`` (M, 3, over the frames the
    left hand is out) from the camera at ``eye`` (3,), the rim point on the shoulder's half of the rim and the
    half away from the camera (a hand on the near rim, large in the foreground, cut MediaPipe's rate on the
    right hand of seed 2's scoop from 86 to 69 %), within STEADY_REACH_M of the shoulder, whose arm hides the
    fewest (nearest the far side among equals): a person
    filming a demonstration keeps the working hand in view (issue 7: on seed 2's brush the far side's arm
    hid 2 % of the joints and MediaPipe found the right hand in 25 % of its frames, 74 % with the arm moved)."""
    vertices = assets.render_mesh(target).vertices
    centre = T_target[:3, 3]
    default = np.array([shoulder[0], centre[1] + 0.3, shoulder[2]])
    to_shoulder = (shoulder - centre)[:2] / np.linalg.norm((shoulder - centre)[:2])
    d0 = (default - centre)[:2] / np.linalg.norm((default - centre)[:2])
    away = (centre - eye)[:2] / np.linalg.norm((centre - eye)[:2])
    angles = sorted(np.arange(STEADY_STEP_DEG, 360.0, STEADY_STEP_DEG), key=lambda a: min(a, 360.0 - a))
    towards = [default]  # then by their angle from it, either way, on the shoulder's half and the far half
    for a in np.deg2rad(angles):
        d = so3.exp(np.array([0.0, 0.0, a]))[:2, :2] @ d0
        if d @ to_shoulder > 0 and d @ away > 0:
            towards.append(np.array([*(centre[:2] + 0.3 * d), shoulder[2]]))
    best, best_hidden = None, np.inf
    for k, toward in enumerate(towards):
        rim = hand.rim_grip(T_target, vertices, toward)
        T = T_target @ rim.T_obj_from_grip
        if k > 0 and np.linalg.norm(T[:3, 3] - shoulder) > STEADY_REACH_M:
            continue
        arm = hand.pose_hand(T, rim.radius_m, 1.0, shoulder, right=False, skin_rgb=skin_rgb).mesh
        hidden = float(hidden_by(arm, eye, right_joints).mean())
        if hidden < best_hidden:
            best, best_hidden = rim, hidden
        if hidden == 0.0:
            break
    return best


def _blend(T_a: np.ndarray, T_b: np.ndarray, n: int) -> np.ndarray:
    """n poses (n, 4, 4) from T_a (exclusive) to T_b (inclusive) on a minimum-jerk time law."""
    return np.array(
        [se3.interpolate(T_a, T_b, s) for s in min_jerk(np.arange(1, n + 1) / max(n, 1))]
    ).reshape(n, 4, 4)


def _facing(R_grip: np.ndarray, view: np.ndarray) -> np.ndarray:
    """``R_grip`` (3, 3) turned about the vertical by the least angle that puts its palm normal (+y), seen
    from above, along the viewing direction ``view`` (3,) or against it."""
    n, v = R_grip[:2, 1], np.asarray(view, dtype=float)[:2]
    if np.linalg.norm(n) < 1e-6:  # the palm already faces up or down
        return R_grip
    a = (np.arctan2(v[1], v[0]) - np.arctan2(n[1], n[0]) + np.pi / 2) % np.pi - np.pi / 2
    return so3.exp(np.array([0.0, 0.0, a])) @ R_grip


def _hand_track(
    T_grip: np.ndarray,
    grip: hand.Grip,
    home: np.ndarray,
    *,
    reach: tuple[int, int],
    hold: tuple[int, int],
    n_frames: int,
    fps: float,
    eye: np.ndarray,
) -> _HandTrack:
    """A hand that waits at ``home`` (3,), reaches during frames ``reach`` = (start, grasp start), closes by
    ``hold[0]``, follows the grip poses ``T_grip`` (N, 4, 4) until ``hold[1]``, then opens and withdraws.
    It closes in from PREGRASP_M away: off the palm for a power grip, back along the fingers for a pinch or hook
    (its fingers slide into the loop). At rest it is turned about the vertical from its grasp orientation
    so that its palm or back faces the camera at ``eye`` (3,), as a relaxed open hand lies, not edge-on."""
    T_home = se3.make(_facing(T_grip[hold[0], :3, :3], np.asarray(home) - eye), np.asarray(home, dtype=float))
    axis, sign = (1, 1.0) if grip.style == "power" else (2, -1.0)

    def pre(T: np.ndarray) -> np.ndarray:
        return se3.make(T[:3, :3], T[:3, 3] + sign * PREGRASP_M * T[:3, axis] + [0.0, 0.0, 0.04])

    poses = np.repeat(T_home[None], n_frames, axis=0)
    closure = np.full(n_frames, 0.1)
    a, g0 = reach
    g, r = hold
    poses[a + 1 : g0 + 1] = _blend(T_home, pre(T_grip[g]), g0 - a)
    poses[g0 + 1 : g + 1] = _blend(pre(T_grip[g]), T_grip[g], g - g0)
    closure[g0 : g + 1] = 0.1 + 0.9 * min_jerk(np.linspace(0.0, 1.0, g - g0 + 1))
    poses[g : r + 1] = T_grip[g : r + 1]
    closure[g : r + 1] = 1.0
    n_open = max(1, round(RELEASE_S * fps))
    n_away = max(1, n_frames - 1 - r - n_open)
    poses[r + 1 : r + n_open + 1] = T_grip[r]
    closure[r : r + n_open + 1] = 1.0 - 0.9 * min_jerk(np.linspace(0.0, 1.0, n_open + 1))
    half = max(1, n_away // 2)
    tail = np.concatenate(
        [_blend(T_grip[r], pre(T_grip[r]), half), _blend(pre(T_grip[r]), T_home, n_away - half)]
    )
    poses[r + n_open + 1 :] = tail[: n_frames - r - n_open - 1]
    return _HandTrack(poses, closure)


@dataclass(frozen=True)
class _Hand:
    """One hand of the demo: its track, the grip it closes to, its shoulder (3,), which hand it is and the
    skin colour (RGB)."""

    track: _HandTrack
    grip: hand.Grip
    shoulder: np.ndarray
    right: bool
    skin_rgb: tuple[int, int, int]

    def pose(self, i: int) -> hand.HandPose:
        """The hand posed at frame ``i``."""
        return hand.pose_hand(
            self.track.T_world_from_grip[i],
            self.grip.radius_m,
            self.track.closure[i],
            self.shoulder,
            right=self.right,
            style=self.grip.style,
            span_m=self.grip.span_m,
            skin_rgb=self.skin_rgb,
        )


@dataclass(frozen=True)
class DemoPlan:
    """What a demo shows, before rendering: the tool and target, the tool's pose per frame ``T_tool``
    (N, 4, 4) and the target's ``T_target`` (4, 4) in the table frame, the keyframes (t_0, t_g, t_f and
    t_end = the release), the hands, the demonstrator's body pose ``T_body`` (4, 4) and the camera
    ``T_world_from_cam`` (4, 4) the hands were turned toward."""

    tool: assets.ObjectModel
    target: assets.ObjectModel
    T_tool: np.ndarray
    T_target: np.ndarray
    keyframes: dict[str, int]
    hands: tuple[_Hand, ...]
    T_body: np.ndarray
    T_world_from_cam: np.ndarray


def plan_demo(config: DemoConfig) -> DemoPlan:
    """The layout, motion and hands of ``config``'s demo (seeded by ``config.seed``)."""
    tool = assets.build(config.tool, config.shape_seed)
    target = assets.build(config.target, config.shape_seed)
    recording.check_pair(config.function, tool, target)
    layout_rng, motion_rng, _, _, _, person_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(6)
    )
    grip = hand.tool_grip(tool)
    side = -1.0 if grip.style != "power" else 1.0
    T_body = _body_pose(person_rng, side)
    right_shoulder, left_shoulder = (
        se3.apply(T_body, np.array(p)) for p in (RIGHT_SHOULDER_M, LEFT_SHOULDER_M)
    )
    T_tool0, T_target = _layout(tool, target, grip, right_shoulder, side, layout_rng)
    # In use the tool faces the way that keeps the forearm pointing back to the shoulder (a mug is poured by
    # rolling the wrist); the pace runs from careful (seed 0, like the real demo) to brisk, spread evenly
    # over the seeds by the golden ratio.
    p_goal = se3.apply(T_target, target.keypoints["interaction"])
    yaw = _yaw_toward(p_goal, right_shoulder) - _forearm_yaw(np.eye(3), grip)
    motion = function_motion(
        config.function,
        tool,
        target,
        T_tool0,
        T_target,
        rng=motion_rng,
        fps=config.fps,
        human=True,
        pace=human_pace((config.seed * 0.6180339887) % 1.0),
        heading=np.array([np.cos(yaw), np.sin(yaw), 0.0]),
    )
    kf = motion.keyframes
    t_release = _release_index(motion.T_world_from_tool, kf["t_f"])
    n_extra = max(1, round((RELEASE_S + WITHDRAW_S) * config.fps) - (len(motion.t_s) - 1 - t_release))
    T_tool = np.concatenate([motion.T_world_from_tool, np.repeat(motion.T_world_from_tool[-1:], n_extra, 0)])
    n = len(T_tool)
    T_world_from_cam = camera.demo_camera(config.camera_preset())
    timing = dict(
        reach=(motion.phase.index("approach"), motion.phase.index("grasp")),
        hold=(kf["t_g"], t_release),
        n_frames=n,
        fps=config.fps,
        eye=T_world_from_cam[:3, 3],
    )
    home = se3.apply(T_body, np.array(RIGHT_HOME_M))
    carried = len(motion.phase) - 1 - motion.phase[::-1].index("transport")
    lifted_roll = SCOOP_ROLL_RAD if config.function == "scoop" and grip.style == "power" else 0.0
    T_grip = _grip_track(T_tool, grip, carried, lifted_roll)
    tone = skin.skin_tone(config.seed)
    hands = [_Hand(_hand_track(T_grip, grip, home, **timing), grip, right_shoulder, True, tone)]
    second = config.second_hand
    if second is None:
        second = bool(person_rng.uniform() < SECOND_HAND_SHARE)
    if second:
        frames = range(timing["reach"][0], t_release + 1)
        right_joints = np.concatenate([hands[0].pose(i).joints for i in frames])
        rim = _steadying_grip(T_target, target, left_shoulder, right_joints, timing["eye"], tone)
        T_rim = np.repeat((T_target @ rim.T_obj_from_grip)[None], n, axis=0)
        home = se3.apply(T_body, np.array(LEFT_HOME_M))
        hands.append(_Hand(_hand_track(T_rim, rim, home, **timing), rim, left_shoulder, False, tone))
    keyframes = {"t_0": 0, "t_g": kf["t_g"], "t_f": kf["t_f"], "t_end": t_release}
    return DemoPlan(tool, target, T_tool, T_target, keyframes, tuple(hands), T_body, T_world_from_cam)


@dataclass(frozen=True)
class _ParticleTrack:
    """Particles seen in every frame: centres (N, P, 3) and rotations (N, P, 3, 3) in the world, one
    template mesh in the particle frame, and each particle's colour (P, 3) uint8."""

    positions: np.ndarray
    rotations: np.ndarray
    template: shapes.Mesh
    rgb: np.ndarray

    def mesh(self, i: int) -> assets.RenderMesh:
        """All particles of frame ``i`` as one mesh in world coordinates (identity pose)."""
        v, f = self.template
        verts = np.einsum("pij,vj->pvi", self.rotations[i], v) + self.positions[i][:, None]
        faces = f[None] + len(v) * np.arange(len(verts))[:, None, None]
        face_rgb = np.repeat(self.rgb, len(f), axis=0)
        return assets.RenderMesh(
            verts.reshape(-1, 3), faces.reshape(-1, 3), face_rgb, np.zeros(len(face_rgb), dtype=np.int32)
        )


def _particle_track(
    function: str,
    tool: assets.ObjectModel,
    target: assets.ObjectModel,
    T_tool: np.ndarray,
    T_target: np.ndarray,
    fps: float,
    count: int | None,
) -> _ParticleTrack | None:
    """The function's particles (``count`` of them, None: its default) moved by MuJoCo as the tool follows
    its poses ``T_tool`` (N, 4, 4), one per frame at ``fps`` (the tool is its own end effector); None for
    functions without particles or with ``count`` 0."""
    if function not in physics.PARTICLES or count == 0:
        return None
    config = physics.PhysicsConfig(dt_s=PARTICLE_DT_S, particles=count)
    world = physics.build_world(function, tool, target, T_tool[0], T_target, T_tool[0], config)
    bodies, d = world.particle_bodies, world.data
    if len(bodies) == 0:  # a user tool or target without a cavity to hold them
        return None
    world.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    world.model.opt.sleep_tolerance = PARTICLE_SLEEP_TOLERANCE
    t_frames = np.arange(len(T_tool)) / fps
    n_settle = round(PARTICLE_SETTLE_S / PARTICLE_DT_S)
    k_frames = n_settle + np.round(t_frames / PARTICLE_DT_S).astype(int)
    pos, quat = ee_path(t_frames, T_tool, (np.arange(1, k_frames[-1] + 1) - n_settle) * PARTICLE_DT_S)
    positions = np.empty((len(T_tool), len(bodies), 3))
    rotations = np.empty((len(T_tool), len(bodies), 3, 3))
    k = 0
    for i, k_i in enumerate(k_frames):
        while k < k_i:
            d.mocap_pos[world.mocap], d.mocap_quat[world.mocap] = pos[k], quat[k]
            world.step()
            k += 1
        positions[i], rotations[i] = d.xpos[bodies], d.xmat[bodies].reshape(-1, 3, 3)
    g = world.particle_geoms[0]
    size = world.model.geom_size[g]
    boxes = world.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
    template = shapes.box_mesh(*size) if boxes else shapes.sphere_mesh(size[0])
    shade = 0.85 + 0.3 * ((np.arange(len(bodies)) * 0.618034) % 1.0)
    rgb = np.clip(np.outer(shade, PARTICLE_RGB[function]), 0, 255).astype(np.uint8)
    return _ParticleTrack(positions, rotations, template, rgb)


def front_lit(light: Light) -> Light:
    """``light`` moved, if it shines from beyond the table (+y, toward the camera), to the camera's side of it
    (its direction's y mirrored): people film a demonstration with the light behind or beside the camera, and
    a hand lit from behind shows the camera only its flat ambient side, which a hand detector misses
    (issue 7: MediaPipe found seed 1's right hand in 15-68 % of frames per function, 73-92 % lit from the
    front)."""
    x, y, z = light.direction
    return dataclasses.replace(light, direction=(x, -abs(y), z))


def _release_index(T_tool: np.ndarray, t_f: int) -> int:
    """The first frame after ``t_f`` from which the tool stays at its final pose."""
    moving = np.flatnonzero(np.any(np.abs(T_tool - T_tool[-1]) > 1e-9, axis=(1, 2)))
    return max(int(moving[-1]) + 1 if len(moving) else 0, t_f + 1)


def _hand_message(
    joints_world: np.ndarray,
    T_cam_from_world: np.ndarray,
    K: np.ndarray,
    depth_m: np.ndarray,
    rng: np.random.Generator,
    index: int,
    t_ns: int,
    handedness: str,
) -> HandKeypoints | None:
    """An estimator-like detection of one hand, or None when its wrist is outside the image."""
    joints = se3.apply(T_cam_from_world, joints_world)
    h, w = depth_m.shape
    uv_true = pinhole.project(K, joints)
    u0, v0 = uv_true[0]
    if joints[0, 2] <= 0 or not (0 <= u0 < w and 0 <= v0 < h):
        return None
    noisy = joints + rng.normal(0, KEYPOINT_OFFSET_STD_M, 3) + rng.normal(0, KEYPOINT_JITTER_STD_M, (21, 3))
    uv = pinhole.project(K, noisy)
    ui = np.clip(np.round(uv_true).astype(int), [0, 0], [w - 1, h - 1])
    seen = depth_m[ui[:, 1], ui[:, 0]]
    visible = (seen == 0) | (joints[:, 2] <= seen + 0.015)
    msg = HandKeypoints(
        timestamp=convert.stamp(t_ns),
        frame_id="camera",
        frame_index=index,
        handedness=handedness,
        source="sim",
    )
    msg.joints.extend(convert.vec3(p) for p in noisy)
    msg.pixels.extend(float(c) for c in uv.reshape(-1))
    msg.confidence.extend(float(c) for c in np.where(visible, 0.9, 0.4))
    return msg


def write_demo(path: str | os.PathLike[str], config: DemoConfig, *, progress: bool = False) -> None:
    """Render and write the demo log of ``config`` to ``path`` (atomic; byte-identical for equal configs)."""
    plan = plan_demo(config)
    tool, target, T_tool, T_target, kf = plan.tool, plan.target, plan.T_tool, plan.T_target, plan.keyframes
    n = len(T_tool)
    _, _, noise_rng, mask_rng, kp_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(5)
    )

    K, T_world_from_cam = config.intrinsics(), plan.T_world_from_cam
    T_cam_from_world = se3.inverse(T_world_from_cam)
    tool_mesh, target_mesh = assets.render_mesh(tool), assets.render_mesh(target)
    torso = skin.torso_mesh(plan.T_body)
    particles = _particle_track(config.function, tool, target, T_tool, T_target, config.fps, config.particles)
    arms_xy = [backdrop.sweep_xy(h.track.T_world_from_grip[:, :3, 3], h.shoulder) for h in plan.hands]
    avoid_xy = np.concatenate([T_tool[:, :2, 3], T_target[None, :2, 3], *arms_xy])
    scenery = backdrop.backdrop(config.seed, Table(), (0.0, 1.0), avoid_xy=avoid_xy)
    scenery = dataclasses.replace(scenery, light=front_lit(scenery.light))
    # The table's pose is ground truth: it goes on /gt/scene only, not into the provenance stages can read.
    provenance = Provenance(stage="sim demo", params=_settings(config))
    settings = {**_settings(config), "T_camera_from_table": np.round(T_cam_from_world, 12).tolist()}
    if particles is not None:
        settings["particles"] = particles.positions.shape[1]

    with LogWriter(path, provenance=provenance) as writer:
        writer.write("/task", recording.task_message(config.function, tool, target), 0)
        scene = recording.scene_message(
            kind="demo",
            function=config.function,
            frame_id="camera",
            objects=[
                (config.tool, tool, T_cam_from_world @ T_tool[0]),
                (config.target, target, T_cam_from_world @ T_target),
            ],
            layout_seed=config.seed,
            T_frame_from_cam=np.eye(4),
            settings=settings,
        )
        writer.write("/gt/scene", scene, 0)
        step = FunctionStep(
            function=config.function, t_0=0, t_g=kf["t_g"], t_f=kf["t_f"], t_end=kf["t_end"], confidence=1.0
        )
        writer.write(
            "/gt/function_plan", FunctionPlan(timestamp=convert.stamp(0), steps=[step], source="sim"), 0
        )
        frames = tqdm(range(n), desc="sim demo", unit="frame", disable=not progress, leave=False)
        sensor = noise.DepthSensor(config.depth_noise, noise_rng)
        for i in frames:
            t_ns = round(i * 1e9 / config.fps)
            posed = [h.pose(i) for h in plan.hands]
            meshes = [(tool_mesh, T_tool[i]), (target_mesh, T_target), (torso, np.eye(4))]
            meshes += [(p.mesh, np.eye(4)) for p in posed]
            if particles is not None:  # after the tool (0) and target (1) that /masks are cut from
                meshes.append((particles.mesh(i), np.eye(4)))
            meshes += scenery.clutter  # render-only, after everything else
            frame = render(
                meshes,
                K,
                T_world_from_cam,
                config.width,
                config.height,
                table=scenery.table,
                light=scenery.light,
            )
            recording.write_rgbd(
                writer,
                frame,
                K,
                t_ns,
                noise_rng,
                clean_depth=config.clean_depth,
                sensor=sensor,
                jpeg_quality=config.jpeg_quality,
            )
            if i == 0:
                recording.write_masks(writer, frame.instance, mask_rng, t_ns)
            if config.hand_keypoints:
                for p, h in zip(posed, plan.hands, strict=True):
                    msg = _hand_message(
                        p.joints,
                        T_cam_from_world,
                        K,
                        frame.depth_m,
                        kp_rng,
                        i,
                        t_ns,
                        "right" if h.right else "left",
                    )
                    if msg is not None:
                        writer.write("/hand/keypoints", msg, t_ns)
            recording.write_ground_truth_frame(
                writer, tool, T_cam_from_world @ T_tool[i], T_cam_from_world @ T_target, "camera", i, t_ns
            )


def _settings(config: DemoConfig) -> dict:
    out = asdict(config)
    out["kind"] = "demo"
    return out
