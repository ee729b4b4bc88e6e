"""The channel registry: every topic mftool reads or writes, with its message type, frame, units and writer.

This table is the public contract (docs/channels.md is generated from it by ``mftool channels --markdown``).
Add topics freely; never rename one.
"""

from __future__ import annotations

from dataclasses import dataclass

from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.message import Message as ProtoMessage

from mftool.errors import LogError
from mftool.log._generated.alignment_pb2 import AlignmentCandidate, FunctionKeyframe
from mftool.log._generated.extract_pb2 import BackendAnswer, FunctionEvidence, ToolTrackState
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.function_plan_pb2 import FunctionPlan
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log._generated.success_pb2 import SuccessReport
from mftool.log._generated.task_pb2 import Task
from mftool.log._generated.trajectory_pb2 import SE3Trajectory

#: Frame ids used across channels.
CAMERA = "camera"
TARGET = "target"
BASE = "base"
WORLD = "world"
#: What writes the extract channels a later stage reads: the stage, or ground truth for an upper bound.
EXTRACTORS = "extract, eval gt-extract"


@dataclass(frozen=True)
class Channel:
    """One topic of the contract.

    ``types`` lists the accepted protobuf classes, the preferred one first. ``writer`` names the stage or
    command that writes the topic; ``/gt/...`` topics are written only by the simulator and read only by
    ``mftool.sim`` and ``mftool.eval``.
    """

    topic: str
    types: tuple[type[ProtoMessage], ...]
    frame_id: str
    units: str
    writer: str
    description: str

    @property
    def schema_names(self) -> tuple[str, ...]:
        return tuple(t.DESCRIPTOR.full_name for t in self.types)

    @property
    def is_ground_truth(self) -> bool:
        return self.topic.startswith("/gt/")


_C = Channel
CHANNELS: tuple[Channel, ...] = (
    _C("/camera/color", (CompressedImage, RawImage), CAMERA, "8-bit RGB", "import, sim", "colour frames"),
    _C(
        "/camera/depth",
        (RawImage,),
        CAMERA,
        "16UC1 mm or 32FC1 m, 0 = invalid",
        "import, sim",
        "depth frames, registered to colour",
    ),
    _C(
        "/camera/calibration",
        (CameraCalibration,),
        CAMERA,
        "pixels",
        "import, sim",
        "intrinsics K and the lens distortion (distortion_model, D; docs/import.md)",
    ),
    _C(
        "/camera/extrinsics",
        (FrameTransform,),
        BASE,
        "m",
        "import, sim",
        "camera pose in the robot base frame (parent base, child camera; robot scenes only)",
    ),
    _C("/task", (Task,), "", "", "import, sim", "the task text and the tool, target and functions it names"),
    _C("/masks", (ObjectMask,), CAMERA, "0/1 per pixel", "import, sim", "object masks by role: tool, target"),
    _C("/hand/keypoints", (HandKeypoints,), CAMERA, "m and pixels", "import, sim, extract", "21 hand joints"),
    _C(
        "/extract/target_frame",
        (FrameTransform,),
        CAMERA,
        "m",
        EXTRACTORS,
        "target object frame in the camera frame (parent camera, child target)",
    ),
    _C(
        "/extract/tool_pose",
        (PoseInFrame,),
        TARGET,
        "m",
        EXTRACTORS,
        "per frame: tool pose at frame t relative to frame 0, in the target frame",
    ),
    _C("/extract/function_plan", (FunctionPlan,), "", "frame index", EXTRACTORS, "keyframes t_0 < t_g < t_f"),
    _C("/extract/keypoints", (FunctionalKeypoints,), TARGET, "m", EXTRACTORS, "K_H^t per frame"),
    _C("/extract/function_frames", (FunctionFrame,), TARGET, "m", EXTRACTORS, "Pi_H^t per frame"),
    _C("/extract/points", (PointCloud,), TARGET, "m", EXTRACTORS, "tool and target point clouds at frame 0"),
    _C(
        "/extract/track",
        (ToolTrackState,),
        "",
        "m",
        "extract",
        "per frame: the tool tracker's status (tracked or bridged), inliers and fit residual",
    ),
    _C(
        "/extract/tool_masks",
        (ObjectMask,),
        CAMERA,
        "0/1 per pixel",
        "extract",
        "per frame: the tool's segmentation through the video",
    ),
    _C(
        "/extract/evidence",
        (FunctionEvidence,),
        "",
        "m, m/s, degrees",
        "extract",
        "per frame: hand-tool distance, tool speed, tool-target distance and tilt the keyframes come from",
    ),
    _C(
        "/extract/backend_answers",
        (BackendAnswer,),
        "",
        "-",
        "extract",
        "answers of configured learned backends (VLM, hand model), recorded for deterministic replay",
    ),
    _C(
        "/transfer/target_frame",
        (FrameTransform,),
        CAMERA,
        "m",
        "transfer",
        "the robot scene's target object frame in its camera frame (parent camera, child target)",
    ),
    _C(
        "/transfer/points",
        (PointCloud,),
        TARGET,
        "m",
        "transfer",
        "the scene's test tool and target point clouds (fields x, y, z, role: 0 tool, 1 target)",
    ),
    _C(
        "/transfer/keypoints",
        (FunctionalKeypoints,),
        TARGET,
        "m",
        "transfer",
        "K_R^0 = q_func, q_grasp, q_center on the test tool (frame_index 0), with confidence and source",
    ),
    _C(
        "/transfer/tool_mask",
        (ObjectMask,),
        CAMERA,
        "0/1 per pixel",
        "transfer",
        "the scene's tool mask with the thin parts the detector's lost (frame_index 0; source: pixels added)",
    ),
    _C(
        "/transfer/backend_answers",
        (BackendAnswer,),
        "",
        "-",
        "transfer",
        "answers of configured learned backends (VLM region, dense correspondence), for deterministic replay",
    ),
    _C("/align/function_keyframe", (FunctionKeyframe,), TARGET, "m", "align", "Pi_func and Pi_init"),
    _C("/align/candidates", (AlignmentCandidate,), TARGET, "m", "align", "candidates tried, with verdicts"),
    _C(
        "/align/backend_answers",
        (BackendAnswer,),
        "",
        "-",
        "align",
        "answers of a configured keyframe evaluator (a VLM), recorded for deterministic replay",
    ),
    _C("/plan/tool_trajectory", (SE3Trajectory,), TARGET, "m, s", "plan", "Pi_R^t"),
    _C(
        "/plan/grasp",
        (GraspPose,),
        BASE,
        "m",
        "plan",
        "the grasp as libfranka runs it: ee_pose (the first pose of a_t), the pre-grasp opening"
        " pregrasp_width_m (Gripper::move), then Gripper::grasp(width_m, epsilon_inner_m, epsilon_outer_m):"
        " held when the fingers stop within (width_m - epsilon_inner_m, width_m + epsilon_outer_m)",
    ),
    _C("/plan/ee_trajectory", (SE3Trajectory,), BASE, "m, s", "plan", "a_t, end-effector poses"),
    _C(
        "/plan/grasp_candidates",
        (GraspPose,),
        BASE,
        "m",
        "plan",
        "every grasp sampled around q_grasp, best first (score -inf: rejected)",
    ),
    _C("/sim/success", (SuccessReport,), "", "see metrics", "sim", "physics success report"),
    _C("/gt/tool_pose", (PoseInFrame,), "camera or base", "m", "sim", "ground truth: tool pose per frame"),
    _C(
        "/gt/target_pose", (PoseInFrame,), "camera or base", "m", "sim", "ground truth: target pose per frame"
    ),
    _C("/gt/keypoints", (FunctionalKeypoints,), "camera or base", "m", "sim", "ground truth: K per frame"),
    _C("/gt/function_plan", (FunctionPlan,), "", "frame index", "sim", "ground truth: keyframes"),
    _C(
        "/gt/function_frames", (FunctionFrame,), "camera or base", "m", "sim", "ground truth: function frames"
    ),
    _C("/gt/scene", (SimScene,), "", "m", "sim", "ground truth: objects, shape seeds, layout, settings"),
)

_BY_TOPIC = {c.topic: c for c in CHANNELS}

#: Every protobuf class the registry knows, by schema name (used to decode with the real classes).
KNOWN_TYPES: dict[str, type[ProtoMessage]] = {t.DESCRIPTOR.full_name: t for c in CHANNELS for t in c.types}


def channel_for(topic: str) -> Channel:
    """Return the registry entry for ``topic``; a miss lists the known topics."""
    try:
        return _BY_TOPIC[topic]
    except KeyError:
        known = ", ".join(sorted(_BY_TOPIC))
        raise LogError("registry", f"unknown topic {topic!r}; known topics: {known}") from None


def markdown_table() -> str:
    """The registry as the Markdown table in docs/channels.md."""
    lines = [
        "| topic | message type | frame id | units | written by | content |",
        "|---|---|---|---|---|---|",
    ]
    for c in CHANNELS:
        types = " or ".join(f"`{n}`" for n in c.schema_names)
        lines.append(
            f"| `{c.topic}` | {types} | {c.frame_id or '-'} | {c.units or '-'} | {c.writer} | {c.description} |"
        )
    return "\n".join(lines) + "\n"
