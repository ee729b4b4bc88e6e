"""Writing imported RGB-D frames, the calibration, masks and the task to a log: the part every importer shares."""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from mftool.errors import InputError
from mftool.geometry import pinhole
from mftool.ingest.annotations import MaskSpec, load_mask, mask_message, parse_task
from mftool.log.convert import calibration, raw_image
from mftool.log.writer import LogWriter, Provenance

#: Wraps the frame loop in a progress bar: called with the frames and their count, returns an iterable.
Progress = Callable[[Iterable[Any], int], Iterable[Any]]


def no_progress(items: Iterable[Any], total: int) -> Iterable[Any]:
    return items


@dataclass(frozen=True)
class Frame:
    """One paired RGB-D frame ready to write: colour and depth messages, both (width, height) in pixels.

    ``name`` says where it came from (a file stem, or a topic and stamp) for error messages.
    """

    name: str
    t_ns: int
    color: CompressedImage | RawImage
    depth: RawImage
    color_size: tuple[int, int]

    @property
    def depth_size(self) -> tuple[int, int]:
        return self.depth.width, self.depth.height


@dataclass(frozen=True)
class Skipped:
    """A frame left out of the log, and why (a missing or unmatched partner); ``position`` is its place in
    its own stream (0-based), so that consecutive skipped frames can be told as one run."""

    frame: str
    reason: str
    position: int

    def __str__(self) -> str:
        return f"{self.frame}: {self.reason}; skipped"


def skipped_lines(skipped: Sequence[Skipped]) -> list[str]:
    """One line per run of skipped frames (consecutive positions, the same reason):
    ``FIRST .. LAST (N frames): WHY; skipped``, or the frame's own line for a run of one."""
    runs: list[list[Skipped]] = []
    for s in skipped:
        last = runs[-1][-1] if runs else None
        if last is not None and last.reason == s.reason and s.position == last.position + 1:
            runs[-1].append(s)
        else:
            runs.append([s])
    return [
        str(run[0])
        if len(run) == 1
        else f"{run[0].frame} .. {run[-1].frame} ({len(run)} frames): {run[0].reason}; skipped"
        for run in runs
    ]


@dataclass
class ImportSummary:
    """What an import wrote: frame counts, image size, time span (integer nanoseconds) and the extras.

    ``rate_fps`` is the frame rate of the written frames (one over their lower median interval, so that
    dropped frames do not lower it; None for one frame) and ``rate_from`` says where their time stamps came
    from (a file, header stamps, or an assumed rate).
    """

    output: Path
    frames: int
    skipped: list[Skipped]
    width: int
    height: int
    color_format: str
    depth_encoding: str
    start_time_ns: int
    end_time_ns: int
    output_bytes: int
    rate_fps: float | None = None
    rate_from: str = ""
    source: dict[str, Any] = field(default_factory=dict)
    masks: list[dict[str, Any]] = field(default_factory=list)
    task: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "output": str(self.output),
            "frames": self.frames,
            "skipped": [{"frame": s.frame, "reason": s.reason} for s in self.skipped],
            "width": self.width,
            "height": self.height,
            "color_format": self.color_format,
            "depth_encoding": self.depth_encoding,
            "start_time_ns": self.start_time_ns,
            "end_time_ns": self.end_time_ns,
            "output_bytes": self.output_bytes,
            "rate_fps": self.rate_fps,
            "rate_from": self.rate_from,
            "source": self.source,
            "masks": self.masks,
            "task": self.task,
        }


def relative_name(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` (POSIX), or its bare name when it lies outside ``root``.

    Provenance records these, so that a log does not depend on where its inputs lie.
    """
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return path.name


def pair_by_stamp(color_ns: list[int], depth_ns: list[int], tolerance_ns: int) -> list[tuple[int, int]]:
    """Pairs (colour index, depth index) within ``tolerance_ns``: closest first, each index used once.

    Returned in colour-stamp order (ties by index).
    """
    order = sorted(range(len(depth_ns)), key=lambda j: (depth_ns[j], j))
    sorted_d = [depth_ns[j] for j in order]
    candidates = []
    for i, t in enumerate(color_ns):
        lo = bisect.bisect_left(sorted_d, t - tolerance_ns)
        hi = bisect.bisect_right(sorted_d, t + tolerance_ns)
        candidates += [(abs(sorted_d[k] - t), i, order[k]) for k in range(lo, hi)]
    used_c: set[int] = set()
    used_d: set[int] = set()
    pairs = []
    for _, i, j in sorted(candidates):
        if i not in used_c and j not in used_d:
            used_c.add(i)
            used_d.add(j)
            pairs.append((i, j))
    return sorted(pairs, key=lambda p: (color_ns[p[0]], p[0]))


def depth_image(depth: np.ndarray, units_per_m: float, t_ns: int) -> RawImage:
    """Depth (H, W) in ``units_per_m`` units -> RawImage: 16UC1 mm when it is uint16 mm, else 32FC1 metres.

    0 stays 0 (invalid).
    """
    if depth.dtype == np.uint16 and units_per_m == 1000.0:
        return raw_image(depth, "16UC1", t_ns)
    return raw_image(depth.astype(np.float32) / np.float32(units_per_m), "32FC1", t_ns)


def _rate_fps(times_ns: Sequence[int]) -> float | None:
    """Frames per second (3 decimals) from the lower median of the frame intervals; None for one frame."""
    gaps = sorted(b - a for a, b in itertools.pairwise(times_ns))
    return round(1e9 / gaps[(len(gaps) - 1) // 2], 3) if gaps else None


def _color_format(msg: CompressedImage | RawImage) -> str:
    return msg.format if isinstance(msg, CompressedImage) else msg.encoding


def write_frames(
    output: Path,
    provenance: Callable[[], Provenance],
    frames: Iterable[Frame],
    total: int,
    intrinsics: Callable[[int, int], pinhole.Intrinsics],
    *,
    masks: Sequence[MaskSpec] = (),
    task: str | None = None,
    skipped: Sequence[Skipped] = (),
    source: dict[str, Any] | None = None,
    rate_from: str = "",
    progress: Progress = no_progress,
) -> ImportSummary:
    """Write ``total`` (> 0) frames to ``output`` with /camera/calibration, /masks and /task; return the summary.

    ``provenance()`` is called after the last frame, so it can record digests of what the frames were read from.

    ``intrinsics(width, height)`` returns the camera (or K (3, 3)) for the frames' size (raising InputError
    when it does not fit). Every frame must have the first frame's size, with depth the size of colour. Masks are (height,
    width) like the frames, and their frame index counts the written frames from 0.
    """
    loaded = [(spec, load_mask(spec)) for spec in masks]
    for spec, _ in loaded:
        if spec.frame_index >= total:
            raise InputError(
                f"{spec.path}: mask frame {spec.frame_index} is past the last frame ({total - 1})"
            )
    times: list[int] = []
    first: Frame | None = None
    with LogWriter(output) as log:
        for frame in progress(frames, total):
            if frame.depth_size != frame.color_size:
                raise InputError(
                    f"frame {frame.name}: depth is {frame.depth_size[0]}x{frame.depth_size[1]}, colour is "
                    f"{frame.color_size[0]}x{frame.color_size[1]}; depth must be registered to colour"
                )
            if first is None:
                first = frame
                K = intrinsics(*frame.color_size)
                log.write("/camera/calibration", calibration(K, *frame.color_size, frame.t_ns), frame.t_ns)
                for spec, mask in loaded:
                    if mask.shape != (frame.color_size[1], frame.color_size[0]):
                        raise InputError(
                            f"{spec.path}: mask shape {mask.shape[1]}x{mask.shape[0]} differs from the frames' "
                            f"{frame.color_size[0]}x{frame.color_size[1]}"
                        )
            elif frame.color_size != first.color_size:
                raise InputError(
                    f"frame {frame.name}: size {frame.color_size[0]}x{frame.color_size[1]} differs from frame "
                    f"{first.name}'s {first.color_size[0]}x{first.color_size[1]}"
                )
            log.write("/camera/color", frame.color, frame.t_ns)
            log.write("/camera/depth", frame.depth, frame.t_ns)
            times.append(frame.t_ns)
        assert first is not None and len(times) == total, "the frame source yielded fewer frames than it said"
        mask_rows = []
        for spec, mask in loaded:
            t_ns = times[spec.frame_index]
            log.write("/masks", mask_message(spec, mask, t_ns), t_ns)
            mask_rows.append(
                {
                    "role": spec.role,
                    "frame_index": spec.frame_index,
                    "pixels": int(mask.sum()),
                    "file": spec.path.name,
                }
            )
        task_row = None
        if task is not None:
            msg = parse_task(task, times[0])
            log.write("/task", msg, times[0])
            task_row = {
                "text": msg.text,
                "tool": msg.tool,
                "target": msg.target,
                "functions": list(msg.functions),
            }
        log.provenance = provenance()
    return ImportSummary(
        output=output,
        frames=total,
        skipped=list(skipped),
        width=first.color_size[0],
        height=first.color_size[1],
        color_format=_color_format(first.color),
        depth_encoding=first.depth.encoding,
        start_time_ns=times[0],
        end_time_ns=times[-1],
        output_bytes=output.stat().st_size,
        rate_fps=_rate_fps(times),
        rate_from=rate_from,
        source=dict(source or {}),
        masks=mask_rows,
        task=task_row,
    )
