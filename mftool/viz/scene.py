"""Drawers for the stages' channels: keypoints, function frames, poses, trajectories, grasp and reports."""

from __future__ import annotations

import numpy as np
import rerun as rr

from mftool.log import convert
from mftool.log.reader import Message
from mftool.viz.frames import Scene
from mftool.viz.palette import KEYPOINT_COLORS, KEYPOINT_LABELS, REJECTED_COLOR, VALID_COLOR

TARGET = "world/target"


def target_frame(scene: Scene, msg: Message) -> None:
    """FrameTransform camera -> target: places world/target (composed with the camera's pose in the world)."""
    T_camera_from_target = convert.from_frame_transform(msg.proto)
    scene.log_pose(TARGET, scene.T_world_from_camera @ T_camera_from_target)


def keypoints(scene: Scene, msg: Message) -> None:
    """FunctionalKeypoints -> labelled points p_func, p_grasp, p_center, and the function axis p_center -> p_func."""
    pb = msg.proto
    entity = scene.entity(msg.topic, pb.frame_id)
    K = np.stack([convert.from_vec3(p) for p in (pb.p_func, pb.p_grasp, pb.p_center)])
    scene.rec.log(entity, rr.Points3D(K, labels=list(KEYPOINT_LABELS), colors=KEYPOINT_COLORS))
    scene.rec.log(f"{entity}/axis", rr.Arrows3D(origins=[K[2]], vectors=[K[0] - K[2]], labels=["v"]))


def function_frame(scene: Scene, msg: Message) -> None:
    """FunctionFrame -> arrows v, u, n at its origin."""
    pb = msg.proto
    scene.log_function_frames(scene.entity(msg.topic, pb.frame_id), [pb])


def function_keyframe(scene: Scene, msg: Message) -> None:
    """FunctionKeyframe -> Pi_func and Pi_init as arrows, each at its own child entity."""
    pb = msg.proto
    for name in ("pi_func", "pi_init"):
        if pb.HasField(name):
            frame = getattr(pb, name)
            frame_id = frame.frame_id or pb.frame_id
            scene.log_function_frames(scene.entity(msg.topic, frame_id, name), [frame])


def candidate(scene: Scene, msg: Message) -> None:
    """AlignmentCandidate -> its frame as arrows at .../candidates/<index>, green when valid, red when not."""
    pb = msg.proto
    color = VALID_COLOR if pb.valid else REJECTED_COLOR
    entity = scene.entity(msg.topic, pb.frame.frame_id, str(pb.index))
    scene.log_function_frames(entity, [pb.frame], colors=color[None])


def pose(scene: Scene, msg: Message) -> None:
    """PoseInFrame -> a transform with axes."""
    pb = msg.proto
    scene.log_pose(scene.entity(msg.topic, pb.frame_id), convert.from_pose(pb.pose))


def trajectory(scene: Scene, msg: Message) -> None:
    """SE3Trajectory -> the positions as a line strip, and axes at the keyframes (child entity keyframes)."""
    pb = msg.proto
    entity = scene.entity(msg.topic, pb.frame_id)
    if not pb.points:
        return
    T = np.stack([convert.from_pose(p.pose) for p in pb.points])
    scene.rec.log(entity, rr.LineStrips3D([T[:, :3, 3]]))
    keyframes = [k for k in pb.keyframes if k < len(T)]
    if keyframes:
        scene.log_pose_axes(f"{entity}/keyframes", T[keyframes])


def grasp(scene: Scene, msg: Message) -> None:
    """GraspPose -> the end-effector pose at the grasp, as axes."""
    pb = msg.proto
    scene.log_pose(scene.entity(msg.topic, pb.frame_id), convert.from_pose(pb.ee_pose))


def success(scene: Scene, msg: Message) -> None:
    """SuccessReport -> a Markdown rr.TextDocument at sim/success."""
    pb = msg.proto
    lines = [
        f"# {'Success' if pb.success else 'Failure'}: {pb.function} with {pb.tool} on {pb.target}",
        "",
        pb.reason,
        "",
        *(f"- {m.name}: {m.value:g} {m.unit}".rstrip() for m in pb.metrics),
    ]
    if pb.checker:
        lines += ["", f"checked by {pb.checker}"]
    scene.rec.log(msg.topic.strip("/"), rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN))


def task(scene: Scene, msg: Message) -> None:
    """Task -> a Markdown rr.TextDocument at task."""
    pb = msg.proto
    lines = [f"# {pb.text}", "", f"- tool: {pb.tool}", f"- target: {pb.target}"]
    lines += [f"- functions: {', '.join(pb.functions)}"] if pb.functions else []
    scene.rec.log(msg.topic.strip("/"), rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN))
