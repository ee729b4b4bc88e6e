"""What a log holds (``mftool info``) and what the registry promises (``mftool channels``)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from mftool.errors import LogError
from mftool.log.channels import CHANNELS, markdown_table
from mftool.log.reader import RECOVER_HINT, LogReader, data_crc
from mftool.log.writer import PROVENANCE

T = TypeVar("T")
#: A progress-bar wrapper, called as ``progress(items, desc=..., total=...)`` (mftool.cli._common.progress).
Progress = Callable[..., Iterable[Any]]

CHANNELS_DOC_INTRO = """\
# Channels

Every topic mftool reads or writes, with its message type, frame, units and the stage that writes it. Messages
are protobuf (Foxglove schemas where one fits, `mftool.*` from `schemas/mftool/*.proto` otherwise); every log
carries the schemas it uses, so it decodes without mftool installed. `/gt/...` topics are ground truth from the
simulator, read only by `mftool.sim` and `mftool.eval`.

This file is generated from `mftool/log/channels.py`: regenerate it with
`mftool channels --markdown > docs/channels.md`.

"""


def no_progress(items: Iterable[T], **_: Any) -> Iterable[T]:
    """The default ``progress`` wrapper: no bar."""
    return items


def channels_document() -> str:
    """The text of docs/channels.md: a short introduction and the registry table."""
    return CHANNELS_DOC_INTRO + markdown_table()


def registry_rows() -> list[dict[str, Any]]:
    """The registry as plain dicts (``mftool channels --json``)."""
    return [
        {
            "topic": c.topic,
            "schemas": list(c.schema_names),
            "frame_id": c.frame_id,
            "units": c.units,
            "writer": c.writer,
            "description": c.description,
            "ground_truth": c.is_ground_truth,
        }
        for c in CHANNELS
    ]


def format_table(headers: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """An aligned plain-text table: columns padded to their widest cell, two spaces apart."""
    cells = [[str(h) for h in headers], *[[str(c) for c in row] for row in rows]]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def format_fields(pairs: Sequence[tuple[str, str]], *, indent: str = "") -> str:
    """``name  value`` lines with the values aligned."""
    width = max(len(k) for k, _ in pairs)
    return "\n".join(f"{indent}{k.ljust(width)}  {v}" for k, v in pairs)


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log; ``frame_id`` and ``units`` come from the channel's metadata."""

    topic: str
    schema: str
    encoding: str
    message_count: int
    frame_id: str
    units: str


@dataclass(frozen=True)
class SchemaInfo:
    name: str
    encoding: str
    size_bytes: int


@dataclass
class LogInfo:
    """A summary of one log. Times are integer nanoseconds; ``None`` when the log has no messages."""

    path: str
    size_bytes: int
    compression: list[str]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    channels: list[ChannelInfo] = field(default_factory=list)
    schemas: list[SchemaInfo] = field(default_factory=list)
    metadata: list[str] = field(default_factory=list)
    provenance: dict[str, Any] | None = None

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["duration_s"] = self.duration_s
        return out

    def format_text(self) -> str:
        """The human report: file facts, then an aligned table of channels, schemas and provenance."""
        span = "-" if self.start_ns is None else f"{self.start_ns} .. {self.end_ns} ns"
        head = [
            ("file", self.path),
            ("size", f"{self.size_bytes} bytes ({self.size_bytes / 2**20:.2f} MiB)"),
            ("compression", ", ".join(self.compression) or "unknown (no chunk index)"),
            ("messages", str(self.message_count)),
            ("time range", span),
            ("duration", f"{self.duration_s:.3f} s"),
        ]
        parts = [format_fields(head), ""]
        rows = [
            (c.topic, c.schema, c.encoding, c.message_count, c.frame_id or "-", c.units or "-")
            for c in self.channels
        ]
        parts += [format_table(("topic", "schema", "encoding", "messages", "frame_id", "units"), rows), ""]
        schema_rows = [(s.name, s.encoding, s.size_bytes) for s in self.schemas]
        parts += [format_table(("schema", "encoding", "bytes"), schema_rows), ""]
        if self.provenance is None:
            parts.append("provenance  none (not written by mftool)")
        else:
            prov = [(k, _short(v)) for k, v in sorted(self.provenance.items())]
            parts.append(format_table(("provenance", "value"), prov))
        others = [m for m in self.metadata if m != PROVENANCE]
        if others:
            parts += ["", "other metadata  " + ", ".join(others)]
        return "\n".join(parts)


def _short(value: Any, limit: int = 100) -> str:
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def log_info(path: str | os.PathLike[str], *, progress: Progress = no_progress) -> LogInfo:
    """Describe the log at ``path``.

    Every message is read once (chunk CRCs are checked on the way), so counts and the time range are what the
    file really holds; a damaged file raises a one-line LogError.
    """
    path = Path(path)
    with LogReader(path) as reader:
        summary = reader.summary
        total = None
        if summary is not None and summary.statistics is not None:
            total = summary.statistics.message_count
        counts: dict[tuple[str, int], int] = {}
        channel_records = {}
        schema_records = {}
        start = end = None
        for raw in progress(reader.iter_raw(), desc=f"reading {path.name}", total=total):
            key = (raw.channel.topic, raw.channel.id)
            counts[key] = counts.get(key, 0) + 1
            channel_records[key] = raw.channel
            if raw.schema is not None:
                schema_records[raw.schema.id] = raw.schema
            start = raw.log_time_ns if start is None else min(start, raw.log_time_ns)
            end = raw.log_time_ns if end is None else max(end, raw.log_time_ns)
        if summary is not None:
            for channel in summary.channels.values():
                channel_records.setdefault((channel.topic, channel.id), channel)
            schema_records.update(summary.schemas)
        channels = []
        for key, ch in sorted(channel_records.items()):
            schema = schema_records.get(ch.schema_id)
            channels.append(
                ChannelInfo(
                    topic=ch.topic,
                    schema=schema.name if schema is not None else "",
                    encoding=ch.message_encoding,
                    message_count=counts.get(key, 0),
                    frame_id=ch.metadata.get("frame_id", ""),
                    units=ch.metadata.get("units", ""),
                )
            )
        crcs = data_crc(path)
        if crcs is not None and crcs[0] != crcs[1]:
            raise LogError(
                path,
                "corrupt: data section CRC mismatch (damage outside the message data: a record header or "
                f"index); {RECOVER_HINT}",
            )
        compression = sorted({ci.compression or "none" for ci in summary.chunk_indexes}) if summary else []
        return LogInfo(
            path=str(path),
            size_bytes=path.stat().st_size,
            compression=compression,
            message_count=sum(counts.values()),
            start_ns=start,
            end_ns=end,
            channels=channels,
            schemas=[
                SchemaInfo(s.name, s.encoding, len(s.data))
                for s in sorted(schema_records.values(), key=lambda s: s.name)
            ],
            metadata=sorted(reader.metadata()),
            provenance=reader.provenance(),
        )
