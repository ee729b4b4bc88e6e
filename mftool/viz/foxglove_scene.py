"""mftool's own messages as what Foxglove's 3D panel draws: ``foxglove.SceneUpdate`` entities,
``foxglove.FrameTransforms`` and ``foxglove.PosesInFrame``, the picture ``mftool view`` gives in rerun.

:func:`derive` turns one message into its drawings, each ``(topic, message)`` under ``/foxglove`` + the source
topic: the SceneUpdate on ``/foxglove<topic>``, frames on ``/foxglove<topic>/transforms`` and poses on
``/foxglove<topic>/poses``. Every entity lives in its message's frame (``camera``, ``target``, ``base``; the
registry's frame when the message leaves it empty), is stamped with the message's log time, keeps its id from
message to message (so each new one replaces the last) and is frame-locked. Sizes are metres; colours come from
:mod:`mftool.viz.palette`, as in rerun.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import Message as ProtoMessage

from mftool import robot
from mftool.errors import LogError
from mftool.geometry import se3
from mftool.log import convert
from mftool.log._generated.alignment_pb2 import AlignmentCandidate, FunctionKeyframe
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log._generated.trajectory_pb2 import SE3Trajectory
from mftool.log.channels import BASE, CAMERA, TARGET, WORLD, channel_for
from mftool.log.reader import Message
from mftool.viz.foxglove_primitives import at, axes, cube, line, sphere, text
from mftool.viz.palette import (
    AXIS_COLORS,
    FRAME_LABELS,
    HAND_CHAINS,
    HAND_JOINTS,
    KEYPOINT_COLORS,
    KEYPOINT_LABELS,
    REJECTED_COLOR,
    VALID_COLOR,
)

#: Every derived topic starts with this.
PREFIX = "/foxglove"
#: Sphere diameters (m): hand joints and functional keypoints.
JOINT_SIZE_M = 0.008
KEYPOINT_SIZE_M = 0.012
#: Colours (8-bit RGB) of what the palette does not name: the hand, paths, the gripper and the function plane.
HAND_COLOR = np.array([255, 190, 150], dtype=np.uint8)
PATH_COLOR = np.array([250, 200, 40], dtype=np.uint8)
GRIPPER_COLOR = np.array([170, 170, 180], dtype=np.uint8)
PLANE_COLOR = np.array([150, 150, 230], dtype=np.uint8)
PLANE_ALPHA = 0.3
#: The function plane is drawn as a square this thin (m).
PLANE_THICKNESS_M = 0.0005
#: A function frame's v and n must be unit and orthogonal to this tolerance to be drawn as a frame.
ORTHONORMAL_TOL = 1e-6
#: The Franka Hand in its end-effector frame (mftool.robot): the finger tips, and the back of the bar joining
#: the fingers, along the approach z (m).
TIP_Z_M = robot.PAD_LENGTH_M / 2
BAR_BACK_Z_M = TIP_Z_M - robot.FINGER_LENGTH_M - robot.FINGER_THICKNESS_M

Drawing = tuple[str, ProtoMessage]


def derive(msg: Message, axis_length_m: float) -> list[Drawing]:
    """The drawings of ``msg`` (``[]`` for a kind Foxglove draws itself or that has no 3-D content); drawn
    axes are ``axis_length_m`` long."""
    draw = DRAWERS.get(msg.schema_name)
    if draw is None:
        return []
    return [(f"{PREFIX}{msg.topic}{suffix}", out) for suffix, out in draw(msg, axis_length_m)]


def frame_of(topic: str, frame_id: str) -> str:
    """``frame_id``, or the registry's frame for ``topic`` when the message leaves it empty."""
    if frame_id:
        return frame_id
    try:
        registered = channel_for(topic).frame_id
    except LogError:  # a topic outside the registry keeps its empty frame
        return ""
    return registered if registered in (CAMERA, TARGET, BASE, WORLD) else ""


# --- entities ------------------------------------------------------------------------------------------------


def entity(msg: Message, frame_id: str, *parts: str, **primitives: Sequence[ProtoMessage]) -> SceneEntity:
    """One entity of ``msg``: id the topic (without its slash) and ``parts``, stamped with its log time."""
    return SceneEntity(
        timestamp=convert.stamp(msg.log_time_ns),
        frame_id=frame_of(msg.topic, frame_id),
        id="/".join((msg.topic.strip("/"), *parts)),
        frame_locked=True,
        **primitives,
    )


def scene(*entities: SceneEntity) -> Drawing:
    return "", SceneUpdate(entities=list(entities))


# --- drawers: one per kind of message ------------------------------------------------------------------------


def hand(msg: Message, axis_length_m: float) -> list[Drawing]:
    """HandKeypoints -> a ball and its name per joint, and the skeleton's five chains from the wrist."""
    pb = msg.proto
    joints = np.array([convert.from_vec3(j) for j in pb.joints]).reshape(-1, 3)
    chains = (
        [line(joints[list(c)], HAND_COLOR) for c in HAND_CHAINS] if len(joints) == len(HAND_JOINTS) else []
    )
    return [
        scene(
            entity(
                msg,
                pb.frame_id,
                spheres=[sphere(p, JOINT_SIZE_M, HAND_COLOR) for p in joints],
                texts=[text(p, name, HAND_COLOR) for p, name in zip(joints, HAND_JOINTS, strict=False)],
                lines=chains,
            )
        )
    ]


def keypoints(msg: Message, axis_length_m: float) -> list[Drawing]:
    """FunctionalKeypoints -> balls p_func, p_grasp, p_center with their names, and the function axis
    p_center -> p_func as an arrow labelled v."""
    pb = msg.proto
    K = np.stack([convert.from_vec3(p) for p in (pb.p_func, pb.p_grasp, pb.p_center)])
    v = (K[0] - K[2])[None]
    arrows, texts = axes(K[2:], v, AXIS_COLORS[:1], ["v"])
    return [
        scene(
            entity(
                msg,
                pb.frame_id,
                spheres=[sphere(p, KEYPOINT_SIZE_M, c) for p, c in zip(K, KEYPOINT_COLORS, strict=True)],
                texts=[text(p, s, c) for p, s, c in zip(K, KEYPOINT_LABELS, KEYPOINT_COLORS, strict=True)]
                + texts,
                arrows=arrows,
            )
        )
    ]


def frame_pose(pb: FunctionFrame) -> np.ndarray:
    """The pose (4, 4) of a function frame, axes [v, n x v, n]; ValueError when v and n are not unit and
    orthogonal (such a frame has no pose to draw)."""
    frame = convert.from_function_frame(pb)
    gram = np.array([[frame.v @ frame.v, frame.v @ frame.n], [frame.n @ frame.v, frame.n @ frame.n]])
    if not np.allclose(gram, np.eye(2), atol=ORTHONORMAL_TOL):
        raise ValueError(f"function frame {pb.frame_index}: v and n are not unit and orthogonal")
    return frame.T


def _frame_primitives(
    pb: FunctionFrame, axis_length_m: float, rgb: np.ndarray | None = None
) -> dict[str, list[ProtoMessage]]:
    """A function frame's arrows v, u, n (each ``rgb``, or the axis colours), their names, and the function
    plane P (spanned by v and u, normal n) as a translucent square of side 2 * axis_length_m."""
    origin = convert.from_vec3(pb.origin)
    vectors = np.stack([convert.from_vec3(a) for a in (pb.v, pb.u, pb.n)]) * axis_length_m
    colors = AXIS_COLORS if rgb is None else np.repeat(rgb[None], 3, axis=0)
    arrows, texts = axes(np.repeat(origin[None], 3, axis=0), vectors, colors, FRAME_LABELS)
    side = 2.0 * axis_length_m
    plane = cube(frame_pose(pb), (side, side, PLANE_THICKNESS_M), PLANE_COLOR, PLANE_ALPHA)
    return {"arrows": arrows, "texts": texts, "cubes": [plane]}


def _transforms(msg: Message, frames: Sequence[tuple[FunctionFrame, str, str]]) -> Drawing:
    """FrameTransforms: each function frame (message, parent frame, child frame) as a frame of its own."""
    return "/transforms", FrameTransforms(
        transforms=[
            convert.frame_transform(frame_pose(f), frame_of(msg.topic, parent), child, msg.log_time_ns)
            for f, parent, child in frames
        ]
    )


def function_frame(msg: Message, axis_length_m: float) -> list[Drawing]:
    """FunctionFrame -> arrows v, u, n and the function plane; the frame itself as the frame ``<topic>``
    (axes [v, n x v, n]) under the message's frame."""
    pb = msg.proto
    child = msg.topic.strip("/")
    return [
        scene(entity(msg, pb.frame_id, **_frame_primitives(pb, axis_length_m))),
        _transforms(msg, [(pb, pb.frame_id, child)]),
    ]


def function_keyframe(msg: Message, axis_length_m: float) -> list[Drawing]:
    """FunctionKeyframe -> Pi_func and Pi_init, each drawn as a function frame (entities ``<topic>/pi_func``,
    ``<topic>/pi_init``) and published as the frames of those names."""
    pb = msg.proto
    frames = [(getattr(pb, name), name) for name in ("pi_func", "pi_init") if pb.HasField(name)]
    if not frames:
        return []
    entities = [
        entity(msg, f.frame_id or pb.frame_id, name, **_frame_primitives(f, axis_length_m))
        for f, name in frames
    ]
    child = msg.topic.strip("/")
    return [
        scene(*entities),
        _transforms(msg, [(f, f.frame_id or pb.frame_id, f"{child}/{name}") for f, name in frames]),
    ]


def candidate(msg: Message, axis_length_m: float) -> list[Drawing]:
    """AlignmentCandidate -> its frame at entity ``<topic>/<index>``, green when valid, red when not, named by
    its index and primitive."""
    pb = msg.proto
    rgb = VALID_COLOR if pb.valid else REJECTED_COLOR
    primitives = _frame_primitives(pb.frame, axis_length_m, rgb)
    primitives["texts"].append(text(convert.from_vec3(pb.frame.origin), f"{pb.index} {pb.primitive}", rgb))
    return [scene(entity(msg, pb.frame.frame_id, str(pb.index), **primitives))]


def trajectory(msg: Message, axis_length_m: float) -> list[Drawing]:
    """SE3Trajectory -> its positions as a line strip and x, y, z axes at the keyframes; every pose as
    PosesInFrame on ``<topic>/poses``."""
    pb = msg.proto
    if not pb.points:
        return []
    T = np.stack([convert.from_pose(p.pose) for p in pb.points])
    keyframes = [k for k in pb.keyframes if k < len(T)]
    origins = np.repeat(T[keyframes, :3, 3], 3, axis=0)
    vectors = np.swapaxes(T[keyframes, :3, :3], 1, 2).reshape(-1, 3) * axis_length_m
    arrows, _ = axes(origins, vectors, np.tile(AXIS_COLORS, (len(keyframes), 1)))
    frame_id = frame_of(msg.topic, pb.frame_id)
    poses = PosesInFrame(
        timestamp=convert.stamp(msg.log_time_ns), frame_id=frame_id, poses=[convert.fox_pose(t) for t in T]
    )
    return [
        scene(entity(msg, pb.frame_id, lines=[line(T[:, :3, 3], PATH_COLOR)], arrows=arrows)),
        ("/poses", poses),
    ]


def gripper_boxes(width_m: float) -> list[tuple[np.ndarray, tuple[float, float, float]]]:
    """The Franka Hand in its end-effector frame (mftool.robot's geometry: +z the approach, +y the closing
    direction) opened to ``width_m``: the two fingers and the bar joining them, each as (pose (4, 4), extents
    (3,) m)."""
    z_finger = TIP_Z_M - robot.FINGER_LENGTH_M / 2
    y_finger = width_m / 2 + robot.FINGER_THICKNESS_M / 2
    finger = (robot.FINGER_WIDTH_M, robot.FINGER_THICKNESS_M, robot.FINGER_LENGTH_M)
    bar_y = robot.HAND_OPENING_M[1] + 2 * robot.FINGER_THICKNESS_M
    bar = (robot.FINGER_WIDTH_M, bar_y, robot.FINGER_THICKNESS_M)
    z_bar = BAR_BACK_Z_M + robot.FINGER_THICKNESS_M / 2
    return [
        (at([0.0, y_finger, z_finger]), finger),
        (at([0.0, -y_finger, z_finger]), finger),
        (at([0.0, 0.0, z_bar]), bar),
    ]


def grasp(msg: Message, axis_length_m: float) -> list[Drawing]:
    """GraspPose -> the gripper at the end-effector pose, opened to the grasp's width: fingers and bar as
    cubes, the wrist as a line back along the approach, and the pose's x, y, z axes."""
    pb = msg.proto
    T = convert.from_pose(pb.ee_pose)
    cubes = [cube(T @ box, size, GRIPPER_COLOR) for box, size in gripper_boxes(pb.width_m)]
    wrist = se3.apply(
        T, np.array([[0.0, 0.0, BAR_BACK_Z_M], [0.0, 0.0, BAR_BACK_Z_M - robot.FINGER_LENGTH_M]])
    )
    arrows, _ = axes(np.repeat(T[None, :3, 3], 3, axis=0), T[:3, :3].T * axis_length_m, AXIS_COLORS)
    return [scene(entity(msg, pb.frame_id, cubes=cubes, lines=[line(wrist, GRIPPER_COLOR)], arrows=arrows))]


Drawer = Callable[[Message, float], list[Drawing]]

#: Schema name -> drawer. Kinds Foxglove draws itself (images, calibration, FrameTransform, PoseInFrame,
#: PointCloud) and kinds without 3-D content (plots, reports) have none.
DRAWERS: dict[str, Drawer] = {
    HandKeypoints.DESCRIPTOR.full_name: hand,
    FunctionalKeypoints.DESCRIPTOR.full_name: keypoints,
    FunctionFrame.DESCRIPTOR.full_name: function_frame,
    FunctionKeyframe.DESCRIPTOR.full_name: function_keyframe,
    AlignmentCandidate.DESCRIPTOR.full_name: candidate,
    SE3Trajectory.DESCRIPTOR.full_name: trajectory,
    GraspPose.DESCRIPTOR.full_name: grasp,
}
