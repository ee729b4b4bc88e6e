"""A tiny log with every kind of message mftool draws (and one kind it skips), for the viewer tests."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log._generated.alignment_pb2 import AlignmentCandidate, FunctionKeyframe
from mftool.log._generated.extract_pb2 import BackendAnswer, FunctionEvidence, ToolTrackState
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.function_plan_pb2 import FunctionPlan, FunctionStep
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.success_pb2 import Metric, SuccessReport
from mftool.log._generated.task_pb2 import Task
from mftool.log._generated.trajectory_pb2 import SE3Trajectory, TrajectoryPoint
from mftool.log.writer import LogWriter

W, H, N = 32, 24, 3
DT_NS = 100_000_000
K = np.array([[30.0, 0, 16], [0, 30.0, 12], [0, 0, 1]])


def random_pose(rng: np.random.Generator) -> np.ndarray:
    return se3.make(so3.exp(rng.normal(size=3)), rng.normal(size=3))


def function_frame_msg(i: int, frame_id: str = "target") -> FunctionFrame:
    return FunctionFrame(
        timestamp=convert.stamp(i * DT_NS),
        frame_id=frame_id,
        frame_index=i,
        origin=convert.vec3([0.1 * i, 0, 0]),
        v=convert.vec3([1, 0, 0]),
        u=convert.vec3([0, 1, 0]),
        n=convert.vec3([0, 0, 1]),
    )


def keypoints_msg(i: int, frame_id: str) -> FunctionalKeypoints:
    return FunctionalKeypoints(
        frame_id=frame_id,
        frame_index=i,
        p_func=convert.vec3([0.1, 0, 0]),
        p_grasp=convert.vec3([0, 0.1, 0]),
        p_center=convert.vec3([0, 0, 0]),
    )


def trajectory_msg(rng: np.random.Generator, frame_id: str, body: str) -> SE3Trajectory:
    points = [
        TrajectoryPoint(t_s=0.1 * k, pose=convert.pose(random_pose(rng)), frame_index=k) for k in range(5)
    ]
    return SE3Trajectory(frame_id=frame_id, body=body, points=points, keyframes=[0, 2, 4])


def write_full_log(path: Path) -> dict[str, int]:
    """A log with every kind mftool view draws (and one it skips); returns messages per topic."""
    rng = np.random.default_rng(0)
    counts: dict[str, int] = defaultdict(int)
    with LogWriter(path) as w:

        def put(topic: str, msg: object, t_ns: int) -> None:
            w.write(topic, msg, t_ns)
            counts[topic] += 1

        put("/camera/calibration", convert.calibration(K, W, H, 0), 0)
        put("/camera/extrinsics", convert.frame_transform(random_pose(rng), "base", "camera", 0), 0)
        put("/task", Task(text="pour water", tool="mug", target="bowl", functions=["pour"]), 0)
        put("/extract/target_frame", convert.frame_transform(random_pose(rng), "camera", "target", 0), 0)
        put("/extract/function_plan", FunctionPlan(steps=[FunctionStep(function="pour", t_g=1, t_f=2)]), 0)
        put("/extract/backend_answers", BackendAnswer(step="function_point", backend="vlm"), 0)
        cloud = np.array([[0, 0, 0, 0], [0.1, 0, 0, 1]], "<f4")
        fields = [
            PackedElementField(name=k, offset=4 * i, type=PackedElementField.FLOAT32)
            for i, k in enumerate("xyzr")
        ]
        put(
            "/extract/points",
            PointCloud(frame_id="target", point_stride=16, fields=fields, data=cloud.tobytes()),
            0,
        )
        for i in range(N):
            t = i * DT_NS
            rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
            color = convert.compressed_image(rgb, "jpeg", t) if i else convert.raw_image(rgb, "rgb8", t)
            put("/camera/color", color, t)
            depth = rng.integers(0, 2000, (H, W)).astype(np.uint16)
            put("/camera/depth", convert.raw_image(depth, "16UC1", t), t)
            for role in ("tool", "target"):
                mask = (rng.random((H, W)) > 0.5).astype(np.uint8)
                put(
                    "/masks",
                    ObjectMask(
                        frame_id="camera", frame_index=i, role=role, width=W, height=H, mask=mask.tobytes()
                    ),
                    t,
                )
            hand = HandKeypoints(frame_id="camera", frame_index=i, handedness="right")
            hand.joints.extend(convert.vec3(p) for p in rng.normal(size=(21, 3)))
            hand.pixels.extend(rng.uniform(0, W, 42).tolist())
            put("/hand/keypoints", hand, t)
            put("/extract/keypoints", keypoints_msg(i, "target"), t)
            hand_tool = float("nan") if i == 0 else 0.01 * i
            put(
                "/extract/evidence",
                FunctionEvidence(frame_index=i, hand_tool_m=hand_tool, tilt_deg=5.0 * i),
                t,
            )
            status = "bridged" if i == 1 else "tracked"
            put("/extract/track", ToolTrackState(frame_index=i, status=status, rmse_m=0.002, fitness=0.9), t)
            tool = ObjectMask(
                frame_id="camera", frame_index=i, role="tool", width=W, height=H, mask=bytes(W * H)
            )
            put("/extract/tool_masks", tool, t)
            put("/extract/function_frames", function_frame_msg(i), t)
            put(
                "/extract/tool_pose",
                PoseInFrame(frame_id="target", pose=convert.fox_pose(random_pose(rng))),
                t,
            )
            put("/gt/keypoints", keypoints_msg(i, "camera"), t)
            put("/gt/tool_pose", PoseInFrame(frame_id="base", pose=convert.fox_pose(random_pose(rng))), t)
        t_end = N * DT_NS
        put("/transfer/keypoints", keypoints_msg(0, "target"), t_end)
        for index, valid in enumerate((False, True)):
            candidate = AlignmentCandidate(
                index=index, primitive="axis", frame=function_frame_msg(0), valid=valid
            )
            put("/align/candidates", candidate, t_end)
        keyframe = FunctionKeyframe(
            frame_id="target",
            pi_func=function_frame_msg(2),
            pi_init=function_frame_msg(0),
            accepted_candidate=1,
        )
        put("/align/function_keyframe", keyframe, t_end)
        put("/plan/tool_trajectory", trajectory_msg(rng, "target", "tool_function_frame"), t_end)
        put("/plan/ee_trajectory", trajectory_msg(rng, "base", "end_effector"), t_end)
        put(
            "/plan/grasp",
            GraspPose(frame_id="base", ee_pose=convert.pose(random_pose(rng)), width_m=0.04),
            t_end,
        )
        report = SuccessReport(
            function="pour", tool="mug", target="bowl", success=True, reason="water in bowl"
        )
        report.metrics.append(Metric(name="poured", value=0.9, unit="fraction"))
        put("/sim/success", report, t_end + DT_NS)
    return dict(counts)
