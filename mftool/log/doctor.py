"""Diagnose a damaged log (``mftool doctor``); mftool.log.recover salvages one with the same walk.

The walk reads the file once, record by record, with ``mcap.stream_reader.StreamReader`` (chunks are taken
apart here, so a chunk whose CRC fails is skipped, not fatal), and stops cleanly at the first record that is cut
off or unreadable. Offsets are bytes from the start of the file.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import (
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders
from mcap_ros2.decoder import DecoderFactory as Ros2Decoders

from mftool.errors import InputError, LogError
from mftool.log.info import Progress, format_table, no_progress
from mftool.log.reader import CORRUPT_DATA_ERRORS, MAGIC, summary_crc

_RECORD_ERRORS = (McapError, ValueError, struct.error, EOFError, UnicodeDecodeError, *CORRUPT_DATA_ERRORS)


@dataclass(frozen=True)
class Problem:
    """One thing wrong with the file; ``offset`` is where the damaged record starts, when known."""

    what: str
    offset: int | None = None

    def __str__(self) -> str:
        return self.what if self.offset is None else f"offset {self.offset}: {self.what}"


@dataclass
class Scan:
    """What one pass over the records found."""

    size: int
    problems: list[Problem] = field(default_factory=list)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)
    lost: dict[int, int] = field(default_factory=dict)
    orphans: dict[int, int] = field(default_factory=dict)
    chunks: int = 0
    damaged_chunks: int = 0
    magic: bool = True
    header: bool = False
    data_end_offset: int | None = None
    data_end: DataEnd | None = None
    footer_offset: int | None = None
    footer: Footer | None = None
    statistics: Statistics | None = None

    def topic(self, channel_id: int) -> str:
        ch = self.channels.get(channel_id)
        return ch.topic if ch is not None else f"<channel {channel_id}>"

    def by_topic(self, counts: dict[int, int]) -> dict[str, int]:
        out: dict[str, int] = {}
        for cid, n in counts.items():
            out[self.topic(cid)] = out.get(self.topic(cid), 0) + n
        return dict(sorted(out.items()))


def _declared_end(f: BinaryIO, offset: int) -> int | None:
    """Where the record starting at ``offset`` says it ends, or None when its opcode and length are cut."""
    f.seek(offset)
    head = f.read(9)
    if len(head) < 9:
        return None
    return offset + 9 + struct.unpack("<BQ", head)[1]


def _records(path: Path, scan: Scan) -> Iterator[tuple[int, McapRecord]]:
    """(offset, record) for every complete top-level record; a problem is noted where the walk stops."""
    with path.open("rb") as f, path.open("rb") as peek:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            scan.magic = False
            if scan.size:
                scan.problems.append(Problem("bad magic: not an MCAP file, or its start is damaged", 0))
            return
        f.seek(0)
        records = StreamReader(f, emit_chunks=True, record_size_limit=scan.size).records
        offset = len(MAGIC)
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except _RECORD_ERRORS as exc:
                scan.problems.append(Problem(_cut_reason(peek, offset, scan.size, exc), offset))
                return
            end = f.tell()
            declared = _declared_end(peek, offset)
            if declared is not None and declared > scan.size:
                scan.problems.append(Problem(_cut_reason(peek, offset, scan.size, None), offset))
                return
            yield offset, record
            offset = end


def _cut_reason(peek: BinaryIO, offset: int, size: int, exc: BaseException | None) -> str:
    declared = _declared_end(peek, offset)
    if offset >= size:
        return "file ends without a footer: truncated or unfinished (writer killed before close?)"
    if declared is None or declared > size:
        need = "its length" if declared is None else f"{declared - offset} bytes"
        return f"record cut off: it needs {need} but the file ends at {size}; truncated or corrupt"
    return f"unreadable record ({type(exc).__name__}: {exc}); the rest of the file is lost"


def scan_log(path: Path, *, on_message: Any = None, progress: Progress = no_progress) -> Scan:
    """Walk ``path`` once; ``on_message(schema, channel, message)`` is called for every complete message.

    Chunks whose CRC fails are skipped (their messages are counted as lost from the message indexes that
    follow them); the walk stops at the first record that is cut off or unreadable.
    """
    scan = Scan(size=path.stat().st_size)
    summary = _summary(path)
    if summary is not None:
        # The summary repeats every Schema and Channel record, so messages survive a damaged first chunk.
        scan.schemas.update(summary.schemas)
        scan.channels.update(summary.channels)
    damaged_at: int | None = None
    for offset, record in progress(_records(path, scan), desc=f"scanning {path.name}"):
        if isinstance(record, Chunk):
            scan.chunks += 1
            try:
                inner = breakup_chunk(record, validate_crc=True)
            except _RECORD_ERRORS as exc:
                scan.damaged_chunks += 1
                damaged_at = offset
                scan.problems.append(Problem(f"damaged chunk skipped ({_chunk_error(exc)})", offset))
                continue
            damaged_at = None
            for rec in inner:
                _take(scan, offset, rec, on_message)
        elif isinstance(record, MessageIndex):
            if damaged_at is not None:
                scan.lost[record.channel_id] = scan.lost.get(record.channel_id, 0) + len(record.records)
        else:
            damaged_at = None
            _take(scan, offset, record, on_message)
    for cid, n in sorted(scan.orphans.items()):
        scan.problems.append(Problem(f"{n} message(s) on channel id {cid}, whose Channel record is lost"))
    return scan


def _summary(path: Path) -> Summary | None:
    """The summary section when it parses and its CRC holds, else None (the walk then finds what it can)."""
    with path.open("rb") as f:
        try:
            crcs = summary_crc(path)
            if crcs is not None and crcs[0] != crcs[1]:
                return None
            return make_reader(f).get_summary()
        except (LogError, *_RECORD_ERRORS):
            return None


def _chunk_error(exc: BaseException) -> str:
    if type(exc).__name__ == "CRCValidationError":
        return "CRC mismatch"
    return f"does not decompress: {type(exc).__name__}: {exc}"


def _take(scan: Scan, offset: int, record: McapRecord, on_message: Any) -> None:
    if isinstance(record, Header):
        scan.header = offset == len(MAGIC)
    elif isinstance(record, Schema):
        scan.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        scan.channels.setdefault(record.id, record)
    elif isinstance(record, Message):
        scan.counts[record.channel_id] = scan.counts.get(record.channel_id, 0) + 1
        channel = scan.channels.get(record.channel_id)
        if channel is None:
            scan.orphans[record.channel_id] = scan.orphans.get(record.channel_id, 0) + 1
        elif on_message is not None:
            on_message(scan.schemas.get(channel.schema_id), channel, record)
    elif isinstance(record, Metadata) and scan.data_end is None:
        scan.metadata.append(record)
    elif isinstance(record, DataEnd):
        scan.data_end, scan.data_end_offset = record, offset
    elif isinstance(record, Statistics):
        scan.statistics = record
    elif isinstance(record, Footer):
        scan.footer, scan.footer_offset = record, offset


def _crc(path: Path, start: int, stop: int) -> int:
    crc = 0
    with path.open("rb") as f:
        f.seek(start)
        left = stop - start
        while left > 0:
            block = f.read(min(left, 1 << 20))
            if not block:
                break
            crc = zlib.crc32(block, crc)
            left -= len(block)
    return crc


@dataclass
class DoctorReport:
    """The health of one log. ``healthy`` is True when ``problems`` is empty."""

    path: str
    size_bytes: int
    magic: bool
    header: bool
    footer: bool
    summary: bool
    summary_crc: str
    data_crc: str
    chunks: int
    damaged_chunks: int
    messages: dict[str, int]
    expected_messages: dict[str, int] | None
    lost_messages: dict[str, int]
    undecodable_messages: dict[str, int]
    schemas: dict[str, str]
    problems: list[Problem]

    @property
    def healthy(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["problems"] = [asdict(p) | {"text": str(p)} for p in self.problems]
        out["healthy"] = self.healthy
        return out

    def format_text(self) -> str:
        yes = {True: "ok", False: "MISSING"}
        checks = [
            ("magic", "ok" if self.magic else "BAD"),
            ("header", yes[self.header]),
            ("footer", yes[self.footer]),
            ("summary", yes[self.summary]),
            ("summary CRC", self.summary_crc),
            ("data CRC", self.data_crc),
            ("chunks", f"{self.chunks} ({self.damaged_chunks} damaged)"),
        ]
        width = max(len(k) for k, _ in checks)
        lines = [
            f"{self.path} ({self.size_bytes} bytes)",
            *(f"  {k.ljust(width)}  {v}" for k, v in checks),
            "",
        ]
        topics = sorted(set(self.messages) | set(self.expected_messages or {}) | set(self.lost_messages))
        expected = self.expected_messages or {}
        rows = [
            (
                t,
                self.messages.get(t, 0),
                expected.get(t, "-") if self.expected_messages is not None else "-",
                self.lost_messages.get(t, 0),
                self.undecodable_messages.get(t, 0),
            )
            for t in topics
        ]
        lines += [
            format_table(("topic", "readable", "in statistics", "in damaged chunks", "undecodable"), rows)
        ]
        lines.append("")
        lines += [f"  schema {name}: {verdict}" for name, verdict in sorted(self.schemas.items())]
        if self.healthy:
            lines.append("healthy")
        else:
            lines.append(f"{len(self.problems)} problem(s):")
            lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


class _Decoding:
    """Decode every complete message with the schema the file carries; count failures per topic."""

    def __init__(self) -> None:
        self._factories = (ProtobufDecoders(), Ros2Decoders())
        self._decoders: dict[int, Any] = {}
        self.verdicts: dict[str, str] = {}
        self.failed: dict[str, int] = {}
        self.problems: list[Problem] = []

    def _decoder(self, schema: Schema | None, channel: Channel) -> Any:
        if channel.id in self._decoders:
            return self._decoders[channel.id]
        label = schema.name if schema is not None else f"(no schema) on {channel.topic}"
        decode = None
        try:
            for factory in self._factories:
                decode = decode or factory.decoder_for(channel.message_encoding, schema)
        except Exception as exc:  # a damaged descriptor can fail anywhere inside protobuf or the ROS 2 parser
            self.verdicts[label] = f"NOT decodable ({type(exc).__name__}: {exc})"
            self.problems.append(Problem(f"schema {label} of {channel.topic} does not decode: {exc}"))
        else:
            verdict = "decodable" if decode else f"no decoder for encoding {channel.message_encoding!r}"
            self.verdicts.setdefault(label, verdict)
        self._decoders[channel.id] = decode
        return decode

    def __call__(self, schema: Schema | None, channel: Channel, message: Message) -> None:
        decode = self._decoder(schema, channel)
        if decode is None:
            return
        try:
            decode(message.data)
        except Exception:  # corrupt bytes raise whatever the decoder trips over
            self.failed[channel.topic] = self.failed.get(channel.topic, 0) + 1


def check_log(path: str | os.PathLike[str], *, progress: Progress = no_progress) -> DoctorReport:
    """Check magic, header, footer and summary, the summary and data CRCs, every chunk's CRC, the message
    counts against the statistics record, and that every schema and message decodes."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    decoding = _Decoding()
    scan = scan_log(path, on_message=decoding, progress=progress)
    problems = list(scan.problems) + decoding.problems
    if scan.size == 0:
        problems = [Problem("empty file (0 bytes), not an MCAP log")]
    elif scan.magic and not scan.header:
        problems.append(Problem("no Header record right after the magic", len(MAGIC)))
    data_crc = _check_data_crc(path, scan, problems)
    summary_crc = _check_summary_crc(path, scan, problems)
    expected = None
    if scan.statistics is not None:
        expected = scan.by_topic(scan.statistics.channel_message_counts)
        found = scan.by_topic(scan.counts)
        for topic in sorted(set(expected) | set(found)):
            if expected.get(topic, 0) != found.get(topic, 0):
                problems.append(
                    Problem(
                        f"{topic}: {found.get(topic, 0)} readable messages, statistics say {expected.get(topic, 0)}"
                    )
                )
    for topic, n in sorted(decoding.failed.items()):
        problems.append(Problem(f"{topic}: {n} message(s) do not decode with their schema"))
    return DoctorReport(
        path=str(path),
        size_bytes=scan.size,
        magic=scan.magic and scan.size > 0,
        header=scan.header,
        footer=scan.footer is not None,
        summary=scan.footer is not None and scan.footer.summary_start != 0,
        summary_crc=summary_crc,
        data_crc=data_crc,
        chunks=scan.chunks,
        damaged_chunks=scan.damaged_chunks,
        messages=scan.by_topic(scan.counts),
        expected_messages=expected,
        lost_messages=scan.by_topic(scan.lost),
        undecodable_messages=dict(sorted(decoding.failed.items())),
        schemas=dict(sorted(decoding.verdicts.items())),
        problems=problems,
    )


def _check_data_crc(path: Path, scan: Scan, problems: list[Problem]) -> str:
    if scan.data_end is None or scan.data_end_offset is None:
        return "missing (no DataEnd record)"
    if scan.data_end.data_section_crc == 0:
        return "not recorded"
    actual = _crc(path, 0, scan.data_end_offset)
    if actual != scan.data_end.data_section_crc:
        problems.append(
            Problem(
                f"data section CRC mismatch (recorded {scan.data_end.data_section_crc:#010x}, "
                f"computed {actual:#010x}): bytes before the summary are damaged",
                scan.data_end_offset,
            )
        )
        return "MISMATCH"
    return "ok"


def _check_summary_crc(path: Path, scan: Scan, problems: list[Problem]) -> str:
    if scan.footer is None:
        return "missing (no footer)"
    try:
        crcs = summary_crc(path)
    except LogError:
        problems.append(
            Problem("bytes after the footer: the footer is not where it must be", scan.footer_offset)
        )
        return "unreadable"
    if crcs is None:
        return "not recorded"
    if crcs[0] != crcs[1]:
        problems.append(
            Problem("summary CRC mismatch: the summary section is damaged", scan.footer.summary_start)
        )
        return "MISMATCH"
    return "ok"
