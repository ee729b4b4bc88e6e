"""A ground-truth extract log (`mftool eval gt-extract`): what a perfect stage 1 would write for a simulated
demo, from its /gt/ channels, in the shape of `mftool extract`'s log. An upper bound input for transfer, align
and plan (their errors without extract's), and a fixture to develop them against; simulated demos only.

Written, in the frames `mftool extract` uses (docs/channels.md), with the demo's camera channels, /task,
/masks and /hand/keypoints carried along:

- /extract/target_frame: the true target frame, /gt/target_pose's axes (z up from the table) with its origin
  at the centre of the target model's 3-D bounding box (what `mftool eval extract` scores extract's against).
  Its x is the model's: on the samples' cutting board and nail block that is the axis extract's PCA picks
  (within 0.5 degrees, up to sign); on round targets (bowl, tub, plate) no x is observable and extract's is
  arbitrary. extract's own rule applied to the true points moves the origin 2-3 mm (the hidden far side);
- /extract/tool_pose: the tool's true motion since frame 0, M_t = T_tgt_from_cam T_cam_from_tool^t
  (T_cam_from_tool^0)^-1 T_cam_from_tgt;
- /extract/keypoints, /extract/function_frames: /gt/keypoints and /gt/function_frames in the target frame
  (confidence 1, source "ground truth");
- /extract/function_plan: /gt/function_plan;
- /extract/points: the tool's and target's surfaces in view at frame 0, ray-cast from their models at their
  true poses with exact depth (no noise, no hand, no clutter).

- /extract/tool_masks: frame 0 only, the demo's own /masks tool mask (the simulator's, exact), which transfer
  reads with the frame-0 points.

Not written: /extract/track, the later tool masks, /extract/evidence and /extract/backend_answers, which are the
estimator's own state and have no ground truth.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.geometry.function_frame import NORMAL_UXV
from mftool.log import convert
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.function_plan_pb2 import FunctionPlan
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.sim_scene_pb2 import SimObject
from mftool.log.channels import CAMERA, TARGET
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import assets
from mftool.sim.render import render
from mftool.stages.extract.log import CARRIED

SOURCE = "ground truth"
KEYPOINTS = ("p_func", "p_grasp", "p_center")
FRAME_AXES = ("origin", "v", "u", "n")


@dataclass(frozen=True)
class GtExtractSummary:
    """What `mftool eval gt-extract` wrote: frames, the true keyframes, and the frame-0 points in view."""

    output: str
    frames: int
    steps: list[dict[str, int | float | str]]
    tool_points: int
    target_points: int


def true_target_frame(target: SimObject) -> np.ndarray:
    """T_cam_from_target (4, 4) of a demo's target (its /gt/scene object, posed in the camera frame): the
    model's axes, the origin at the centre of its render mesh's bounding box."""
    vertices = assets.render_mesh(assets.build(target.name, target.shape_seed)).vertices
    T = convert.from_pose(target.pose)
    T[:3, 3] = se3.apply(T, 0.5 * (vertices.min(axis=0) + vertices.max(axis=0)))
    return T


def scene_object(scene, role: str, path: object) -> SimObject:
    """The /gt/scene object of ``role`` (tool or target); InputError when the scene has none."""
    obj = next((o for o in scene.objects if o.role == role), None)
    if obj is None:
        raise InputError(f"{path}: /gt/scene names no {role}")
    return obj


def points_in_view(objects: list[SimObject], K: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    """Each object's visible surface points (P_i, 3) in the camera frame: its model ray-cast at its pose (in
    the camera frame) into a ``width`` x ``height`` camera with intrinsics ``K`` (3, 3), exact depth."""
    meshes = [
        (assets.render_mesh(assets.build(o.name, o.shape_seed)), convert.from_pose(o.pose)) for o in objects
    ]
    frame = render(meshes, K, np.eye(4), width, height)
    return [pinhole.depth_points(K, frame.depth_m, frame.instance == i)[0] for i in range(len(objects))]


def _keypoints(msg, T: np.ndarray) -> FunctionalKeypoints:
    out = FunctionalKeypoints(timestamp=msg.timestamp, frame_id=TARGET, frame_index=msg.frame_index)
    for k in KEYPOINTS:
        getattr(out, k).CopyFrom(convert.vec3(se3.apply(T, convert.from_vec3(getattr(msg, k)))))
        suffix = k.removeprefix("p_")
        setattr(out, f"confidence_{suffix}", 1.0)
        setattr(out, f"source_{suffix}", SOURCE)
    return out


def _function_frame(msg, T: np.ndarray) -> FunctionFrame:
    out = FunctionFrame(
        timestamp=msg.timestamp, frame_id=TARGET, frame_index=msg.frame_index, normal_source=NORMAL_UXV
    )
    out.origin.CopyFrom(convert.vec3(se3.apply(T, convert.from_vec3(msg.origin))))
    for k in FRAME_AXES[1:]:
        getattr(out, k).CopyFrom(convert.vec3(T[:3, :3] @ convert.from_vec3(getattr(msg, k))))
    return out


def write_gt_extract(demo_path: str | os.PathLike[str], out_path: str | os.PathLike[str]) -> GtExtractSummary:
    """Write the ground-truth extract log of the simulated demo at ``demo_path`` to ``out_path``."""
    demo_path, out_path = Path(demo_path), Path(out_path)
    if demo_path.resolve() == out_path.resolve():
        raise InputError(f"{out_path}: the output would overwrite the input; give another -o")
    with LogReader(demo_path) as r:
        topics = set(r.topics())
        if "/gt/scene" not in topics or "/gt/tool_pose" not in topics:
            raise InputError(f"{demo_path}: no /gt/ channels; gt-extract needs a simulated demo")
        scene = r.read("/gt/scene")[0].proto
        if scene.frame_id != CAMERA:
            raise InputError(
                f"{demo_path}: /gt/scene is in frame {scene.frame_id!r}; expected a demo (camera)"
            )
        tool, target = scene_object(scene, "tool", demo_path), scene_object(scene, "target", demo_path)
        tool_poses = r.read("/gt/tool_pose")
        keypoints = r.read("/gt/keypoints")
        frames = r.read("/gt/function_frames")
        gt_plan = r.read("/gt/function_plan")[0].proto
        calib = r.read("/camera/calibration")[0].proto
        T_cam_from_tgt = true_target_frame(target)
        T_tgt_from_cam = se3.inverse(T_cam_from_tgt)
        tool_cam, target_cam = points_in_view(
            [tool, target], convert.intrinsics(calib), calib.width, calib.height
        )

        T_tool = np.stack([convert.from_pose(m.proto.pose) for m in tool_poses])
        M = T_tgt_from_cam @ T_tool @ se3.inverse(T_tool[0]) @ T_cam_from_tgt
        t0 = tool_poses[0].log_time_ns
        plan = FunctionPlan(timestamp=convert.stamp(t0), source=f"{SOURCE}: /gt/function_plan")
        plan.steps.extend(gt_plan.steps)
        prov = Provenance(stage="eval gt-extract", inputs={demo_path.name: file_sha256(demo_path)})
        with LogWriter(out_path, provenance=prov) as w:
            carried = [t for t in (*CARRIED, "/hand/keypoints") if t in topics]
            for raw in r.iter_raw(carried):
                w.copy(raw)
            w.write("/extract/target_frame", convert.frame_transform(T_cam_from_tgt, CAMERA, TARGET, t0), t0)
            cloud = [se3.apply(T_tgt_from_cam, p) for p in (tool_cam, target_cam)]
            w.write("/extract/points", convert.role_cloud(cloud, TARGET, t0), t0)
            w.write("/extract/function_plan", plan, t0)
            # The demo's frame-0 tool mask (the simulator's, exact) stands in for extract's first tool mask.
            for m in r.read("/masks") if "/masks" in topics else []:
                if m.proto.role == "tool" and m.proto.frame_index == 0:
                    w.write("/extract/tool_masks", m.proto, m.log_time_ns)
            for i, (pose, kp, ff) in enumerate(zip(tool_poses, keypoints, frames, strict=True)):
                t = pose.log_time_ns
                stamp = convert.stamp(t)
                msg = PoseInFrame(timestamp=stamp, frame_id=TARGET, pose=convert.fox_pose(M[i]))
                w.write("/extract/tool_pose", msg, t)
                w.write("/extract/keypoints", _keypoints(kp.proto, T_tgt_from_cam), t)
                w.write("/extract/function_frames", _function_frame(ff.proto, T_tgt_from_cam), t)
    return GtExtractSummary(
        output=str(out_path),
        frames=len(tool_poses),
        steps=[
            {"function": s.function, "t_0": s.t_0, "t_g": s.t_g, "t_f": s.t_f, "t_end": s.t_end}
            for s in gt_plan.steps
        ],
        tool_points=len(tool_cam),
        target_points=len(target_cam),
    )
