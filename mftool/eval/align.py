"""How close `mftool align` comes to the expert's function keyframe, with ground truth standing in for transfer.

:func:`stand_in_transfer` writes what `mftool transfer` would write for a robot scene, from the scene's
ground truth: the target frame is the true target's (z up, its model's 3-D box centre as origin, as the
perceived frame approximates), K_R^0 the true keypoints, the points the depth pixels inside /masks; the demo's
/extract/* channels come from a real extract log. :func:`score_align` compares an align log with the expert
(:func:`mftool.sim.oracle.oracle_plan`) at its t_f: both as the tool's rigid motion from rest, in the robot
base frame, so neither depends on how a function frame is built: the function point's distance (m) and the
rotation's angle (degrees).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mftool.geometry import pinhole, se3, so3
from mftool.geometry.function_frame import FunctionFrame, function_frame
from mftool.geometry.target_frame import principal_axes
from mftool.log import convert
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log.channels import CAMERA, TARGET
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.perception.segment import object_cloud
from mftool.sim import assets
from mftool.sim.oracle import oracle_plan
from mftool.sim.physics import scene_layout
from mftool.stages.align import KeyframeState, initial_frame, read_inputs

#: Scene channels a transfer log carries, and the demo's extract channels.
SCENE_CARRIED = (
    "/camera/calibration",
    "/camera/color",
    "/camera/depth",
    "/camera/extrinsics",
    "/masks",
    "/task",
)
DEMO_CARRIED = (
    "/extract/function_plan",
    "/extract/keypoints",
    "/extract/function_frames",
    "/extract/tool_pose",
    "/extract/points",
    "/extract/backend_answers",
)


def true_target_frame(path: str | os.PathLike[str]) -> np.ndarray:
    """T_cam_from_target (4, 4) of a simulated log's true target (a demo's or a robot scene's): its pose, the
    origin moved to its model's 3-D bounding-box centre."""
    with LogReader(path) as r:
        scene = r.read("/gt/scene")[0].proto
        T_cam_from_frame = np.eye(4)
        if scene.frame_id == "base":
            T_cam_from_frame = se3.inverse(
                convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
            )
    _, target, _, T_frame_from_target = scene_layout(scene)
    v = assets.render_mesh(target).vertices
    centre = se3.make(np.eye(3), 0.5 * (v.min(axis=0) + v.max(axis=0)))
    return T_cam_from_frame @ T_frame_from_target @ centre


def _frame_of(path: str | os.PathLike[str], frame_id: str) -> np.ndarray:
    """T_target_from_frame (4, 4): from a /gt/ channel's frame ("camera" or "base") to the true target frame."""
    T_tgt_from_cam = se3.inverse(true_target_frame(path))
    if frame_id == "camera":
        return T_tgt_from_cam
    with LogReader(path) as r:
        return T_tgt_from_cam @ se3.inverse(
            convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
        )


def _keypoints_msg(pb: FunctionalKeypoints, T: np.ndarray) -> FunctionalKeypoints:
    """A /gt/keypoints message moved by T (4, 4) into the target frame, as the stage that stands in writes it."""
    out = FunctionalKeypoints(timestamp=pb.timestamp, frame_id=TARGET, frame_index=pb.frame_index)
    for k in ("p_func", "p_grasp", "p_center"):
        getattr(out, k).CopyFrom(convert.vec3(se3.apply(T, convert.from_vec3(getattr(pb, k)))))
    out.confidence_func = out.confidence_grasp = out.confidence_center = 1.0
    out.source_func = out.source_grasp = out.source_center = "ground truth"
    return out


def _write_true_demo(w: LogWriter, demo_path: str | os.PathLike[str]) -> None:
    """The /extract/ channels align reads, from a simulated demo's ground truth in its true target frame: the
    true keypoints, and function frames built from them as extract builds its own (the side fallback: the
    middle principal axis of the tool's frame-0 depth points, carried by the true motion)."""
    with LogReader(demo_path) as r:
        plan = r.read("/gt/function_plan")[0]
        w.write("/extract/function_plan", plan.proto, plan.log_time_ns)
        keypoints = r.read("/gt/keypoints")
        T = _frame_of(demo_path, keypoints[0].proto.frame_id)
        T_tool = np.stack([convert.from_pose(m.proto.pose) for m in r.read("/gt/tool_pose")])
        tool0 = _scene_points(r, se3.inverse(true_target_frame(demo_path)))["tool"]
    M = T @ T_tool @ se3.inverse(T_tool[0]) @ se3.inverse(T)
    _, axes, _ = principal_axes(tool0)
    msgs = [_keypoints_msg(m.proto, T) for m in keypoints]
    p = {
        k: np.stack([convert.from_vec3(getattr(m, k)) for m in msgs])
        for k in ("p_func", "p_grasp", "p_center")
    }
    frames = function_frame(p["p_func"], p["p_grasp"], p["p_center"], side=se3.rotate(M, axes[:, 1]))
    sources = np.broadcast_to(frames.normal_source, (len(msgs),))
    for i, (m, msg) in enumerate(zip(keypoints, msgs, strict=True)):
        w.write("/extract/keypoints", msg, m.log_time_ns)
        frame = FunctionFrame(frames.origin[i], frames.v[i], frames.u[i], frames.n[i], str(sources[i]))
        w.write(
            "/extract/function_frames",
            convert.function_frame_msg(frame, m.log_time_ns, i, TARGET),
            m.log_time_ns,
        )


def _scene_points(reader: LogReader, T_tgt_from_cam: np.ndarray) -> dict[str, np.ndarray]:
    """The tool's and target's depth points inside their frame-0 /masks, cleaned as extract cleans them, in
    the target frame."""
    K = convert.intrinsics(reader.read("/camera/calibration")[0].proto)
    depth = convert.depth_m(next(reader.iter_messages("/camera/depth")).proto)
    out = {}
    for m in reader.read("/masks"):
        pb = m.proto
        if pb.frame_index != 0 or pb.role in out:
            continue
        mask = np.frombuffer(pb.mask, np.uint8).reshape(pb.height, pb.width) > 0
        cam, _ = pinhole.depth_points(K, depth, mask)
        cam = object_cloud(cam) if pb.role == "tool" else object_cloud(cam, std_ratio=2.0, cluster_m=None)
        out[pb.role] = se3.apply(T_tgt_from_cam, cam)
    return out


def stand_in_transfer(
    demo_path: str | os.PathLike[str],
    scene_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    extract_path: str | os.PathLike[str] | None = None,
) -> None:
    """Write a transfer-shaped log to ``out_path`` from the robot scene's ground truth, with the demo's
    /extract/ channels from ``extract_path`` (what `mftool extract DEMO` wrote) or, without it, from the
    simulated demo's own ground truth."""
    T_cam_from_target = true_target_frame(scene_path)
    sources = [demo_path, scene_path] + ([extract_path] if extract_path else [])
    prov = Provenance(
        stage="eval.stand_in_transfer",
        params={"demo": "extract" if extract_path else "ground truth"},
        inputs={Path(p).name: file_sha256(p) for p in sources},
    )
    with LogReader(scene_path) as scene, LogWriter(out_path, provenance=prov) as w:
        t0 = scene.read("/camera/depth")[0].log_time_ns
        for raw in scene.iter_raw([t for t in SCENE_CARRIED if t in scene.topics()]):
            w.copy(raw)
        if extract_path:
            with LogReader(extract_path) as demo:
                for raw in demo.iter_raw([t for t in DEMO_CARRIED if t in demo.topics()]):
                    w.copy(raw)
        else:
            _write_true_demo(w, demo_path)
        gt = scene.read("/gt/keypoints")[0].proto
        T = _frame_of(scene_path, gt.frame_id)
        w.write("/transfer/target_frame", convert.frame_transform(T_cam_from_target, CAMERA, TARGET, t0), t0)
        points = _scene_points(scene, se3.inverse(T_cam_from_target))
        w.write("/transfer/points", convert.role_points(points["tool"], points["target"], t0, TARGET), t0)
        kp = _keypoints_msg(gt, T)
        kp.timestamp.CopyFrom(convert.stamp(t0))
        w.write("/transfer/keypoints", kp, t0)


@dataclass(frozen=True)
class AlignScores:
    """One scene's alignment against the expert at t_f: the function point's distance ``point_err_m`` and the
    tool's rotation error ``rot_err_deg``, whether the accepted candidate was ``valid`` and how many were
    tried."""

    scene: str
    function: str
    tool: str
    point_err_m: float
    rot_err_deg: float
    valid: bool
    candidates: int
    accepted: int


def score_align(scene_path: str | os.PathLike[str], align_path: str | os.PathLike[str]) -> AlignScores:
    """Compare the align log at ``align_path`` with the expert plan of the scene at ``scene_path``."""
    with LogReader(scene_path) as r:
        scene = r.read("/gt/scene")[0].proto
        q_func = convert.from_vec3(r.read("/gt/keypoints")[0].proto.p_func)
    with LogReader(align_path) as r:
        key = r.read("/align/function_keyframe")[0].proto
        n_cand = r.message_counts().get("/align/candidates", 0)
        valid = next(
            c.proto.valid
            for c in r.iter_messages("/align/candidates")
            if c.proto.index == key.accepted_candidate
        )
        T_base_from_cam = convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
        T_cam_from_tgt = convert.from_frame_transform(r.read("/transfer/target_frame")[0].proto)
    plan = oracle_plan(scene)
    tool, _, T_tool0, _ = scene_layout(scene)
    t_f = plan.keyframes["t_f"]
    D_expert = plan.T_base_from_ee[t_f] @ se3.inverse(plan.T_tool_from_ee) @ se3.inverse(T_tool0)

    T_base_from_tgt = T_base_from_cam @ T_cam_from_tgt
    motion = convert.from_function_frame(key.pi_func).T @ se3.inverse(
        convert.from_function_frame(key.pi_init).T
    )
    D = T_base_from_tgt @ motion @ se3.inverse(T_base_from_tgt)
    return AlignScores(
        scene=Path(scene_path).name,
        function=scene.function,
        tool=tool.name,
        point_err_m=float(np.linalg.norm(se3.apply(D, q_func) - se3.apply(D_expert, q_func))),
        rot_err_deg=float(np.degrees(so3.angle(D[:3, :3], D_expert[:3, :3]))),
        valid=bool(valid),
        candidates=int(n_cand),
        accepted=int(key.accepted_candidate),
    )


def expert_state(scene_path: str | os.PathLike[str], transfer_path: str | os.PathLike[str]) -> KeyframeState:
    """The expert's keyframe (:func:`mftool.sim.oracle.oracle_plan` at its t_f) as an align evaluator sees a
    candidate, from the transfer-shaped log at ``transfer_path`` (its K_R^0, points and target frame)."""
    with LogReader(scene_path) as r:
        scene = r.read("/gt/scene")[0].proto
    with LogReader(transfer_path) as r:
        inputs, _ = read_inputs(r)
        T_base_from_cam = convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
    plan = oracle_plan(scene)
    _, _, T_tool0, _ = scene_layout(scene)
    t_f = plan.keyframes["t_f"]
    T_base_from_tgt = T_base_from_cam @ inputs.T_cam_from_target
    D = se3.inverse(T_base_from_tgt) @ plan.T_base_from_ee[t_f] @ se3.inverse(plan.T_tool_from_ee)
    D = D @ se3.inverse(T_tool0) @ T_base_from_tgt
    pi0 = initial_frame(inputs.q_func, inputs.q_grasp, inputs.q_center, inputs.tool_points)
    return KeyframeState(
        function=inputs.function,
        frame=pi0.transformed(D),
        center=se3.apply(D, inputs.q_center),
        tool_points=se3.apply(D, inputs.tool_points),
        target_points=inputs.target_points,
        K=inputs.K,
        image_size=inputs.image_size,
        T_cam_from_target=inputs.T_cam_from_target,
    )
