"""`mftool sim demo`: a simulated human demonstration, shaped like a real RGB-D recording.

A demonstrator sits behind the table facing the fixed camera. The tool rests on the table to the
demonstrator's right (the camera's left) and the target to its left. The right hand reaches from beside the
torso, closes on the handle at t_g, the tool follows the scripted human motion of
:func:`mftool.sim.motions.function_motion` (transport, function at t_f, back to its start), then the hand
opens and withdraws. With ``second_hand`` the left hand holds the target's rim from the approach to the
release. The world is the "table" frame (table top z = 0, y from the camera toward the demonstrator); all
ground truth is written in the camera frame.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import mujoco
import numpy as np
from tqdm import tqdm

from mftool.errors import InputError
from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log._generated.function_plan_pb2 import FunctionPlan, FunctionStep
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import assets, camera, checks, hand, physics, recording, shapes
from mftool.sim.motions import function_motion, min_jerk
from mftool.sim.render import Table, render

#: Shoulders and hips of the seated demonstrator in the table frame (m).
RIGHT_SHOULDER_M = (-0.19, 0.60, 0.36)
LEFT_SHOULDER_M = (0.19, 0.60, 0.36)
TORSO_M = (0.0, 0.62, -0.20)
#: Where a resting hand waits, relative to its shoulder (m), and how far a hand backs off before closing.
HOME_OFFSET_M = (0.06, -0.22, -0.30)
PREGRASP_M = 0.06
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


@dataclass(frozen=True)
class DemoConfig(recording.RecordingConfig):
    """Everything that determines a demo log: the shared recording options plus timing and hands;
    ``particles`` overrides the function's particle count (None: ``physics.PARTICLES``)."""

    seed: int = 0
    fps: float = 15.0
    hand_keypoints: bool = True
    second_hand: bool = False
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


def _layout(
    tool: assets.ObjectModel, target: assets.ObjectModel, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """T_table_from_tool0 and T_table_from_target (4, 4): tool right of the target, facing it, apart by
    their footprints plus a gap."""
    tool_v = se3.apply(tool.T_rest, assets.render_mesh(tool).vertices)
    target_v = se3.apply(target.T_rest, assets.render_mesh(target).vertices)
    tool_half = float(np.max(np.linalg.norm(tool_v[:, :2] - tool_v[:, :2].mean(0), axis=1)))
    target_half = float(np.max(np.linalg.norm(target_v[:, :2], axis=1)))
    gap = tool_half + target_half + rng.uniform(0.03, 0.06)
    centre = np.array([rng.uniform(-0.02, 0.02), rng.uniform(-0.01, 0.05)])
    p_target = centre + np.array([0.45 * gap, rng.uniform(-0.02, 0.04)])
    p_tool = centre - np.array([0.55 * gap, rng.uniform(-0.04, 0.02)])
    x_rest = tool.T_rest[:3, 0]
    heading = np.arctan2(*(p_target - p_tool)[::-1]) - np.arctan2(x_rest[1], x_rest[0])
    yaw = heading + np.deg2rad(rng.normal(0.0, 8.0))
    T_tool = se3.make(so3.exp(np.array([0.0, 0.0, yaw])), [*p_tool, 0.0]) @ tool.T_rest
    T_target = se3.make(so3.exp(np.array([0.0, 0.0, rng.uniform(-0.5, 0.5)])), [*p_target, 0.0])
    return T_tool, T_target @ target.T_rest


def _blend(T_a: np.ndarray, T_b: np.ndarray, n: int) -> np.ndarray:
    """n poses (n, 4, 4) from T_a (exclusive) to T_b (inclusive) on a minimum-jerk time law."""
    return np.array(
        [se3.interpolate(T_a, T_b, s) for s in min_jerk(np.arange(1, n + 1) / max(n, 1))]
    ).reshape(n, 4, 4)


def _hand_track(
    T_grip: np.ndarray,
    shoulder: np.ndarray,
    *,
    reach: tuple[int, int],
    hold: tuple[int, int],
    n_frames: int,
    fps: float,
) -> _HandTrack:
    """A hand that waits at home, reaches during frames ``reach`` = (start, grasp start), closes by
    ``hold[0]``, follows the grip poses ``T_grip`` (N, 4, 4) until ``hold[1]``, then opens and withdraws."""
    T_home = se3.make(T_grip[hold[0], :3, :3], np.asarray(shoulder) + HOME_OFFSET_M)

    def pre(T: np.ndarray) -> np.ndarray:
        return se3.make(T[:3, :3], T[:3, 3] + PREGRASP_M * T[:3, 1] + [0.0, 0.0, 0.04])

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
    pos, quat = checks.ee_path(t_frames, T_tool, (np.arange(1, k_frames[-1] + 1) - n_settle) * PARTICLE_DT_S)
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
    uv_true = camera.project(K, joints)
    u0, v0 = uv_true[0]
    if joints[0, 2] <= 0 or not (0 <= u0 < w and 0 <= v0 < h):
        return None
    noisy = joints + rng.normal(0, KEYPOINT_OFFSET_STD_M, 3) + rng.normal(0, KEYPOINT_JITTER_STD_M, (21, 3))
    uv = camera.project(K, noisy)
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
    tool = assets.build(config.tool, config.shape_seed)
    target = assets.build(config.target, config.shape_seed)
    recording.check_pair(config.function, tool, target)
    layout_rng, motion_rng, noise_rng, mask_rng, kp_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(5)
    )
    T_tool0, T_target = _layout(tool, target, layout_rng)
    motion = function_motion(
        config.function, tool, target, T_tool0, T_target, rng=motion_rng, fps=config.fps, human=True
    )
    kf = motion.keyframes
    t_release = _release_index(motion.T_world_from_tool, kf["t_f"])
    n_extra = max(1, round((RELEASE_S + WITHDRAW_S) * config.fps) - (len(motion.t_s) - 1 - t_release))
    T_tool = np.concatenate([motion.T_world_from_tool, np.repeat(motion.T_world_from_tool[-1:], n_extra, 0)])
    n = len(T_tool)
    reach = (motion.phase.index("approach"), motion.phase.index("grasp"))
    grip = hand.tool_grip(tool)
    right = _hand_track(
        T_tool @ grip.T_obj_from_grip,
        np.array(RIGHT_SHOULDER_M),
        reach=reach,
        hold=(kf["t_g"], t_release),
        n_frames=n,
        fps=config.fps,
    )
    hands = [(right, grip.radius_m, np.array(RIGHT_SHOULDER_M), True)]
    if config.second_hand:
        rim = hand.rim_grip(T_target, assets.render_mesh(target).vertices, np.array(LEFT_SHOULDER_M))
        T_rim = np.repeat((T_target @ rim.T_obj_from_grip)[None], n, axis=0)
        left = _hand_track(
            T_rim,
            np.array(LEFT_SHOULDER_M),
            reach=reach,
            hold=(kf["t_g"], t_release),
            n_frames=n,
            fps=config.fps,
        )
        hands.append((left, rim.radius_m, np.array(LEFT_SHOULDER_M), False))

    K = camera.intrinsics(config.width, config.height)
    T_world_from_cam = camera.demo_camera()
    T_cam_from_world = se3.inverse(T_world_from_cam)
    tool_mesh, target_mesh = assets.render_mesh(tool), assets.render_mesh(target)
    torso = hand.torso_mesh(se3.make(np.eye(3), TORSO_M))
    particles = _particle_track(config.function, tool, target, T_tool, T_target, config.fps, config.particles)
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
            function=config.function, t_0=0, t_g=kf["t_g"], t_f=kf["t_f"], t_end=t_release, confidence=1.0
        )
        writer.write(
            "/gt/function_plan", FunctionPlan(timestamp=convert.stamp(0), steps=[step], source="sim"), 0
        )
        frames = tqdm(range(n), desc="sim demo", unit="frame", disable=not progress, leave=False)
        for i in frames:
            t_ns = round(i * 1e9 / config.fps)
            posed = [
                hand.pose_hand(
                    track.T_world_from_grip[i],
                    radius,
                    track.closure[i],
                    shoulder,
                    right=is_right,
                    skin_rgb=hand.skin_tone(config.seed),
                )
                for track, radius, shoulder, is_right in hands
            ]
            meshes = [(tool_mesh, T_tool[i]), (target_mesh, T_target), (torso, np.eye(4))]
            meshes += [(p.mesh, np.eye(4)) for p in posed]
            if particles is not None:  # after the tool (0) and target (1) that /masks are cut from
                meshes.append((particles.mesh(i), np.eye(4)))
            frame = render(meshes, K, T_world_from_cam, config.width, config.height, table=Table())
            recording.write_rgbd(
                writer,
                frame,
                K,
                t_ns,
                noise_rng,
                clean_depth=config.clean_depth,
                depth_noise=config.depth_noise,
                jpeg_quality=config.jpeg_quality,
            )
            if i == 0:
                recording.write_masks(writer, frame.instance, mask_rng, t_ns)
            if config.hand_keypoints:
                for p, (_, _, _, is_right) in zip(posed, hands, strict=True):
                    msg = _hand_message(
                        p.joints,
                        T_cam_from_world,
                        K,
                        frame.depth_m,
                        kp_rng,
                        i,
                        t_ns,
                        "right" if is_right else "left",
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
