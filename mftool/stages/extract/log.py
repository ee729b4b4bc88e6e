"""The extract stage's channel adapter: a demo log in (what `mftool import` and `mftool sim demo` write), an
extract log out (the /extract/* channels of docs/channels.md, with the input's camera channels carried along).

Reads /camera/color, /camera/depth, /camera/calibration, /task, and /masks and /hand/keypoints when present;
never /gt/. Writes atomically: a failure leaves no output file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from mftool.errors import InputError, LogError
from mftool.functions import FUNCTIONS, canonical_function, functions_in_text
from mftool.log import convert
from mftool.log._generated.extract_pb2 import FunctionEvidence, ToolTrackState
from mftool.log._generated.function_frame_pb2 import FunctionFrame as FunctionFramePb
from mftool.log._generated.function_plan_pb2 import FunctionPlan, FunctionStep
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log.channels import CAMERA, TARGET
from mftool.log.convert import first_masks
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.perception.hands import Hand, from_hand_keypoints, hand_keypoints, hands_answer
from mftool.stages.extract.stage import ExtractConfig, Extraction, Frame, Progress, extract, no_progress

#: Input topics carried into the extract log unchanged (so the next stage and `mftool view` need only it).
CARRIED = ("/camera/calibration", "/camera/color", "/camera/depth", "/camera/extrinsics", "/task", "/masks")
PLAN_SOURCE = "mftool extract default: hand-tool contact and tool motion"


class LogVideo:
    """A log's RGB-D frames as a :class:`mftool.stages.extract.Video`, streamed from the file."""

    def __init__(self, reader: LogReader) -> None:
        self.reader = reader
        topics = reader.topics()
        for topic, why in (
            ("/camera/depth", "extract needs depth registered to colour"),
            ("/camera/color", "extract needs the colour video"),
            ("/camera/calibration", "extract needs the pinhole intrinsics"),
        ):
            if topic not in topics:
                raise LogError(reader.path, f"channel missing; {why}", channel=topic)
        self.K = convert.camera(next(reader.iter_messages("/camera/calibration")).proto)
        self._t_ns = [m.log_time_ns for m in reader.iter_raw(["/camera/depth"])]
        n_color = reader.message_counts().get("/camera/color", 0)
        if n_color != len(self._t_ns):
            raise LogError(
                reader.path,
                f"{n_color} colour frames but {len(self._t_ns)} depth frames",
                channel="/camera/depth",
            )
        self._has_hands = "/hand/keypoints" in topics

    def __len__(self) -> int:
        return len(self._t_ns)

    @property
    def times_ns(self) -> list[int]:
        """Each frame's log time, integer nanoseconds."""
        return list(self._t_ns)

    def times_s(self) -> np.ndarray:
        return (np.asarray(self._t_ns, dtype=np.int64) - self._t_ns[0]) / 1e9

    def has_hands(self) -> bool:
        return self._has_hands

    def _groups(self) -> Iterator[tuple[int, dict[str, object], list[Hand]]]:
        """The log's colour, depth and hand messages grouped by log time, in time order."""
        topics = ["/camera/color", "/camera/depth"] + (["/hand/keypoints"] if self._has_hands else [])
        t, group, hands = None, {}, []
        for msg in self.reader.iter_messages(topics):
            if msg.log_time_ns != t and t is not None:
                yield t, group, hands
                group, hands = {}, []
            t = msg.log_time_ns
            if msg.topic == "/hand/keypoints":
                hands.append(from_hand_keypoints(msg.proto))
            else:
                group[msg.topic] = msg
        if t is not None:
            yield t, group, hands

    def _iter(self, only: set[int] | None = None) -> Iterator[Frame]:
        """The frames in order (only those at the indices ``only``, decoding no other), in one pass."""
        index, last = 0, None if only is None else max(only, default=-1)
        for t, group, hands in self._groups():
            if last is not None and index > last:
                return
            if len(group) == 1:
                (topic,) = group
                raise LogError(
                    self.reader.path,
                    f"frame {index} at {t} ns has {topic} alone; extract needs colour and depth at the same time",
                    channel=topic,
                )
            if not group:  # hands without a frame at this time
                continue
            if only is None or index in only:
                yield self._frame(index, group["/camera/color"], group["/camera/depth"], hands)
            index += 1

    def _frame(self, index: int, color, depth, hands: list[Hand]) -> Frame:
        rgb, d = convert.decode_image(color.proto), convert.depth_m(depth.proto)
        if rgb.shape[:2] != d.shape:
            raise LogError(
                self.reader.path,
                f"frame {index}: colour {rgb.shape[1]}x{rgb.shape[0]} but depth {d.shape[1]}x{d.shape[0]}; "
                "register depth to colour first",
                channel="/camera/depth",
            )
        if rgb.ndim == 2:
            rgb = np.repeat(rgb[..., None], 3, axis=2)
        return Frame(index, color.log_time_ns, np.ascontiguousarray(rgb[..., :3]), d, tuple(hands))

    def frames(self) -> Iterator[Frame]:
        return self._iter()

    def frames_at(self, indices: Sequence[int]) -> Iterator[Frame]:
        return self._iter(only=set(indices))

    def frame(self, index: int) -> Frame:
        for f in self._iter(only={index}):
            return f
        raise InputError(f"{self.reader.path}: no frame {index}")


def task_functions(reader: LogReader, override: str | None) -> list[str]:
    """The functions to extract: ``override`` (a word such as "wipe" is accepted), else /task's functions, else
    the words of its text. A clear error when none says."""
    if override:
        f = canonical_function(override)
        if f is None:
            raise InputError(f"--function {override!r}: not a function; known: {', '.join(FUNCTIONS)}")
        return [f]
    if "/task" in reader.topics():
        task = next(reader.iter_messages("/task")).proto
        named = [canonical_function(f) for f in task.functions]
        if named and all(named):
            return [f for f in named if f]
        found = functions_in_text(task.text)
        if found:
            return found
        raise InputError(
            f"{reader.path} [/task]: {task.text!r} names no function; pass --function ({', '.join(FUNCTIONS)})"
        )
    raise InputError(f"{reader.path}: no /task channel; pass --function ({', '.join(FUNCTIONS)})")


@dataclass(frozen=True)
class ExtractSummary:
    """What `mftool extract` prints: frames, steps, how many frames were tracked and bridged."""

    output: str
    frames: int
    functions: list[str]
    steps: list[dict[str, int | float | str]]
    tracked: int
    bridged: int
    hands: str
    masks: str


def run_extract(
    log_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    config: ExtractConfig | None = None,
    *,
    function: str | None = None,
    progress: Progress = no_progress,
) -> ExtractSummary:
    """Read the demo at ``log_path``, run :func:`extract`, write the extract log to ``out_path``."""
    config = config or ExtractConfig()
    log_path, out_path = Path(log_path), Path(out_path)
    if log_path.resolve() == out_path.resolve():
        raise InputError(f"{out_path}: the output would overwrite the input; give another -o")
    with LogReader(log_path) as reader:
        functions = task_functions(reader, function)
        masks0 = first_masks(reader)
        video = LogVideo(reader)
        result = extract(video, functions, masks0, config, progress=progress)
        prov = Provenance(
            stage="extract",
            params={**asdict(config), "functions": list(result.functions)},
            inputs={log_path.name: file_sha256(log_path)},
        )
        with LogWriter(out_path, provenance=prov) as writer:
            topics = set(reader.topics())
            carried = [t for t in CARRIED if t in topics]
            if not result.hands_estimated and "/hand/keypoints" in topics:
                carried.append("/hand/keypoints")
            for raw in reader.iter_raw(carried):
                writer.copy(raw)
            _write(writer, result, video, config.hand_backend)
    bridged = sum(s.status == "bridged" for s in result.track)
    return ExtractSummary(
        output=str(out_path),
        frames=len(result.track),
        functions=list(result.functions),
        steps=[asdict(s) for s in result.plan],
        tracked=len(result.track) - bridged,
        bridged=bridged,
        hands=_hands_said(result, config),
        masks="from /masks" if masks0 and {"tool", "target"} <= set(masks0) else "from depth",
    )


def _hands_said(result: Extraction, config: ExtractConfig) -> str:
    if result.hands_estimated:
        found = sum(bool(h) for h in result.hands)
        return f"estimated by {config.hand_backend} (found in {found} of {len(result.hands)} frames)"
    if any(result.hands):
        return "from the log"
    return "none (the grasp comes from the foreground touching the tool)"


def _write(writer: LogWriter, result: Extraction, video: LogVideo, hand_backend: str) -> None:
    t_ns = video.times_ns
    t0 = t_ns[0]
    writer.write(
        "/extract/target_frame", convert.frame_transform(result.T_cam_from_target, CAMERA, TARGET, t0), t0
    )
    writer.write(
        "/extract/points", convert.role_cloud([result.tool_points0, result.target_points], TARGET, t0), t0
    )
    plan = FunctionPlan(timestamp=convert.stamp(t0), source=PLAN_SOURCE)
    for s in result.plan:
        plan.steps.append(
            FunctionStep(
                function=s.function, t_0=s.t_0, t_g=s.t_g, t_f=s.t_f, t_end=s.t_end, confidence=s.confidence
            )
        )
    writer.write("/extract/function_plan", plan, t0)
    ev, kp, fr = result.evidence, result.keypoints, result.frames
    for i, (t, step) in enumerate(zip(t_ns, result.track, strict=True)):
        stamp = convert.stamp(t)
        writer.write(
            "/extract/tool_pose",
            PoseInFrame(timestamp=stamp, frame_id=TARGET, pose=convert.fox_pose(result.M[i])),
            t,
        )
        writer.write(
            "/extract/track",
            ToolTrackState(
                timestamp=stamp,
                frame_index=i,
                status=step.status,
                inliers=int(step.inliers),
                inlier_ratio=float(step.inlier_ratio),
                rmse_m=float(step.rmse_m),
                fitness=float(step.fitness),
                note=step.note,
            ),
            t,
        )
        writer.write("/extract/tool_masks", convert.object_mask(step.mask, "tool", i, t, "extract"), t)
        writer.write(
            "/extract/evidence",
            FunctionEvidence(
                timestamp=stamp,
                frame_index=i,
                hand_tool_m=float(ev.hand_tool_m[i]),
                tool_speed_mps=float(ev.tool_speed_mps[i]),
                tool_target_m=float(ev.tool_target_m[i]),
                tilt_deg=float(ev.tilt_deg[i]),
                tool_height_m=float(ev.tool_height_m[i]),
            ),
            t,
        )
        writer.write(
            "/extract/keypoints",
            FunctionalKeypoints(
                timestamp=stamp,
                frame_id=TARGET,
                frame_index=i,
                p_func=convert.vec3(result.p_func[i]),
                p_grasp=convert.vec3(result.p_grasp[i]),
                p_center=convert.vec3(result.p_center[i]),
                confidence_func=kp["p_func"].confidence,
                confidence_grasp=kp["p_grasp"].confidence,
                confidence_center=kp["p_center"].confidence,
                source_func=kp["p_func"].source,
                source_grasp=kp["p_grasp"].source,
                source_center=kp["p_center"].source,
            ),
            t,
        )
        writer.write(
            "/extract/function_frames",
            FunctionFramePb(
                timestamp=stamp,
                frame_id=TARGET,
                frame_index=i,
                origin=convert.vec3(fr.origin[i]),
                v=convert.vec3(fr.v[i]),
                u=convert.vec3(fr.u[i]),
                n=convert.vec3(fr.n[i]),
                normal_source=result.normal_source[i],
            ),
            t,
        )
        if result.hands_estimated:
            for hand in result.hands[i]:
                writer.write("/hand/keypoints", hand_keypoints(hand, t_ns=t, frame_index=i), t)
            answer = hands_answer(result.hand_answers[i], t_ns=t, frame_index=i, backend=hand_backend)
            writer.write("/extract/backend_answers", answer, t)
    for step, backend, request, answer in result.backend_answers:
        record = convert.backend_answer(step, backend, request, answer, t0)
        writer.write("/extract/backend_answers", record, t0)
