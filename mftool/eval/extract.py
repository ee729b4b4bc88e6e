"""How close an extract log comes to its simulated demo's ground truth (issue 8's quality targets).

Frames: the extract log holds the target frame in the camera frame (/extract/target_frame) and everything else
in the target frame; the demo's /gt/ channels are in the camera frame. Each score compares in the camera frame.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mftool.errors import InputError
from mftool.eval.gt_extract import scene_object, true_target_frame
from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log.reader import LogReader

#: The frame rate the keyframe target is stated at: errors are also given in frames of this rate.
REFERENCE_FPS = 15.0
KEYPOINTS = ("p_func", "p_grasp", "p_center")


@dataclass(frozen=True)
class ExtractScores:
    """One demo's errors. Keyframe errors in frames at the demo's rate and at 15 fps; rotation errors per
    frame in degrees (the tool's motion since frame 0); translation errors per frame in metres (where the tool's
    frame-0 origin is carried to); keypoint errors in metres at the true t_0 and t_f; target-frame errors."""

    demo: str
    function: str
    fps: float
    frames: int
    t_g_err_frames: float
    t_f_err_frames: float
    rot_err_deg: np.ndarray = field(repr=False)
    trans_err_m: np.ndarray = field(repr=False)
    keypoint_err_t0_m: dict[str, float]
    keypoint_err_tf_m: dict[str, float]
    target_z_err_deg: float
    target_origin_err_m: float
    bridged_frames: int

    @property
    def t_g_err_15fps(self) -> float:
        return self.t_g_err_frames * REFERENCE_FPS / self.fps

    @property
    def t_f_err_15fps(self) -> float:
        return self.t_f_err_frames * REFERENCE_FPS / self.fps

    def summary(self) -> dict[str, object]:
        """The scores as plain numbers (JSON-ready)."""
        out = {k: v for k, v in asdict(self).items() if k not in ("rot_err_deg", "trans_err_m")}
        out["t_g_err_15fps"] = self.t_g_err_15fps
        out["t_f_err_15fps"] = self.t_f_err_15fps
        out["rot_err_median_deg"] = float(np.median(self.rot_err_deg))
        out["rot_err_p95_deg"] = float(np.percentile(self.rot_err_deg, 95))
        out["trans_err_median_m"] = float(np.median(self.trans_err_m))
        return out


def _poses(reader: LogReader, topic: str) -> np.ndarray:
    return np.stack([convert.from_pose(m.proto.pose) for m in reader.read(topic)])


def _keypoints(reader: LogReader, topic: str) -> dict[int, dict[str, np.ndarray]]:
    return {
        m.proto.frame_index: {k: convert.from_vec3(getattr(m.proto, k)) for k in KEYPOINTS}
        for m in reader.read(topic)
    }


def _fps(reader: LogReader) -> float:
    t = [m.log_time_ns for m in reader.iter_raw(["/camera/depth"])]
    if len(t) < 2:
        raise InputError(f"{reader.path}: fewer than two depth frames; cannot tell the frame rate")
    return 1e9 * (len(t) - 1) / (t[-1] - t[0])


def _target_centre(reader: LogReader) -> np.ndarray:
    """The true target's 3-D bounding-box centre in the camera frame, from its model and /gt/scene."""
    scene = reader.read("/gt/scene")[0].proto
    return true_target_frame(scene_object(scene, "target", reader.path))[:3, 3]


def score_extract(demo_path: str | os.PathLike[str], extract_path: str | os.PathLike[str]) -> ExtractScores:
    """Compare the extract log at ``extract_path`` with the ground truth of the demo at ``demo_path``."""
    with LogReader(demo_path) as demo, LogReader(extract_path) as ext:
        if "/gt/tool_pose" not in demo.topics():
            raise InputError(
                f"{demo_path}: no /gt/ channels; give the simulated demo the extract log came from"
            )
        fps = _fps(demo)
        T_tool = _poses(demo, "/gt/tool_pose")  # T_cam_from_tool per frame
        T_target = convert.from_pose(demo.read("/gt/target_pose")[0].proto.pose)
        gt_step = demo.read("/gt/function_plan")[0].proto.steps[0]
        gt_kp = _keypoints(demo, "/gt/keypoints")
        target_centre = _target_centre(demo)

        T_cam_from_tgt = convert.from_frame_transform(ext.read("/extract/target_frame")[0].proto)
        M_tgt = _poses(ext, "/extract/tool_pose")
        steps = [
            s for s in ext.read("/extract/function_plan")[0].proto.steps if s.function == gt_step.function
        ]
        kp = _keypoints(ext, "/extract/keypoints")
        bridged = sum(m.proto.status == "bridged" for m in ext.iter_messages("/extract/track"))

    n = min(len(T_tool), len(M_tgt))
    if n < len(T_tool):
        raise InputError(f"{extract_path}: {len(M_tgt)} tool poses for a demo of {len(T_tool)} frames")
    T_tgt_from_cam = se3.inverse(T_cam_from_tgt)
    M_cam = T_cam_from_tgt @ M_tgt[:n] @ T_tgt_from_cam
    M_true = T_tool[:n] @ se3.inverse(T_tool[0])
    rot_err = np.degrees(so3.angle(M_cam[:, :3, :3], M_true[:, :3, :3]))
    origin0 = T_tool[0, :3, 3]
    trans_err = np.linalg.norm(se3.apply(M_cam, origin0) - se3.apply(M_true, origin0), axis=-1)

    step = steps[0] if steps else None
    t_g_err = abs(step.t_g - gt_step.t_g) if step else math.inf
    t_f_err = abs(step.t_f - gt_step.t_f) if step else math.inf

    def kp_err(t: int) -> dict[str, float]:
        return {
            k: float(np.linalg.norm(se3.apply(T_cam_from_tgt, kp[t][k]) - gt_kp[t][k]))
            if t in kp
            else math.inf
            for k in KEYPOINTS
        }

    z_true = T_target[:3, 2]
    z_err = math.degrees(math.acos(float(np.clip(T_cam_from_tgt[:3, 2] @ z_true, -1.0, 1.0))))
    return ExtractScores(
        demo=Path(demo_path).name,
        function=gt_step.function,
        fps=fps,
        frames=n,
        t_g_err_frames=float(t_g_err),
        t_f_err_frames=float(t_f_err),
        rot_err_deg=rot_err,
        trans_err_m=trans_err,
        keypoint_err_t0_m=kp_err(gt_step.t_0),
        keypoint_err_tf_m=kp_err(gt_step.t_f),
        target_z_err_deg=z_err,
        target_origin_err_m=float(np.linalg.norm(T_cam_from_tgt[:3, 3] - target_centre)),
        bridged_frames=int(bridged),
    )
