"""The plan stage's channel adapter: an align log in (``mftool align``'s output, which carries the transfer and
extract channels), a plan log out, in the form ``mftool sim check`` reads (docs/channels.md).

Reads /align/function_keyframe, /extract/function_frames, /extract/function_plan, /transfer/keypoints,
/transfer/points, /transfer/target_frame and /camera/extrinsics, and where the log has them the tool's mask
(/transfer/tool_mask, transfer's refined one, else /masks),
/camera/calibration and the first /camera/depth (they measure the held section); never /gt/. Writes every
input channel unchanged, /plan/tool_trajectory, /plan/grasp, /plan/ee_trajectory and /plan/grasp_candidates.
Atomic: a failure leaves no output file.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mftool.errors import InputError, LogError
from mftool.geometry import se3
from mftool.log import convert
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log.channels import BASE, TARGET
from mftool.log.reader import LogReader, Message, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.stages.plan.problem import PlanInfeasible
from mftool.stages.plan.silhouette import View
from mftool.stages.plan.stage import Plan, PlanConfig, PlanInputs, plan

#: The channels the plan reads, and why.
NEEDS = {
    "/align/function_keyframe": "the plan needs Pi_init and Pi_func (run `mftool align` first)",
    "/extract/function_frames": "the plan follows the demo's function frames Pi_H^t",
    "/extract/function_plan": "the plan starts at the demo's grasp keyframe t_g",
    "/transfer/keypoints": "the grasp is sampled around q_grasp",
    "/transfer/points": "the grasp and the clearance need the scene's tool and target points",
    "/transfer/target_frame": "the plan goes to the robot base through the scene's target frame",
    "/camera/extrinsics": "the plan goes to the robot base through the camera's pose (a robot scene)",
}


@dataclass(frozen=True)
class PlanSummary:
    """What `mftool plan` prints: the output, its length, keyframes, the grasp and the solve."""

    output: str
    steps: int
    duration_s: float
    keyframes: dict[str, int]
    grasp_width_m: float
    grasp_pregrasp_width_m: float
    grasp_score: float
    grasps_kept: int
    grasps_sampled: int
    cost: float
    iterations: int
    solve_s: float
    relaxations: list[str]


def _one(reader: LogReader, topic: str) -> Message:
    msgs = reader.read(topic)
    if not msgs:
        raise LogError(reader.path, "channel has no messages", channel=topic)
    return msgs[0]


def _cloud(reader: LogReader) -> tuple[np.ndarray, np.ndarray]:
    """/transfer/points as (tool points (P, 3), target points (Q, 3)) in the target frame."""
    pb = _one(reader, "/transfer/points").proto
    fields = {f.name: f.offset // 4 for f in pb.fields}
    if not {"x", "y", "z", "role"} <= set(fields) or pb.point_stride % 4:
        raise LogError(reader.path, "expected float32 fields x, y, z, role", channel="/transfer/points")
    data = np.frombuffer(pb.data, "<f4").reshape(-1, pb.point_stride // 4).astype(float)
    xyz, role = data[:, [fields["x"], fields["y"], fields["z"]]], data[:, fields["role"]]
    tool, target = xyz[role == 0], xyz[role == 1]
    if len(tool) < 3:
        raise LogError(
            reader.path,
            f"{len(tool)} tool points (role 0); the plan needs the tool",
            channel="/transfer/points",
        )
    return tool, target


def _tool_mask(reader: LogReader) -> np.ndarray | None:
    """The tool's mask (H, W) bool: transfer's refined one (/transfer/tool_mask) where the log has it, else the
    scene's frame-0 /masks tool mask; None when neither."""
    if "/transfer/tool_mask" in reader.topics():
        try:
            return convert.from_mask(_one(reader, "/transfer/tool_mask").proto)
        except ValueError as e:
            raise LogError(reader.path, str(e), channel="/transfer/tool_mask") from None
    return (convert.first_masks(reader) or {}).get("tool")


def read_inputs(reader: LogReader) -> PlanInputs:
    """The plan's inputs from an align log (see NEEDS)."""
    topics = set(reader.topics())
    for topic, why in NEEDS.items():
        if topic not in topics:
            raise LogError(reader.path, f"channel missing; {why}", channel=topic)
    key = _one(reader, "/align/function_keyframe").proto
    frames = sorted(reader.read("/extract/function_frames"), key=lambda m: m.proto.frame_index)
    T_demo = np.array([convert.from_function_frame(m.proto).T for m in frames])
    t_s = (np.array([m.log_time_ns for m in frames], dtype=np.int64) - frames[0].log_time_ns) / 1e9
    steps = list(_one(reader, "/extract/function_plan").proto.steps)
    if not steps:
        raise LogError(reader.path, "the function plan has no steps", channel="/extract/function_plan")
    step = next((s for s in steps if s.t_f == key.t_f), steps[0])
    if not 0 <= step.t_g < key.t_f < len(T_demo):
        raise LogError(
            reader.path,
            f"keyframes t_g = {step.t_g} (/extract/function_plan) and t_f = {key.t_f}: expected"
            f" 0 <= t_g < t_f < {len(T_demo)} (the demo's frames)",
            channel="/align/function_keyframe",
        )
    kp = next((m.proto for m in reader.read("/transfer/keypoints") if m.proto.frame_index == 0), None)
    if kp is None:
        raise LogError(reader.path, "no keypoints at frame_index 0 (K_R^0)", channel="/transfer/keypoints")
    tool, target = _cloud(reader)
    T_cam_from_target = convert.from_frame_transform(_one(reader, "/transfer/target_frame").proto)
    T_base_from_cam = convert.from_frame_transform(_one(reader, "/camera/extrinsics").proto)
    view = None
    mask = _tool_mask(reader)
    if mask is not None and "/camera/calibration" in topics:
        camera = convert.camera(_one(reader, "/camera/calibration").proto)
        depth = reader.read("/camera/depth")[:1]
        depth_m = convert.depth_m(depth[0].proto) if depth else None
        if depth_m is not None and depth_m.shape != mask.shape:
            raise LogError(
                reader.path,
                f"depth image {depth_m.shape[1]}x{depth_m.shape[0]}, expected the tool mask's"
                f" {mask.shape[1]}x{mask.shape[0]}",
                channel="/camera/depth",
            )
        view = View(camera, mask, se3.inverse(T_base_from_cam), depth_m)
    return PlanInputs(
        T_demo=T_demo,
        t_demo_s=t_s,
        t_g=int(step.t_g),
        t_f=int(key.t_f),
        T_init=convert.from_function_frame(key.pi_init).T,
        T_func=convert.from_function_frame(key.pi_func).T,
        q_grasp=convert.from_vec3(kp.p_grasp),
        q_func=convert.from_vec3(kp.p_func),
        tool_points=tool,
        target_points=target,
        T_base_from_target=T_base_from_cam @ T_cam_from_target,
        view=view,
    )


def grasp_messages(result: Plan, inputs: PlanInputs, t_ns: int) -> list[GraspPose]:
    """/plan/grasp (the chosen grasp, the trajectory's first pose) first, then every candidate in rank order
    for /plan/grasp_candidates (a rejected one with score -inf)."""
    out = []
    for g in [result.grasp, *result.grasps]:
        T_func_from_ee = np.linalg.solve(inputs.T_init, g.T_frame_from_ee)
        out.append(
            GraspPose(
                timestamp=convert.stamp(t_ns),
                frame_id=BASE,
                ee_pose=convert.pose(inputs.T_base_from_target @ g.T_frame_from_ee),
                tool_from_ee=convert.pose(T_func_from_ee),
                width_m=g.width_m,
                score=g.score,
                pregrasp_width_m=g.pregrasp_width_m,
                epsilon_inner_m=g.epsilon_inner_m,
                epsilon_outer_m=g.epsilon_outer_m,
            )
        )
    return out


def run_plan(
    log_path: str | os.PathLike[str], out_path: str | os.PathLike[str], config: PlanConfig | None = None
) -> PlanSummary:
    """Read the align log at ``log_path``, :func:`plan`, write the plan log to ``out_path``."""
    config = config or PlanConfig()
    log_path, out_path = Path(log_path), Path(out_path)
    if log_path.resolve() == out_path.resolve():
        raise InputError(f"{out_path}: the output would overwrite the input; give another -o")
    with LogReader(log_path) as reader:
        inputs = read_inputs(reader)
        t_ns = _one(reader, "/align/function_keyframe").log_time_ns
        try:
            result = plan(inputs, config)
        except PlanInfeasible as e:
            raise InputError(f"{log_path}: {e}") from None
        prov = Provenance(stage="plan", params=asdict(config), inputs={log_path.name: file_sha256(log_path)})
        with LogWriter(out_path, provenance=prov) as w:
            for raw in reader.iter_raw():
                if not raw.channel.topic.startswith("/plan/"):
                    w.copy(raw)
            chosen, *ranked = grasp_messages(result, inputs, t_ns)
            w.write("/plan/grasp", chosen, t_ns)
            for msg in ranked:
                w.write("/plan/grasp_candidates", msg, t_ns)
            w.write(
                "/plan/ee_trajectory",
                convert.se3_trajectory(
                    result.t_s, result.T_base_from_ee, result.keyframes, BASE, "end_effector", t_ns
                ),
                t_ns,
            )
            w.write(
                "/plan/tool_trajectory",
                convert.se3_trajectory(
                    result.t_s,
                    result.T_target_from_func,
                    result.keyframes,
                    TARGET,
                    "tool_function_frame",
                    t_ns,
                ),
                t_ns,
            )
    traj = result.trajectory
    return PlanSummary(
        output=str(out_path),
        steps=len(result.t_s),
        duration_s=float(result.t_s[-1]),
        keyframes=result.keyframes,
        grasp_width_m=result.grasp.width_m,
        grasp_pregrasp_width_m=result.grasp.pregrasp_width_m,
        grasp_score=result.grasp.score,
        grasps_kept=sum(not g.rejected for g in result.grasps),
        grasps_sampled=len(result.grasps),
        cost=traj.cost,
        iterations=traj.iterations,
        solve_s=traj.solve_s,
        relaxations=list(traj.relaxations),
    )
