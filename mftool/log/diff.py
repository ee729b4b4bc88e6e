"""Compare two logs channel by channel, numbers within tolerances (``mftool diff``).

Messages are paired by their order on each channel. Decoded protobuf fields are walked recursively: numbers
compare within ``atol + rtol * |b|``, strings, bools, enums and bytes exactly, repeated fields by length and then
element-wise. Images are decoded and summarised instead. One tolerance holds for every channel unless a channel
is given its own (``topic_tolerances``: e.g. depth in millimetres within 1, everything else as given).
Provenance and other metadata differences are reported but never make two logs unequal.
"""

from __future__ import annotations

import itertools
import os
from collections import deque
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message as ProtoMessage

from mftool.errors import InputError, LogError
from mftool.log.convert import decode_image
from mftool.log.export import IMAGE_SCHEMAS, without_field
from mftool.log.info import Progress, format_table, no_progress
from mftool.log.reader import LogReader, Message

_NUMBER_TYPES = {
    FieldDescriptor.TYPE_DOUBLE,
    FieldDescriptor.TYPE_FLOAT,
    FieldDescriptor.TYPE_INT32,
    FieldDescriptor.TYPE_INT64,
    FieldDescriptor.TYPE_UINT32,
    FieldDescriptor.TYPE_UINT64,
    FieldDescriptor.TYPE_SINT32,
    FieldDescriptor.TYPE_SINT64,
    FieldDescriptor.TYPE_FIXED32,
    FieldDescriptor.TYPE_FIXED64,
    FieldDescriptor.TYPE_SFIXED32,
    FieldDescriptor.TYPE_SFIXED64,
}


@dataclass(frozen=True)
class Tolerance:
    """``|a - b| <= atol + rtol * |b|`` passes; both in the field's own units."""

    atol: float = 1e-6
    rtol: float = 0.0

    def __post_init__(self) -> None:
        if not (self.atol >= 0 and self.rtol >= 0):
            raise InputError(f"tolerances must be >= 0, got atol={self.atol}, rtol={self.rtol}")

    def allows(self, delta: float, b: float) -> bool:
        """Whether ``delta = |a - b|`` is within tolerance of the reference value ``b``."""
        return delta <= self.atol + self.rtol * abs(b)


@dataclass
class ImageDiff:
    """Decoded image comparison over all paired image messages of a channel."""

    shape_a: list[int] | None = None
    shape_b: list[int] | None = None
    dtype_a: str = ""
    dtype_b: str = ""
    max_abs_pixel_diff: float = 0.0
    fraction_pixels_differing: float = 0.0
    _differing: int = 0
    _pixels: int = 0

    def add(self, a: np.ndarray, b: np.ndarray, tol: Tolerance) -> bool:
        """Fold one pair in; True when it is equal within ``tol``."""
        if self.shape_a is None:
            self.shape_a, self.shape_b = list(a.shape), list(b.shape)
            self.dtype_a, self.dtype_b = str(a.dtype), str(b.dtype)
        if a.shape != b.shape:
            self.shape_a, self.shape_b = list(a.shape), list(b.shape)
            return False
        self._pixels += a.shape[0] * a.shape[1]
        if a.dtype == b.dtype and np.array_equal(a, b):  # the common case: 0.1 ms instead of 13 ms at 640x480
            return True
        wide = np.float64 if "f" in (a.dtype.kind, b.dtype.kind) else np.int64
        wa, wb = a.astype(wide), b.astype(wide)
        delta = np.abs(wa - wb)
        bad = delta > (tol.atol + tol.rtol * np.abs(wb) if tol.rtol else tol.atol)
        per_pixel = bad.reshape(bad.shape[0], bad.shape[1], -1).any(axis=2)
        self.max_abs_pixel_diff = max(self.max_abs_pixel_diff, float(delta.max(initial=0)))
        self._differing += int(per_pixel.sum())
        self.fraction_pixels_differing = self._differing / self._pixels if self._pixels else 0.0
        return not bad.any() and a.dtype == b.dtype

    def to_dict(self) -> dict[str, Any]:
        return {k: v for k, v in asdict(self).items() if not k.startswith("_")}


@dataclass
class ChannelDiff:
    """How one topic differs. ``first_path`` reads ``[message index].field.sub[element]``."""

    topic: str
    count_a: int = 0
    count_b: int = 0
    schema_a: str = ""
    schema_b: str = ""
    log_times_differing: int = 0
    first_log_time_index: int | None = None
    messages_differing: int = 0
    max_abs_diff: float = 0.0
    first_path: str | None = None
    first_detail: str | None = None
    image: ImageDiff | None = None

    @property
    def equal(self) -> bool:
        return (
            self.count_a == self.count_b
            and self.schema_a == self.schema_b
            and self.log_times_differing == 0
            and self.messages_differing == 0
        )

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k != "image"}
        out["image"] = None if self.image is None else self.image.to_dict()
        out["equal"] = self.equal
        return out


@dataclass
class LogDiff:
    """The comparison of log ``a`` with log ``b``; ``equal`` ignores metadata and provenance."""

    a: str
    b: str
    tolerance: Tolerance
    channels: list[ChannelDiff] = field(default_factory=list)
    metadata_differences: list[str] = field(default_factory=list)
    topic_tolerances: dict[str, Tolerance] = field(default_factory=dict)

    def tolerance_of(self, topic: str) -> Tolerance:
        """The tolerance that holds on ``topic``: its own, or the one for every channel."""
        return self.topic_tolerances.get(topic, self.tolerance)

    @property
    def equal(self) -> bool:
        return all(c.equal for c in self.channels)

    def to_dict(self) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "atol": self.tolerance.atol,
            "rtol": self.tolerance.rtol,
            "topic_tolerances": {t: asdict(tol) for t, tol in sorted(self.topic_tolerances.items())},
            "equal": self.equal,
            "channels": [c.to_dict() for c in self.channels],
            "metadata_differences": self.metadata_differences,
        }

    def format_text(self) -> str:
        rows = []
        for c in self.channels:
            counts = f"{c.count_a}" if c.count_a == c.count_b else f"{c.count_a} vs {c.count_b}"
            where = c.first_path or ("log times" if c.log_times_differing else "")
            if not (c.count_a and c.count_b):
                where = "only in b" if c.count_b else "only in a" if c.count_a else where
            elif c.schema_a != c.schema_b:
                where = f"schema {c.schema_a} vs {c.schema_b}"
            rows.append(
                (
                    c.topic,
                    "equal" if c.equal else "DIFFERS",
                    counts,
                    c.log_times_differing,
                    c.messages_differing,
                    f"{c.max_abs_diff:.3g}",
                    where or "-",
                )
            )
        headers = ("topic", "verdict", "messages", "log times", "msgs differing", "max |diff|", "first path")
        lines = [format_table(headers, rows)]
        for c in self.channels:
            if c.image is not None and c.image.shape_a is not None:
                im = c.image
                lines.append(
                    f"{c.topic}: image {im.shape_a} {im.dtype_a} vs {im.shape_b} {im.dtype_b}, "
                    f"max |pixel diff| {im.max_abs_pixel_diff:g}, "
                    f"{100 * im.fraction_pixels_differing:.3f} % of pixels differ"
                )
            if c.first_detail:
                lines.append(f"{c.topic}: first difference {c.first_path}: {c.first_detail}")
        for m in self.metadata_differences:
            lines.append(f"metadata (does not affect equality): {m}")
        tol = f"atol {self.tolerance.atol:g}, rtol {self.tolerance.rtol:g}"
        for topic, t in sorted(self.topic_tolerances.items()):
            tol += f"; {topic}: atol {t.atol:g}, rtol {t.rtol:g}"
        lines.append(f"logs are {'equal' if self.equal else 'different'} within {tol}")
        return "\n".join(lines)


@dataclass
class _FieldDiff:
    """The first differing path of one message pair, and the largest numeric difference in it."""

    max_abs: float = 0.0
    path: str | None = None
    detail: str | None = None

    def differ(self, path: str, detail: str) -> None:
        if self.path is None:
            self.path, self.detail = path, detail


def _compare_value(fd: FieldDescriptor, a: Any, b: Any, path: str, tol: Tolerance, out: _FieldDiff) -> None:
    if fd.type == FieldDescriptor.TYPE_MESSAGE:
        _compare_message(a, b, path, tol, out)
    elif fd.type in _NUMBER_TYPES:
        # ints subtract exactly (a float would lose nanoseconds beyond 2**53); NaN equals only NaN; equal
        # infinities are equal (their difference is NaN)
        if a == b:
            return
        delta = abs(a - b)
        if delta != delta:
            if a == a or b == b:
                out.max_abs = float("inf")
                out.differ(path, f"{a!r} vs {b!r}")
            return
        out.max_abs = max(out.max_abs, float(delta))
        if not tol.allows(delta, b):
            out.differ(path, f"{a!r} vs {b!r} (|diff| {float(delta):.3g})")
    elif a != b:
        shown = f"{len(a)} vs {len(b)} bytes" if isinstance(a, bytes) else f"{a!r} vs {b!r}"
        out.differ(path, shown)


def _compare_message(a: ProtoMessage, b: ProtoMessage, path: str, tol: Tolerance, out: _FieldDiff) -> None:
    for fd in a.DESCRIPTOR.fields:
        name = f"{path}.{fd.name}"
        va, vb = getattr(a, fd.name), getattr(b, fd.name)
        if fd.message_type is not None and fd.message_type.GetOptions().map_entry:
            value_fd = fd.message_type.fields_by_name["value"]
            if sorted(va) != sorted(vb):
                out.differ(name, f"keys {sorted(va)} vs {sorted(vb)}")
                continue
            for key in sorted(va):
                _compare_value(value_fd, va[key], vb[key], f"{name}[{key!r}]", tol, out)
        elif fd.is_repeated:
            if len(va) != len(vb):
                out.differ(name, f"length {len(va)} vs {len(vb)}")
                continue
            for i, (ea, eb) in enumerate(zip(va, vb, strict=True)):
                _compare_value(fd, ea, eb, f"{name}[{i}]", tol, out)
        else:
            _compare_value(fd, va, vb, name, tol, out)


def _compare_pair(cd: ChannelDiff, index: int, a: Message, b: Message, tol: Tolerance) -> None:
    if a.log_time_ns != b.log_time_ns:
        cd.log_times_differing += 1
        if cd.first_log_time_index is None:
            cd.first_log_time_index = index
    both_images = a.schema_name in IMAGE_SCHEMAS and b.schema_name in IMAGE_SCHEMAS
    if a.schema_name != b.schema_name and not both_images:
        return
    out = _FieldDiff()
    pa, pb = a.proto, b.proto
    if both_images:  # a RawImage and a CompressedImage of the same frame compare by their pixels too
        if cd.image is None:
            cd.image = ImageDiff()
        images_equal = cd.image.add(decode_image(pa), decode_image(pb), tol)
        out.max_abs = cd.image.max_abs_pixel_diff
        if not images_equal:
            out.differ(f"[{index}].data", "decoded pixels differ (see the image summary)")
        pa, pb = without_field(pa, "data"), without_field(pb, "data")
    if a.schema_name == b.schema_name:
        _compare_message(pa, pb, f"[{index}]", tol, out)
    cd.max_abs_diff = max(cd.max_abs_diff, out.max_abs)
    if out.path is not None:
        cd.messages_differing += 1
        if cd.first_path is None:
            cd.first_path, cd.first_detail = out.path, out.detail


def _metadata_differences(a: LogReader, b: LogReader) -> list[str]:
    ma, mb = a.metadata(), b.metadata()
    notes = []
    for name in sorted(set(ma) | set(mb)):
        if name not in ma or name not in mb:
            notes.append(f"record {name!r} only in {'b' if name not in ma else 'a'}")
            continue
        for key in sorted(set(ma[name]) | set(mb[name])):
            va, vb = ma[name].get(key), mb[name].get(key)
            if va != vb:
                notes.append(f"{name}.{key}: {va!r} vs {vb!r}")
    return notes


def _interleave(a: Iterator[Message], b: Iterator[Message]) -> Iterator[tuple[str, Message]]:
    for ma, mb in itertools.zip_longest(a, b):
        if ma is not None:
            yield "a", ma
        if mb is not None:
            yield "b", mb


def diff_logs(
    a: str | os.PathLike[str],
    b: str | os.PathLike[str],
    *,
    tolerance: Tolerance | None = None,
    topic_tolerances: dict[str, Tolerance] | None = None,
    progress: Progress = no_progress,
) -> LogDiff:
    """Compare log ``a`` with log ``b`` (paths); a LogError when either cannot be read. ``tolerance`` holds
    on every channel but those named in ``topic_tolerances`` (topic -> its own tolerance).

    Both logs are read once, side by side, and messages wait in a per-topic queue until their partner
    arrives, so logs with the same layout compare in bounded memory.
    """
    result = LogDiff(str(a), str(b), tolerance or Tolerance(), topic_tolerances=dict(topic_tolerances or {}))
    with LogReader(Path(a)) as ra, LogReader(Path(b)) as rb:
        queues: dict[str, dict[str, deque[Message]]] = {}
        diffs: dict[str, ChannelDiff] = {}
        stream = _interleave(ra.iter_messages(), rb.iter_messages())
        for side, msg in progress(stream, desc="comparing"):
            cd = diffs.setdefault(msg.topic, ChannelDiff(msg.topic))
            q = queues.setdefault(msg.topic, {"a": deque(), "b": deque()})
            if side == "a":
                cd.count_a += 1
                cd.schema_a = cd.schema_a or msg.schema_name
            else:
                cd.count_b += 1
                cd.schema_b = cd.schema_b or msg.schema_name
            q[side].append(msg)
            if q["a"] and q["b"]:
                index = min(cd.count_a, cd.count_b) - 1
                try:
                    _compare_pair(
                        cd, index, q["a"].popleft(), q["b"].popleft(), result.tolerance_of(msg.topic)
                    )
                except LogError as exc:
                    raise LogError(f"{a} / {b}", f"message {index}: {exc}", channel=msg.topic) from None
        for topic in sorted(set(ra.topics()) | set(rb.topics())):
            diffs.setdefault(topic, ChannelDiff(topic))
        result.channels = [diffs[t] for t in sorted(diffs)]
        result.metadata_differences = _metadata_differences(ra, rb)
    return result
