"""Helpers for the log-layer tests: tiny logs written in tmp_path, and an independent look at their chunks."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message as ProtoMessage
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from mftool.log import convert
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.task_pb2 import Task
from mftool.log.writer import LogWriter, Provenance

FRAME_NS = 33_000_000
N_FRAMES = 24
#: Random pixels do not compress, so 24 frames of 160x120 RGB (1.4 MB) fill one 1 MiB chunk and start a second.
IMAGE_SHAPE = (120, 160, 3)


def populate(msg: ProtoMessage, seed: int = 1, depth: int = 0) -> ProtoMessage:
    """Set every field of ``msg`` (repeated ones to two elements) to a value derived from ``seed``.

    Numbers are multiples of 0.25, exact in float32, so a round trip must give them back unchanged.
    """
    for i, fd in enumerate(msg.DESCRIPTOR.fields):
        k = seed + i
        if fd.type == FieldDescriptor.TYPE_MESSAGE:
            if depth >= 4:
                continue
            if fd.is_repeated:
                for j in range(2):
                    populate(getattr(msg, fd.name).add(), k + j, depth + 1)
            else:
                populate(getattr(msg, fd.name), k, depth + 1)
            continue
        values = [_scalar(fd, k + j) for j in range(2)]
        if fd.is_repeated:
            getattr(msg, fd.name).extend(values)
        else:
            setattr(msg, fd.name, values[0])
    return msg


def _scalar(fd: FieldDescriptor, k: int) -> object:
    if fd.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
        return 0.25 * k - 1.5
    if fd.type == FieldDescriptor.TYPE_BOOL:
        return k % 2 == 1
    if fd.type == FieldDescriptor.TYPE_STRING:
        return f"{fd.name}-{k}"
    if fd.type == FieldDescriptor.TYPE_BYTES:
        return bytes(range(k % 7, k % 7 + 5))
    if fd.type == FieldDescriptor.TYPE_ENUM:
        return fd.enum_type.values[-1].number
    if fd.full_name == "google.protobuf.Timestamp.nanos":
        return k * 1000
    return k


def write_sample_log(
    path: Path, *, seed: int = 0, keypoint_shift: float = 0.0, stage: str = "test"
) -> dict[str, int]:
    """A multi-chunk log: a task, images, keypoints and masks per frame, and provenance. Returns the counts.

    ``keypoint_shift`` (m) moves p_func of frame 5 only; ``stage`` changes only the provenance record.
    """
    rng = np.random.default_rng(seed)
    with LogWriter(path, provenance=Provenance(stage, {"seed": seed})) as w:
        w.write("/task", Task(text="pour water", tool="mug", target="bowl", functions=["pour"]), 0)
        for i in range(N_FRAMES):
            t = i * FRAME_NS
            img = rng.integers(0, 256, IMAGE_SHAPE, dtype=np.uint8)
            w.write("/camera/color", convert.raw_image(img, "rgb8", t), t)
            p = rng.normal(size=3) + keypoint_shift * (i == 5)
            kp = FunctionalKeypoints(timestamp=convert.stamp(t), frame_id="target", frame_index=i)
            kp.p_func.CopyFrom(convert.vec3(p))
            w.write("/extract/keypoints", kp, t)
            if i % 6 == 0:
                mask = np.zeros((4, 5), np.uint8)
                mask[1:3, 1:4] = 1
                w.write(
                    "/masks",
                    ObjectMask(frame_index=i, role="tool", width=5, height=4, mask=mask.tobytes()),
                    t,
                )
    return {"/camera/color": N_FRAMES, "/extract/keypoints": N_FRAMES, "/masks": 4, "/task": 1}


@dataclass(frozen=True)
class ChunkSpan:
    """Where one chunk lies in the file and how many messages per topic it holds (read with mcap directly)."""

    start: int
    end: int
    data_start: int
    counts: dict[str, int]


def chunk_spans(path: Path) -> list[ChunkSpan]:
    """The chunks of an intact log, found with mcap's own StreamReader (independent of mftool.log.doctor)."""
    spans, channels = [], {}
    with path.open("rb") as f:
        offset = 8
        for record in StreamReader(f, emit_chunks=True).records:
            end = f.tell()
            if isinstance(record, Chunk):
                counts: dict[str, int] = {}
                for rec in breakup_chunk(record, validate_crc=True):
                    if isinstance(rec, Channel):
                        channels[rec.id] = rec.topic
                    elif isinstance(rec, Message):
                        counts[channels[rec.channel_id]] = counts.get(channels[rec.channel_id], 0) + 1
                header = 9 + 8 + 8 + 8 + 4 + 4 + len(record.compression) + 8
                spans.append(ChunkSpan(offset, end, offset + header, counts))
            offset = end
    return spans


def add_counts(*parts: dict[str, int]) -> dict[str, int]:
    out: dict[str, int] = {}
    for part in parts:
        for topic, n in part.items():
            out[topic] = out.get(topic, 0) + n
    return dict(sorted(out.items()))


def run_cli(*commands: Sequence[str]) -> list[subprocess.CompletedProcess[str]]:
    """Run ``python -m mftool.cli.main ARGS`` for each command, side by side in fresh processes, as a user's
    shell would; the results come back in order."""
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "mftool.cli.main", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for args in commands
    ]
    results = []
    for args, proc in zip(commands, procs, strict=True):
        out, err = proc.communicate(timeout=120)
        results.append(subprocess.CompletedProcess(args, proc.returncode, out, err))
    return results
