"""The align stage's channel adapter: a transfer log in (what `mftool transfer` writes), an align log out
(every input channel carried, plus /align/function_keyframe, /align/candidates and /align/backend_answers).

Reads /transfer/keypoints (K_R^0, frame 0), /transfer/points, /transfer/target_frame, /camera/calibration,
/task, and the demo's /extract/function_plan, /extract/function_frames and (where present) /extract/points;
never /gt/.
The step aligned is the demo plan's first step of the scene task's first function (the plan's first step
when /task names none). Writes atomically: a failure leaves no output file.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

from mftool.errors import InputError, LogError
from mftool.functions import canonical_function
from mftool.log import convert
from mftool.log._generated.alignment_pb2 import AlignmentCandidate, FunctionKeyframe
from mftool.log.channels import TARGET
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.stages.align.stage import AlignConfig, AlignInputs, Alignment, align

NEEDED = (
    ("/transfer/keypoints", "K_R^0, the test tool's keypoints"),
    ("/transfer/points", "the scene's tool and target points"),
    ("/transfer/target_frame", "the scene's target frame"),
    ("/camera/calibration", "the camera's intrinsics"),
    ("/extract/function_plan", "the demo's keyframes (t_f)"),
    ("/extract/function_frames", "the demo's function frames Pi_H^t"),
)


@dataclass(frozen=True)
class AlignSummary:
    """What `mftool align` prints: the step, how many candidates were tried, which was accepted and its
    verdict, the target's symmetry and Pi_func's origin (target frame, m)."""

    output: str
    function: str
    t_f: int
    candidates: int
    accepted: int
    valid: bool
    verdict: str
    symmetry: str
    pi_func_origin: list[float]


def _frame_at(reader: LogReader, topic: str, index: int):
    """The first message of ``topic`` for frame ``index`` (a reader Message)."""
    for m in reader.iter_messages(topic):
        if m.proto.frame_index == index:
            return m
    raise LogError(reader.path, f"no message for frame {index}", channel=topic)


def _clouds(reader: LogReader, topic: str) -> list:
    """The tool's and the target's points (each (P, 3)) of a role cloud on ``topic``."""
    try:
        clouds = convert.from_role_cloud(next(reader.iter_messages(topic)).proto)
    except LogError as exc:
        raise LogError(reader.path, str(exc).split(": ", 1)[-1], channel=topic) from None
    if len(clouds) < 2:
        raise LogError(reader.path, "no target points (role 1)", channel=topic)
    return clouds


def _step(reader: LogReader):
    steps = list(next(reader.iter_messages("/extract/function_plan")).proto.steps)
    if not steps:
        raise LogError(reader.path, "the demo's function plan has no step", channel="/extract/function_plan")
    wanted = []
    if "/task" in reader.topics():
        task = next(reader.iter_messages("/task")).proto
        wanted = [f for f in (canonical_function(w) for w in task.functions) if f]
    if not wanted:
        return steps[0]
    for s in steps:
        if s.function == wanted[0]:
            return s
    have = ", ".join(s.function for s in steps)
    raise LogError(
        reader.path,
        f"the task asks to {wanted[0]} but the demo's plan has {have}",
        channel="/extract/function_plan",
    )


def read_inputs(reader: LogReader) -> tuple[AlignInputs, int]:
    """The :class:`AlignInputs` of a transfer log, and the log time (ns) its outputs are written at."""
    topics = set(reader.topics())
    for topic, what in NEEDED:
        if topic not in topics:
            raise LogError(
                reader.path, f"channel missing; align needs {what} (run mftool transfer)", channel=topic
            )
    step = _step(reader)
    kp_msg = _frame_at(reader, "/transfer/keypoints", 0)
    kp = kp_msg.proto
    points = _clouds(reader, "/transfer/points")
    demo_target = _clouds(reader, "/extract/points")[1] if "/extract/points" in reader.topics() else None
    cal = next(reader.iter_messages("/camera/calibration")).proto
    inputs = AlignInputs(
        function=step.function,
        t_f=int(step.t_f),
        q_func=convert.from_vec3(kp.p_func),
        q_grasp=convert.from_vec3(kp.p_grasp),
        q_center=convert.from_vec3(kp.p_center),
        pi_demo=convert.from_function_frame(_frame_at(reader, "/extract/function_frames", step.t_f).proto),
        pi_demo0=convert.from_function_frame(_frame_at(reader, "/extract/function_frames", 0).proto),
        tool_points=points[0],
        target_points=points[1],
        K=convert.camera(cal),
        image_size=(int(cal.width), int(cal.height)),
        T_cam_from_target=convert.from_frame_transform(
            next(reader.iter_messages("/transfer/target_frame")).proto
        ),
        demo_target_points=demo_target,
    )
    return inputs, kp_msg.log_time_ns


def _write(writer: LogWriter, result: Alignment, t_ns: int, evaluator: str) -> None:
    stamp = convert.stamp(t_ns)
    for c in result.candidates:
        writer.write(
            "/align/candidates",
            AlignmentCandidate(
                timestamp=stamp,
                index=c.index,
                primitive=c.primitive,
                frame=convert.function_frame_msg(c.frame, t_ns, result.t_f, TARGET),
                valid=c.verdict.valid,
                verdict=c.verdict.reason,
                blamed_primitive=c.verdict.blamed,
                score=c.verdict.score,
                evaluator=evaluator,
            ),
            t_ns,
        )
    writer.write(
        "/align/function_keyframe",
        FunctionKeyframe(
            timestamp=stamp,
            frame_id=TARGET,
            pi_func=convert.function_frame_msg(result.pi_func, t_ns, result.t_f, TARGET),
            pi_init=convert.function_frame_msg(result.pi_init, t_ns, 0, TARGET),
            accepted_candidate=result.accepted,
            t_f=result.t_f,
        ),
        t_ns,
    )
    for step, backend, request, answer in result.answers:
        record = convert.backend_answer(step, backend, request, answer, t_ns)
        writer.write("/align/backend_answers", record, t_ns)


def symmetry_words(order: int) -> str:
    """A symmetry order in words: 0 "of revolution", 1 "none", k "k-fold"."""
    return {0: "of revolution", 1: "none"}.get(order, f"{order}-fold")


def run_align(
    log_path: str | os.PathLike[str], out_path: str | os.PathLike[str], config: AlignConfig | None = None
) -> AlignSummary:
    """Read the transfer log at ``log_path``, run :func:`align`, write the align log to ``out_path``."""
    config = config or AlignConfig()
    log_path, out_path = Path(log_path), Path(out_path)
    if log_path.resolve() == out_path.resolve():
        raise InputError(f"{out_path}: the output would overwrite the input; give another -o")
    with LogReader(log_path) as reader:
        inputs, t_ns = read_inputs(reader)
        result = align(inputs, config)
        params = {**asdict(config), "function": result.function, "t_f": result.t_f}
        prov = Provenance(stage="align", params=params, inputs={log_path.name: file_sha256(log_path)})
        with LogWriter(out_path, provenance=prov) as writer:
            for raw in reader.iter_raw([t for t in reader.topics() if not t.startswith("/align/")]):
                writer.copy(raw)
            _write(writer, result, t_ns, config.evaluator)
    accepted = result.candidates[result.accepted]
    return AlignSummary(
        output=str(out_path),
        function=result.function,
        t_f=result.t_f,
        candidates=len(result.candidates),
        accepted=result.accepted,
        valid=result.valid,
        verdict=accepted.verdict.reason,
        symmetry=symmetry_words(result.order),
        pi_func_origin=[float(x) for x in result.pi_func.origin],
    )


__all__ = ["AlignSummary", "read_inputs", "run_align", "symmetry_words"]
