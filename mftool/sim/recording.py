"""What a simulated recording puts on its channels, shared by demos and scenes.

A rendered frame becomes /camera/color (JPEG), /camera/depth (16UC1 mm, noisy unless clean) and
/camera/calibration; the first frame's instance buffer becomes /masks as a detector would give them (each
mask eroded or dilated by 1-2 pixels, seeded); the task text goes on /task; ground truth goes on /gt/...
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from mftool.errors import InputError
from mftool.geometry import se3
from mftool.geometry.function_frame import function_frame
from mftool.log import convert
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.sim_scene_pb2 import SimObject, SimScene
from mftool.log._generated.task_pb2 import Task
from mftool.log.writer import LogWriter
from mftool.sim import assets, camera, noise
from mftool.sim.assets import ObjectModel
from mftool.sim.render import Frame

_PHRASES = {
    "pour": "pour its contents into the {target}",
    "cut": "cut the {target}",
    "scoop": "scoop the beans out of the {target}",
    "brush": "brush the crumbs across the {target}",
    "pound": "pound the nail into the {target}",
}


@dataclass(frozen=True)
class RecordingConfig:
    """What every simulated recording is determined by (recorded in its provenance and /gt/scene settings).

    ``preset`` names a :data:`mftool.sim.camera.PRESETS` camera: its colour intrinsics, scaled to ``width``,
    its standoff, and its depth footprint, which replaces the field of view, tilt and range of
    ``depth_noise`` (so the recorded ``depth_noise`` is the one applied). None: the Azure Kinect 720p
    colour camera and ``depth_noise`` as given (by default the WFOV binned footprint, as kinect-720p).
    """

    function: str
    tool: str
    target: str
    shape_seed: int = 0
    width: int = 640
    height: int = 360
    clean_depth: bool = False
    jpeg_quality: int = 90
    depth_noise: noise.DepthNoise = field(default_factory=noise.DepthNoise)
    preset: str | None = None

    def __post_init__(self) -> None:
        check_image_options(self.width, self.height, self.jpeg_quality)
        if self.preset is not None:
            footprint = camera.preset(self.preset).depth_footprint()
            object.__setattr__(self, "depth_noise", replace(self.depth_noise, **footprint))

    def camera_preset(self) -> camera.CameraPreset | None:
        """The preset named by ``preset`` (None without one)."""
        return None if self.preset is None else camera.preset(self.preset)

    def intrinsics(self) -> np.ndarray:
        """K (3, 3) of the colour camera at ``width`` x ``height``."""
        return camera.intrinsics(self.width, self.height, self.camera_preset())


def check_pair(function: str, tool: ObjectModel, target: ObjectModel) -> None:
    """InputError unless ``tool`` is a tool and ``target`` a target for ``function``."""
    if tool.role != "tool":
        raise InputError(f"--tool {tool.name}: is a {tool.role}, not a tool (see `mftool sim tools`)")
    if target.role != "target":
        raise InputError(f"--target {target.name}: is a {target.role}, not a target (see `mftool sim tools`)")
    if tool.function != function:
        raise InputError(
            f"--tool {tool.name}: is a {tool.function} tool, not a {function} tool "
            f"(see `mftool sim tools --function {function}`)"
        )


def check_image_options(width: int, height: int, jpeg_quality: int) -> None:
    """InputError for an image size outside 16..4096 pixels or a JPEG quality outside 1..100."""
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise InputError(f"--size {width}x{height}: width and height must lie in 16..4096 pixels")
    if not 1 <= jpeg_quality <= 100:
        raise InputError(f"--jpeg-quality {jpeg_quality}: expected 1 to 100")


def task_text(function: str, tool: ObjectModel, target: ObjectModel) -> str:
    """The task l_H, e.g. "use the mug to pour its contents into the bowl"."""
    noun = tool.category.replace("_", " ")
    return f"use the {noun} to " + _PHRASES[function].format(target=target.category.replace("_", " "))


def task_message(function: str, tool: ObjectModel, target: ObjectModel) -> Task:
    return Task(
        timestamp=convert.stamp(0),
        text=task_text(function, tool, target),
        tool=tool.name,
        target=target.name,
        functions=[function],
    )


def write_rgbd(
    writer: LogWriter,
    frame: Frame,
    K: np.ndarray,
    t_ns: int,
    rng: np.random.Generator,
    *,
    clean_depth: bool,
    sensor: noise.DepthSensor,
    jpeg_quality: int,
) -> np.ndarray:
    """Write one frame's colour (noise from ``rng``), depth (from the recording's ``sensor``) and calibration
    at ``t_ns``; returns the depth written (H, W) mm."""
    h, w = frame.depth_m.shape
    rgb = noise.noisy_color(frame.rgb, rng)
    if clean_depth:
        depth_mm = noise.clean_depth(frame.depth_m)
    else:
        depth_mm = sensor.depth(frame.depth_m, frame.ir, frame.cos_incidence, t_ns * 1e-9, K)
    writer.write("/camera/color", convert.compressed_image(rgb, "jpeg", t_ns, quality=jpeg_quality), t_ns)
    writer.write("/camera/depth", convert.raw_image(depth_mm, "16UC1", t_ns), t_ns)
    writer.write("/camera/calibration", convert.calibration(K, w, h, t_ns), t_ns)
    return depth_mm


def detector_mask(instance: np.ndarray, index: int, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """A detector-like binary mask (H, W) uint8 of ``instance == index``: eroded or dilated by 1-2 pixels
    (drawn from ``rng``), and a description of what was done."""
    mask = (instance == index).astype(np.uint8)
    px = int(rng.integers(1, 3))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
    if rng.random() < 0.5:
        return cv2.erode(mask, kernel), f"sim: instance buffer eroded {px} px"
    return cv2.dilate(mask, kernel), f"sim: instance buffer dilated {px} px"


def write_masks(writer: LogWriter, instance: np.ndarray, rng: np.random.Generator, t_ns: int = 0) -> None:
    """/masks for the tool (instance 0) and the target (instance 1) of the first frame."""
    for index, role in ((0, "tool"), (1, "target")):
        mask, how = detector_mask(instance, index, rng)
        writer.write("/masks", convert.object_mask(mask, role, 0, t_ns, how), t_ns)


def keypoints_in(tool: ObjectModel, T_frame_from_tool: np.ndarray) -> np.ndarray:
    """K = [p_func, p_grasp, p_center] (3, 3) of ``tool`` in the frame of ``T_frame_from_tool`` (4, 4)."""
    kp = np.stack([tool.keypoints[k] for k in ("function", "grasp", "center")])
    return se3.apply(T_frame_from_tool, kp)


def write_ground_truth_frame(
    writer: LogWriter,
    tool: ObjectModel,
    T_frame_from_tool: np.ndarray,
    T_frame_from_target: np.ndarray,
    frame_id: str,
    index: int,
    t_ns: int,
) -> None:
    """/gt/tool_pose, /gt/target_pose, /gt/keypoints and /gt/function_frames for one frame."""
    for topic, T in (("/gt/tool_pose", T_frame_from_tool), ("/gt/target_pose", T_frame_from_target)):
        msg = PoseInFrame(timestamp=convert.stamp(t_ns), frame_id=frame_id, pose=convert.fox_pose(T))
        writer.write(topic, msg, t_ns)
    p_func, p_grasp, p_center = keypoints_in(tool, T_frame_from_tool)
    stamp = convert.stamp(t_ns)
    kp = FunctionalKeypoints(timestamp=stamp, frame_id=frame_id, frame_index=index)
    kp.p_func.CopyFrom(convert.vec3(p_func))
    kp.p_grasp.CopyFrom(convert.vec3(p_grasp))
    kp.p_center.CopyFrom(convert.vec3(p_center))
    writer.write("/gt/keypoints", kp, t_ns)
    pi = function_frame(p_func, p_grasp, p_center)
    ff = FunctionFrame(timestamp=stamp, frame_id=frame_id, frame_index=index)
    for name, value in (("origin", pi.origin), ("v", pi.v), ("u", pi.u), ("n", pi.n)):
        getattr(ff, name).CopyFrom(convert.vec3(value))
    writer.write("/gt/function_frames", ff, t_ns)


def scene_message(
    *,
    kind: str,
    function: str,
    frame_id: str,
    objects: list[tuple[str, ObjectModel, np.ndarray]],
    layout_seed: int,
    T_frame_from_cam: np.ndarray,
    settings: dict,
) -> SimScene:
    """/gt/scene: the objects (the name or spec path they were built from, the model, the pose in
    ``frame_id`` at frame 0), the camera pose in ``frame_id`` and the settings."""
    msg = SimScene(
        timestamp=convert.stamp(0),
        frame_id=frame_id,
        function=function,
        layout_seed=layout_seed,
        kind=kind,
        settings_json=json.dumps(settings, sort_keys=True),
    )
    for spec, model, T in objects:
        msg.objects.append(
            SimObject(name=spec, shape_seed=model.shape_seed, role=model.role, pose=convert.pose(T))
        )
    msg.camera_pose.CopyFrom(convert.pose(T_frame_from_cam))
    return msg


def resolve_target(tool: str, target: str | None) -> str:
    """``target``, or the built tool's default target when None; InputError when it has none."""
    if target:
        return target
    model = assets.build(tool)
    if model.role != "tool":
        raise InputError(f"--tool {tool}: is a {model.role}, not a tool (see `mftool sim tools`)")
    default = model.default_target
    if not default:
        raise InputError(f"--tool {tool}: has no default target; pass --target (see `mftool sim tools`)")
    return default
