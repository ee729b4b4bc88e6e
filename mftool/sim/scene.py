"""`mftool sim scene`: one RGB-D observation of a test tool and target placed at random for the robot.

Frame "base" is the robot base with the table top at z = 0. The tool rests on the table and the target
stands on it, each at a random position in the workspace (x in [0.35, 0.70] m, y in [-0.25, 0.25] m) and a
random heading, drawn from ``layout_seed`` until their footprints do not overlap and both lie wholly
inside the camera image. The camera is fixed relative to the base (:func:`mftool.sim.camera.scene_camera`)
and written to /camera/extrinsics; ground truth (/gt/...) is in the base frame.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import numpy as np

from mftool.errors import ConfigError
from mftool.geometry import pinhole, se3, so3
from mftool.log import convert
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import assets, backdrop, camera, noise, recording
from mftool.sim.render import Table, render

WORKSPACE_X_M = (0.35, 0.70)
WORKSPACE_Y_M = (-0.25, 0.25)
TABLE = Table(x_range_m=(0.0, 0.85), y_range_m=(-0.42, 0.42))
GAP_M = 0.03
MARGIN_PX = 4
MAX_TRIES = 500


@dataclass(frozen=True)
class SceneConfig(recording.RecordingConfig):
    """Everything that determines a scene log: the shared recording options plus the layout seed."""

    layout_seed: int = 0


def footprint(model: assets.ObjectModel) -> tuple[np.ndarray, float]:
    """Centre offset (2,) and radius (m) of the resting object's footprint, in the table plane."""
    v = se3.apply(model.T_rest, assets.render_mesh(model).vertices)[:, :2]
    centre = (v.min(axis=0) + v.max(axis=0)) / 2
    return centre, float(np.max(np.linalg.norm(v - centre, axis=1)))


def _in_view(points: np.ndarray, K: np.ndarray, T_cam_from_base: np.ndarray, width: int, height: int) -> bool:
    p = se3.apply(T_cam_from_base, points)
    if np.any(p[:, 2] <= 0.05):
        return False
    uv = pinhole.project(K, p)
    return bool(
        np.all(uv >= MARGIN_PX)
        and np.all(uv[:, 0] < width - MARGIN_PX)
        and np.all(uv[:, 1] < height - MARGIN_PX)
    )


def place(
    tool: assets.ObjectModel,
    target: assets.ObjectModel,
    rng: np.random.Generator,
    K: np.ndarray,
    T_base_from_cam: np.ndarray,
    width: int,
    height: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Random non-overlapping resting poses T_base_from_tool, T_base_from_target (4, 4) inside the
    workspace and the camera view."""
    T_cam_from_base = se3.inverse(T_base_from_cam)
    models = (tool, target)
    feet = [footprint(m) for m in models]
    verts = [assets.render_mesh(m).vertices for m in models]
    for _ in range(MAX_TRIES):
        poses, centres = [], []
        for model, (offset, _), v in zip(models, feet, verts, strict=True):
            yaw = rng.uniform(-np.pi, np.pi)
            R = so3.exp(np.array([0.0, 0.0, yaw]))
            c = np.array([rng.uniform(*WORKSPACE_X_M), rng.uniform(*WORKSPACE_Y_M)])
            # Put the footprint centre (not the object origin) at c.
            t = np.array([*(c - R[:2, :2] @ offset), 0.0])
            T = se3.make(R, t) @ model.T_rest
            poses.append(T)
            centres.append(c)
            if not _in_view(se3.apply(T, v), K, T_cam_from_base, width, height):
                break
        else:
            if np.linalg.norm(centres[0] - centres[1]) > feet[0][1] + feet[1][1] + GAP_M:
                return poses[0], poses[1]
    raise ConfigError(
        f"could not place {tool.name} and {target.name} apart inside the workspace and the camera view "
        f"in {MAX_TRIES} tries; try a larger --size or smaller objects"
    )


def write_scene(path: str | os.PathLike[str], config: SceneConfig) -> None:
    """Render and write the scene log of ``config`` to ``path`` (atomic; byte-identical for equal configs)."""
    tool = assets.build(config.tool, config.shape_seed)
    target = assets.build(config.target, config.shape_seed)
    recording.check_pair(config.function, tool, target)
    layout_rng, noise_rng, mask_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(config.layout_seed).spawn(3)
    )
    K = config.intrinsics()
    T_base_from_cam = camera.scene_camera(config.camera_preset())
    T_tool, T_target = place(tool, target, layout_rng, K, T_base_from_cam, config.width, config.height)
    settings = asdict(config)
    settings["kind"] = "scene"
    meshes = [(assets.render_mesh(tool), T_tool), (assets.render_mesh(target), T_target)]
    # Render-only clutter outside the workspace and the robot base's corner, the room beyond the base.
    keep_clear = ((WORKSPACE_X_M, WORKSPACE_Y_M), ((-0.2, 0.3), (-0.2, 0.2)))
    scenery = backdrop.backdrop(config.layout_seed, TABLE, (-1.0, 0.0), keep_clear=keep_clear)
    meshes += scenery.clutter
    frame = render(
        meshes, K, T_base_from_cam, config.width, config.height, table=scenery.table, light=scenery.light
    )

    with LogWriter(path, provenance=Provenance(stage="sim scene", params=settings)) as writer:
        writer.write("/task", recording.task_message(config.function, tool, target), 0)
        writer.write("/camera/extrinsics", convert.frame_transform(T_base_from_cam, "base", "camera", 0), 0)
        scene = recording.scene_message(
            kind="scene",
            function=config.function,
            frame_id="base",
            objects=[(config.tool, tool, T_tool), (config.target, target, T_target)],
            layout_seed=config.layout_seed,
            T_frame_from_cam=T_base_from_cam,
            settings=settings,
        )
        writer.write("/gt/scene", scene, 0)
        recording.write_rgbd(
            writer,
            frame,
            K,
            0,
            noise_rng,
            clean_depth=config.clean_depth,
            sensor=noise.DepthSensor(config.depth_noise, noise_rng),
            jpeg_quality=config.jpeg_quality,
        )
        recording.write_masks(writer, frame.instance, mask_rng)
        recording.write_ground_truth_frame(writer, tool, T_tool, T_target, "base", 0, 0)
