"""How close transfer's K_R^0 comes to a simulated scene's ground truth (issue 10's function point quality).

Frames: the transfer result is in the scene's target frame (T_cam_from_target); the scene's /gt/keypoints are
in the robot base frame and /camera/extrinsics gives T_base_from_cam. Errors are 3D distances (m) and, for
q_func, the pixel distance between it and its ground truth projected into the scene image: the paper's AKD
and AP@15/30/45 px (appendix B, table 1) are the mean and the shares within each threshold over scenes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import assets
from mftool.stages.transfer import DemoTool, Transfer, TransferConfig, read_scene, transfer

#: The AP thresholds of the paper's table 1 (pixels) and its Demo+VLM+DSC row.
AP_THRESHOLDS_PX = (15.0, 30.0, 45.0)
PAPER_DEMO_VLM_DSC = {"akd_px": 18.54, "ap15": 51.33, "ap30": 85.78, "ap45": 94.44}


@dataclass(frozen=True)
class TransferScore:
    """One scene's errors: q_func, q_grasp and q_center in metres, q_func in pixels (``akd_px``) of the scene
    image ``width_px`` wide, the confidences transfer gave, and ``grasp_part``, the test tool's part whose
    surface lies nearest q_grasp, with ``on_handle`` whether it is the part a hand holds (the spec's handle,
    what `sim check`'s handle gate asks the fingers to close on)."""

    scene: str
    function: str
    tool: str
    err_func_m: float
    err_grasp_m: float
    err_center_m: float
    akd_px: float
    width_px: int
    confidence_func: float
    confidence_grasp: float
    grasp_part: str = ""
    on_handle: bool = False


def nearest_part(reader: LogReader, p_base: np.ndarray) -> tuple[str, str]:
    """The scene's tool part whose surface lies nearest ``p_base`` (3,) (robot base frame), and the name of
    its handle part, from /gt/scene's tool and its spec."""
    scene = reader.read("/gt/scene")[0].proto
    tool = next(o for o in scene.objects if o.role == "tool")
    model = assets.build(tool.name, tool.shape_seed)
    p_obj = se3.apply(se3.inverse(convert.from_pose(tool.pose)), p_base)[None]
    d = [float(assets.surface_distance(model, p_obj, part.name)[0]) for part in model.parts]
    return model.parts[int(np.argmin(d))].name, model.handle_part


def scene_truth(reader: LogReader) -> tuple[str, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """A scene log's tool name, true keypoints p_func, p_grasp, p_center (3,) in the camera frame, K (3, 3)
    and T_base_from_cam (4, 4)."""
    if "/gt/keypoints" not in reader.topics():
        raise InputError(f"{reader.path}: no /gt/ channels; give the simulated scene the transfer ran on")
    gt = reader.read("/gt/keypoints")[0].proto
    T_base_from_cam = convert.from_frame_transform(reader.read("/camera/extrinsics")[0].proto)
    if gt.frame_id != "base":
        raise InputError(f"{reader.path} [/gt/keypoints]: expected frame base, got {gt.frame_id!r}")
    T_cam_from_base = se3.inverse(T_base_from_cam)
    truth = {
        k: se3.apply(T_cam_from_base, convert.from_vec3(getattr(gt, k)))
        for k in ("p_func", "p_grasp", "p_center")
    }
    scene = reader.read("/gt/scene")[0].proto
    tool = next((o.name for o in scene.objects if o.role == "tool"), "")
    K = convert.camera(reader.read("/camera/calibration")[0].proto)
    return tool, truth, K, T_base_from_cam


def _score(
    q: dict[str, np.ndarray],
    scene_path: str | os.PathLike[str],
    function: str,
    confidence: tuple[float, float],
) -> TransferScore:
    """Keypoints ``q`` ("q_func", "q_grasp", "q_center": (3,) in the scene's camera frame) against the truth."""
    with LogReader(scene_path) as reader:
        tool, truth, K, T_base_from_cam = scene_truth(reader)
        width = int(reader.read("/camera/calibration")[0].proto.width)
        part, handle = nearest_part(reader, se3.apply(T_base_from_cam, q["q_grasp"]))
    err = {k: float(np.linalg.norm(q[f"q_{k}"] - truth[f"p_{k}"])) for k in ("func", "grasp", "center")}
    px = float(np.linalg.norm(pinhole.project(K, q["q_func"]) - pinhole.project(K, truth["p_func"])))
    return TransferScore(
        scene=Path(scene_path).name,
        function=function,
        tool=tool,
        err_func_m=err["func"],
        err_grasp_m=err["grasp"],
        err_center_m=err["center"],
        akd_px=px,
        width_px=width,
        confidence_func=confidence[0],
        confidence_grasp=confidence[1],
        grasp_part=part,
        on_handle=part == handle,
    )


def score(result: Transfer, scene_path: str | os.PathLike[str]) -> TransferScore:
    """Compare a :class:`Transfer` of the scene at ``scene_path`` with that scene's ground truth."""
    q = {k: se3.apply(result.T_cam_from_target, kp.p) for k, kp in result.keypoints.items()}
    conf = (result.keypoints["q_func"].confidence, result.keypoints["q_grasp"].confidence)
    return _score(q, scene_path, result.function, conf)


def score_log(transfer_path: str | os.PathLike[str], scene_path: str | os.PathLike[str]) -> TransferScore:
    """Compare a transfer log (`mftool transfer`'s output on the scene at ``scene_path``) with the truth."""
    with LogReader(transfer_path) as reader:
        T = convert.from_frame_transform(reader.read("/transfer/target_frame")[0].proto)
        kp = reader.read("/transfer/keypoints")[0].proto
        task = reader.read("/task")[0].proto if "/task" in reader.topics() else None
    function = next(iter(task.functions), "") if task is not None else ""
    q = {
        f"q_{k}": se3.apply(T, convert.from_vec3(getattr(kp, f"p_{k}"))) for k in ("func", "grasp", "center")
    }
    return _score(q, scene_path, function, (kp.confidence_func, kp.confidence_grasp))


def score_scene(demo: DemoTool, scene_path: str | os.PathLike[str], **options) -> TransferScore:
    """Run transfer of ``demo`` on the scene at ``scene_path`` (``options``: TransferConfig's) and score it."""
    with LogReader(scene_path) as reader:
        scene = read_scene(reader)
    return score(transfer(demo, scene, TransferConfig(**options)), scene_path)


def truth_demo(demo: DemoTool, demo_log: str | os.PathLike[str], T_cam_from_target: np.ndarray) -> DemoTool:
    """``demo`` with its frame-0 keypoints replaced by the simulated demo's /gt/keypoints (taken to the
    extract log's target frame ``T_cam_from_target`` (4, 4)): transfer scored apart from extract's errors."""
    with LogReader(demo_log) as reader:
        if "/gt/keypoints" not in reader.topics():
            raise InputError(f"{demo_log}: no /gt/keypoints; give the simulated demo")
        gt = next(m.proto for m in reader.iter_messages("/gt/keypoints") if m.proto.frame_index == 0)
    T = se3.inverse(T_cam_from_target)
    kp = {k: se3.apply(T, convert.from_vec3(getattr(gt, k))) for k in ("p_func", "p_grasp", "p_center")}
    return DemoTool(function=demo.function, keypoints=kp, view=demo.view)


def summary(scores: Sequence[TransferScore], *, at_width_px: int | None = None) -> dict[str, float]:
    """AKD (px), AP@15/30/45 (%) of q_func, median 3D errors (cm) and the share of q_grasp on the handle
    part (%, ``on_handle``) over ``scores``; with ``at_width_px``, the
    pixels of the same camera at that image width (the paper's images are 1280 wide: a 640-wide scene's
    pixel errors double)."""
    if not scores:
        return {}
    px = np.array([s.akd_px * (at_width_px / s.width_px if at_width_px else 1.0) for s in scores])
    out = {"n": float(len(scores)), "akd_px": float(px.mean())}
    for t in AP_THRESHOLDS_PX:
        out[f"ap{int(t)}"] = float(100.0 * np.mean(px <= t))
    for k in ("func", "grasp", "center"):
        out[f"{k}_cm"] = float(100.0 * np.median([getattr(s, f"err_{k}_m") for s in scores]))
    out["on_handle"] = float(100.0 * np.mean([s.on_handle for s in scores]))
    return out
