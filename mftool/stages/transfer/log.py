"""The transfer stage's channel adapter: an extract log and a robot scene log in, a transfer log out.

Reads from the extract log /extract/function_plan, /extract/keypoints (frame 0), /extract/points,
/extract/target_frame, /camera/calibration and the first /camera/color, /camera/depth and /extract/tool_masks; from the scene log
/camera/color, /camera/depth, /camera/calibration, /masks and /task; never /gt/. Writes /transfer/* (with
/transfer/tool_mask, the tool's mask refined, which plan reads in place of /masks) and
carries the scene's camera channels, /masks and /task and the demo's /extract/* channels that align and plan
read, so the next stage needs only this log. Writes atomically: a failure leaves no output file.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mftool.errors import InputError, LogError
from mftool.functions import canonical_function
from mftool.log import convert
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log.channels import CAMERA, TARGET
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.perception.correspondence import ToolView
from mftool.stages.transfer.stage import DemoTool, Scene, Transfer, TransferConfig, transfer

#: The scene's channels carried into the transfer log (never its /gt/).
SCENE_CARRIED = (
    "/camera/calibration",
    "/camera/color",
    "/camera/depth",
    "/camera/extrinsics",
    "/masks",
    "/task",
)
#: The demo's extract channels carried along for align and plan.
DEMO_CARRIED = (
    "/extract/function_plan",
    "/extract/keypoints",
    "/extract/function_frames",
    "/extract/tool_pose",
    "/extract/points",
    "/extract/backend_answers",
)
KEYPOINTS = ("p_func", "p_grasp", "p_center")


def _first(reader: LogReader, topic: str, why: str):
    for m in reader.iter_messages(topic):
        return m
    raise LogError(reader.path, f"channel missing or empty; {why}", channel=topic)


def _require(reader: LogReader, topics: tuple[str, ...], why: str) -> None:
    have = set(reader.topics())
    for t in topics:
        if t not in have:
            raise LogError(reader.path, f"channel missing; {why}", channel=t)


def read_demo(reader: LogReader) -> DemoTool:
    """The demo tool at frame 0 from an extract log (what `mftool extract` writes)."""
    why = "transfer needs an extract log (`mftool extract DEMO.mcap -o D.extract.mcap`)"
    _require(reader, ("/extract/function_plan", "/extract/keypoints", "/extract/points"), why)
    plan = _first(reader, "/extract/function_plan", why).proto
    if not plan.steps:
        raise LogError(reader.path, "the function plan has no step", channel="/extract/function_plan")
    kp = next((m.proto for m in reader.iter_messages("/extract/keypoints") if m.proto.frame_index == 0), None)
    if kp is None:
        raise LogError(reader.path, "no keypoints at frame 0", channel="/extract/keypoints")
    try:
        tool = convert.from_role_cloud(_first(reader, "/extract/points", why).proto)[0]
    except ValueError as e:
        raise LogError(reader.path, str(e), channel="/extract/points") from None
    try:
        mask = convert.from_mask(_first(reader, "/extract/tool_masks", why).proto)
    except ValueError as e:
        raise LogError(reader.path, str(e), channel="/extract/tool_masks") from None
    view = ToolView(
        points=tool,
        K=convert.camera(_first(reader, "/camera/calibration", why).proto),
        T_cam_from_target=convert.from_frame_transform(_first(reader, "/extract/target_frame", why).proto),
        rgb=convert.decode_image(_first(reader, "/camera/color", why).proto),
        depth_m=convert.depth_m(_first(reader, "/camera/depth", why).proto),
        mask=mask,
    )
    return DemoTool(
        function=plan.steps[0].function,
        keypoints={k: convert.from_vec3(getattr(kp, k)) for k in KEYPOINTS},
        view=view,
    )


def read_scene(reader: LogReader) -> Scene:
    """The robot's test scene from a scene log (what `mftool sim scene` writes): its first RGB-D frame."""
    why = "transfer needs the scene's RGB-D frame, intrinsics and tool and target masks"
    _require(reader, ("/camera/color", "/camera/depth", "/camera/calibration", "/masks"), why)
    rgb = convert.decode_image(_first(reader, "/camera/color", why).proto)
    depth = convert.depth_m(_first(reader, "/camera/depth", why).proto)
    if rgb.shape[:2] != depth.shape:
        raise LogError(reader.path, "colour and depth differ in size", channel="/camera/depth")
    masks = convert.first_masks(reader) or {}
    for role in ("tool", "target"):
        if role not in masks:
            raise LogError(reader.path, f"no frame-0 {role} mask", channel="/masks")
        if masks[role].shape != depth.shape:
            raise LogError(reader.path, f"the {role} mask differs in size from the depth", channel="/masks")
    functions: tuple[str, ...] = ()
    if "/task" in reader.topics():
        named = [canonical_function(f) for f in _first(reader, "/task", why).proto.functions]
        functions = tuple(f for f in named if f)
    return Scene(
        rgb=rgb[..., :3] if rgb.ndim == 3 else np.repeat(rgb[..., None], 3, axis=2),
        depth_m=depth,
        K=convert.camera(_first(reader, "/camera/calibration", why).proto),
        masks=masks,
        functions=functions,
    )


@dataclass(frozen=True)
class TransferSummary:
    """What `mftool transfer` prints: the function and each keypoint's place (target frame, m), confidence
    and source."""

    output: str
    function: str
    keypoints: dict[str, dict[str, object]]
    tool_points: int
    mask_added_px: int


def run_transfer(
    extract_path: str | os.PathLike[str],
    scene_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    config: TransferConfig | None = None,
) -> TransferSummary:
    """Read the extract log and the scene log, run :func:`transfer`, write the transfer log to ``out_path``."""
    config = config or TransferConfig()
    extract_path, scene_path, out_path = Path(extract_path), Path(scene_path), Path(out_path)
    if out_path.resolve() in (extract_path.resolve(), scene_path.resolve()):
        raise InputError(f"{out_path}: the output would overwrite an input; give another -o")
    with LogReader(extract_path) as ext, LogReader(scene_path) as sc:
        demo, scene = read_demo(ext), read_scene(sc)
        try:
            result = transfer(demo, scene, config)
        except InputError as e:
            raise InputError(f"{scene_path}: {e}") from None
        prov = Provenance(
            stage="transfer",
            params=asdict(config),
            inputs={extract_path.name: file_sha256(extract_path), scene_path.name: file_sha256(scene_path)},
        )
        t0 = next(sc.iter_raw(["/camera/depth"])).log_time_ns
        with LogWriter(out_path, provenance=prov) as writer:
            for reader, carried in ((sc, SCENE_CARRIED), (ext, DEMO_CARRIED)):
                topics = set(reader.topics())
                for raw in reader.iter_raw([t for t in carried if t in topics]):
                    writer.copy(raw)
            _write(writer, result, t0)
    return TransferSummary(
        output=str(out_path),
        function=result.function,
        keypoints={
            k: {"p": [round(float(x), 4) for x in kp.p], "confidence": kp.confidence, "source": kp.source}
            for k, kp in result.keypoints.items()
        },
        tool_points=len(result.tool_points),
        mask_added_px=result.mask_added_px,
    )


def _write(writer: LogWriter, result: Transfer, t0: int) -> None:
    kp = result.keypoints
    writer.write(
        "/transfer/target_frame", convert.frame_transform(result.T_cam_from_target, CAMERA, TARGET, t0), t0
    )
    writer.write(
        "/transfer/points", convert.role_cloud([result.tool_points, result.target_points], TARGET, t0), t0
    )
    writer.write(
        "/transfer/keypoints",
        FunctionalKeypoints(
            timestamp=convert.stamp(t0),
            frame_id=TARGET,
            frame_index=0,
            p_func=convert.vec3(kp["q_func"].p),
            p_grasp=convert.vec3(kp["q_grasp"].p),
            p_center=convert.vec3(kp["q_center"].p),
            confidence_func=kp["q_func"].confidence,
            confidence_grasp=kp["q_grasp"].confidence,
            confidence_center=kp["q_center"].confidence,
            source_func=kp["q_func"].source,
            source_grasp=kp["q_grasp"].source,
            source_center=kp["q_center"].source,
        ),
        t0,
    )
    source = f"transfer: /masks tool refined (GrabCut + depth), {result.mask_added_px} px added"
    writer.write("/transfer/tool_mask", convert.object_mask(result.tool_mask, "tool", 0, t0, source), t0)
    for step, backend, request, answer in result.backend_answers:
        record = convert.backend_answer(step, backend, request, answer, t0)
        writer.write("/transfer/backend_answers", record, t0)
