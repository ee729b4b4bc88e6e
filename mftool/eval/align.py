"""How close `mftool align` comes to the expert's function keyframe, with ground truth standing in for transfer.

:func:`stand_in_transfer` writes what `mftool transfer` would write for a robot scene, from the scene's
ground truth: the target frame is the true target's (z up, its model's 3-D box centre as origin, as the
perceived frame approximates), K_R^0 the true keypoints, the points the depth pixels inside /masks; the demo's
/extract/* channels come from an extract log, `mftool extract`'s or the demo's truth (`mftool eval gt-extract`). :func:`score_align` compares an align log with the expert
(:func:`mftool.sim.oracle.oracle_plan`) at its t_f: both as the tool's rigid motion from rest, in the robot
base frame, so neither depends on how a function frame is built: the function point's distance (m) and the
rotation's angle (degrees).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mftool.errors import InputError
from mftool.eval.gt_extract import scene_object, true_target_frame
from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log.channels import CAMERA, TARGET
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.perception.segment import fit_support_plane, target_cloud, tool_cloud
from mftool.sim.oracle import oracle_plan
from mftool.sim.physics import scene_layout
from mftool.stages.align import KeyframeState, initial_frame, keyframe_state, read_inputs
from mftool.stages.transfer.log import DEMO_CARRIED, SCENE_CARRIED


def scene_target_frame(scene_path: str | os.PathLike[str]) -> np.ndarray:
    """T_cam_from_target (4, 4) of a robot scene's true target (:func:`mftool.eval.gt_extract.true_target_frame`:
    its model's axes, the origin at its bounding box's centre)."""
    with LogReader(scene_path) as r:
        scene = r.read("/gt/scene")[0].proto
        T_base_from_cam = convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
    if scene.frame_id != "base":
        raise InputError(f"{scene_path} [/gt/scene]: frame {scene.frame_id!r}; expected a robot scene (base)")
    return se3.inverse(T_base_from_cam) @ true_target_frame(scene_object(scene, "target", scene_path))


def _keypoints_msg(pb: FunctionalKeypoints, T: np.ndarray, t_ns: int) -> FunctionalKeypoints:
    """A /gt/keypoints message moved by T (4, 4) into the target frame, as transfer writes K_R^0."""
    out = FunctionalKeypoints(timestamp=convert.stamp(t_ns), frame_id=TARGET, frame_index=pb.frame_index)
    for k in ("p_func", "p_grasp", "p_center"):
        getattr(out, k).CopyFrom(convert.vec3(se3.apply(T, convert.from_vec3(getattr(pb, k)))))
    out.confidence_func = out.confidence_grasp = out.confidence_center = 1.0
    out.source_func = out.source_grasp = out.source_center = "ground truth"
    return out


def _scene_points(reader: LogReader, T_tgt_from_cam: np.ndarray) -> dict[str, np.ndarray]:
    """The tool's and target's depth points inside their frame-0 /masks, cleaned as extract cleans them, in
    the target frame."""
    K = convert.camera(reader.read("/camera/calibration")[0].proto)
    depth = convert.depth_m(next(reader.iter_messages("/camera/depth")).proto)
    masks = {}
    for m in reader.read("/masks"):
        pb = m.proto
        if pb.frame_index == 0 and pb.role not in masks:
            masks[pb.role] = np.frombuffer(pb.mask, np.uint8).reshape(pb.height, pb.width) > 0
    plane = fit_support_plane(K, depth, exclude=np.logical_or.reduce(list(masks.values())))
    cam = {
        role: tool_cloud(K, depth, mask, plane) if role == "tool" else target_cloud(K, depth, mask)
        for role, mask in masks.items()
    }
    return {role: se3.apply(T_tgt_from_cam, p) for role, p in cam.items()}


def stand_in_transfer(
    extract_path: str | os.PathLike[str], scene_path: str | os.PathLike[str], out_path: str | os.PathLike[str]
) -> None:
    """Write a transfer-shaped log to ``out_path`` from the robot scene's ground truth, with the demo's
    /extract/ channels from ``extract_path`` (what `mftool extract` or `mftool eval gt-extract` wrote)."""
    T_cam_from_target = scene_target_frame(scene_path)
    prov = Provenance(
        stage="eval.stand_in_transfer",
        params={},
        inputs={Path(p).name: file_sha256(p) for p in (extract_path, scene_path)},
    )
    with (
        LogReader(scene_path) as scene,
        LogReader(extract_path) as demo,
        LogWriter(out_path, provenance=prov) as w,
    ):
        t0 = scene.read("/camera/depth")[0].log_time_ns
        for raw in scene.iter_raw([t for t in SCENE_CARRIED if t in scene.topics()]):
            w.copy(raw)
        for raw in demo.iter_raw([t for t in DEMO_CARRIED if t in demo.topics()]):
            w.copy(raw)
        T_base_from_cam = convert.from_frame_transform(scene.read("/camera/extrinsics")[0].proto)
        T_tgt_from_base = se3.inverse(T_cam_from_target) @ se3.inverse(T_base_from_cam)
        w.write("/transfer/target_frame", convert.frame_transform(T_cam_from_target, CAMERA, TARGET, t0), t0)
        points = _scene_points(scene, se3.inverse(T_cam_from_target))
        w.write("/transfer/points", convert.role_cloud([points["tool"], points["target"]], TARGET, t0), t0)
        w.write(
            "/transfer/keypoints",
            _keypoints_msg(scene.read("/gt/keypoints")[0].proto, T_tgt_from_base, t0),
            t0,
        )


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
    return keyframe_state(inputs, pi0, D)
