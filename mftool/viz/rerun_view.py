"""An mftool log as a rerun recording (rerun-sdk 0.41): every kind the log has, drawn on stable entity paths.

Timelines: ``frame`` (sequence) is the index of the message's log time among the log's distinct log times
(for an imported demo, the video frame index); ``time`` (duration) is seconds since the log's first message.

Entity paths: ``world`` is the robot base frame when the log has /camera/extrinsics, else the camera frame;
content in a frame lives under that frame's root (``world``, ``world/camera``, ``world/target``) followed by
the topic. docs/viewing.md lists every entity and what it is drawn from (keep it in step with DRAWERS).

Topics of other kinds (the simulator's scene, backend answers) are counted as skipped.
"""

from __future__ import annotations

import os
import shutil
import sys
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from mftool.errors import ConfigError, InputError
from mftool.log import convert
from mftool.log._generated.alignment_pb2 import AlignmentCandidate, FunctionKeyframe
from mftool.log._generated.extract_pb2 import FunctionEvidence, ToolTrackState
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log._generated.function_plan_pb2 import FunctionPlan
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.hand_keypoints_pb2 import HandKeypoints
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.success_pb2 import SuccessReport
from mftool.log._generated.task_pb2 import Task
from mftool.log._generated.trajectory_pb2 import SE3Trajectory
from mftool.log.info import Progress, no_progress
from mftool.log.reader import LogReader, Message, file_sha256
from mftool.viz import camera, extract, scene
from mftool.viz.frames import Scene

APPLICATION_ID = "mftool"
VIEWER_PORT = 9876

Drawer = Callable[[Scene, Message], None]


def _name(cls: type) -> str:
    return cls.DESCRIPTOR.full_name


#: (topic, schema name) -> drawer; a topic of None matches the schema on any topic.
DRAWERS: dict[tuple[str | None, str], Drawer] = {
    ("/camera/calibration", _name(CameraCalibration)): camera.calibration,
    ("/camera/extrinsics", _name(FrameTransform)): camera.extrinsics,
    ("/camera/color", _name(CompressedImage)): camera.color_compressed,
    ("/camera/color", _name(RawImage)): camera.color_raw,
    ("/camera/depth", _name(RawImage)): camera.depth,
    ("/extract/target_frame", _name(FrameTransform)): scene.target_frame,
    ("/extract/tool_masks", _name(ObjectMask)): extract.tool_mask,
    ("/extract/points", _name(PointCloud)): extract.points,
    ("/transfer/target_frame", _name(FrameTransform)): scene.target_frame,
    ("/transfer/points", _name(PointCloud)): extract.points,
    (None, _name(FunctionEvidence)): extract.evidence,
    (None, _name(ToolTrackState)): extract.track,
    (None, _name(FunctionPlan)): extract.function_plan,
    (None, _name(ObjectMask)): camera.mask,
    (None, _name(HandKeypoints)): camera.hand,
    (None, _name(FunctionalKeypoints)): scene.keypoints,
    (None, _name(FunctionFrame)): scene.function_frame,
    (None, _name(FunctionKeyframe)): scene.function_keyframe,
    (None, _name(AlignmentCandidate)): scene.candidate,
    (None, _name(PoseInFrame)): scene.pose,
    (None, _name(SE3Trajectory)): scene.trajectory,
    (None, _name(GraspPose)): scene.grasp,
    (None, _name(SuccessReport)): scene.success,
    (None, _name(Task)): scene.task,
}

#: Drawers whose content is 2-D or text only: a log with nothing else gets no 3-D world axes.
FLAT_DRAWERS = frozenset(
    {
        camera.color_compressed,
        camera.color_raw,
        camera.depth,
        camera.mask,
        extract.tool_mask,
        extract.evidence,
        extract.track,
        extract.function_plan,
        scene.success,
        scene.task,
    }
)


def drawer_for(topic: str, schema_name: str) -> Drawer | None:
    """The drawer for a message on ``topic`` with ``schema_name``, or None when the kind is not drawn."""
    return DRAWERS.get((topic, schema_name)) or DRAWERS.get((None, schema_name))


@dataclass(frozen=True)
class ViewConfig:
    """Options of ``mftool view``.

    ``out_path``: the .rrd to write (None: the log's path with the suffix .rrd). ``spawn``: also stream to a
    newly started rerun viewer. ``axis_length_m``: length of drawn pose and function-frame axes, metres.
    """

    out_path: Path | None = None
    spawn: bool = False
    axis_length_m: float = 0.05

    def __post_init__(self) -> None:
        if not self.axis_length_m > 0:
            raise ConfigError(f"axis length: expected a positive length in metres, got {self.axis_length_m}")


@dataclass
class ViewResult:
    """What ``view_log`` wrote: the .rrd, its recording id, and messages drawn and skipped per topic."""

    rrd_path: Path
    recording_id: str
    drawn: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        return {
            "rrd": str(self.rrd_path),
            "recording_id": self.recording_id,
            "drawn": self.drawn,
            "skipped": self.skipped,
        }


def default_rrd_path(log_path: Path) -> Path:
    """``demo.mcap`` -> ``demo.rrd`` in the same folder."""
    return log_path.with_suffix(".rrd")


def recording_id_for(log_path: Path) -> str:
    """A recording id fixed by the log's content (a UUID derived from its SHA-256)."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"mftool:{file_sha256(log_path)}"))


def view_log(
    log_path: str | os.PathLike[str], config: ViewConfig = ViewConfig(), *, progress: Progress = no_progress
) -> ViewResult:
    """Draw every message of the log at ``log_path`` into a rerun recording saved as an .rrd file; ``progress``
    wraps the messages as they are drawn (a progress bar).

    The .rrd is written to a temporary file beside it and renamed when complete. Raises ``LogError`` for an
    unreadable log and ``InputError`` for an unusable output path or a viewer that cannot start.
    """
    log_path = Path(log_path)
    out = Path(config.out_path) if config.out_path is not None else default_rrd_path(log_path)
    viewer = _viewer_executable() if config.spawn else None
    with LogReader(log_path) as reader:
        if out.resolve() == log_path.resolve():
            raise InputError(f"{out}: the output would overwrite the input log; choose another -o")
        if not out.parent.is_dir():
            raise InputError(f"{out.parent}: output folder does not exist")
        result = ViewResult(out, recording_id_for(log_path))
        # rerun's file sink creates the file (with the umask's permissions); one name per process
        tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
        rec = _recording(result.recording_id, tmp, viewer)
        try:
            try:
                _draw_all(rec, reader, config, result, progress)
                _flush(rec, viewer)
            finally:
                rec.disconnect()  # closes the file sink: the .rrd footer is written
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    return result


def _flush(rec: rr.RecordingStream, viewer: str | None) -> None:
    try:
        rec.flush()
    except RuntimeError as exc:
        if viewer is None:
            raise
        raise InputError(f"--spawn: lost the rerun viewer {viewer}: {str(exc).splitlines()[0]}") from None


def _recording(recording_id: str, path: Path, viewer: str | None) -> rr.RecordingStream:
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    if viewer is None:
        rec.set_sinks(rr.FileSink(path))
        return rec
    try:
        rr.spawn(port=VIEWER_PORT, connect=False, executable_path=viewer, recording=rec)
    except RuntimeError as exc:
        raise InputError(f"cannot start the rerun viewer {viewer}: {str(exc).splitlines()[0]}") from None
    rec.set_sinks(rr.FileSink(path), rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"))
    return rec


def _viewer_executable() -> str:
    """The rerun viewer to spawn; an InputError when none is installed or there is no display to show it on."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise InputError(
            "--spawn: no display to open the rerun viewer on (DISPLAY and WAYLAND_DISPLAY unset)"
        )
    beside = Path(sys.executable).parent / "rerun"
    found = str(beside) if beside.exists() else shutil.which("rerun")
    if found is None:
        raise InputError("--spawn: no rerun viewer found (install rerun-sdk, which provides `rerun`)")
    return found


def _draw_all(
    rec: rr.RecordingStream, reader: LogReader, config: ViewConfig, result: ViewResult, progress: Progress
) -> None:
    counts = reader.message_counts()
    has_extrinsics = "/camera/extrinsics" in counts
    view = Scene(rec, str(reader.path), config.axis_length_m)
    if has_extrinsics:
        first = next(reader.iter_messages("/camera/extrinsics"))
        view.T_world_from_camera = convert.from_frame_transform(first.proto)
    # world axes: base frame z up, or the camera's own (OpenCV) axes when the world is the camera frame
    world_xyz = rr.ViewCoordinates.RIGHT_HAND_Z_UP if has_extrinsics else rr.ViewCoordinates.RDF
    static_logged: set[str] = set()
    t0: int | None = None
    last_t: int | None = None
    frame = -1
    for msg in progress(
        reader.iter_messages(), desc=f"drawing {reader.path.name}", total=sum(counts.values())
    ):
        t0 = msg.log_time_ns if t0 is None else t0
        if msg.log_time_ns != last_t:
            frame, last_t = frame + 1, msg.log_time_ns
        draw = drawer_for(msg.topic, msg.schema_name)
        if draw is None:
            result.skipped[msg.topic] = result.skipped.get(msg.topic, 0) + 1
            continue
        for entity, archetype in _static_content(draw, world_xyz):
            if entity not in static_logged:
                rec.log(entity, archetype, static=True)
                static_logged.add(entity)
        rec.set_time("frame", sequence=frame)
        rec.set_time("time", duration=np.timedelta64(msg.log_time_ns - t0, "ns"))
        draw(view, msg)
        result.drawn[msg.topic] = result.drawn.get(msg.topic, 0) + 1


def _static_content(draw: Drawer, world_xyz: rr.ViewCoordinates) -> list[tuple[str, rr.AsComponents]]:
    """What must be logged once, statically, before ``draw`` first runs: world axes, the mask classes."""
    content: list[tuple[str, rr.AsComponents]] = []
    if draw not in FLAT_DRAWERS:
        content.append(("world", world_xyz))
    if draw in (camera.mask, extract.tool_mask):
        content.append((camera.MASKS, camera.MASK_ANNOTATIONS))
    return content
