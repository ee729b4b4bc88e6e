"""Walk a possibly damaged log record by record (shared by ``mftool doctor`` and ``doctor --recover``).

The walk reads the file once with ``mcap.stream_reader.StreamReader``, taking chunks apart here so that a chunk
whose CRC fails is skipped, not fatal, and stops cleanly at the first record that is cut off or unreadable.
Offsets are bytes from the start of the file.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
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
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.summary import Summary

from mftool.log.info import Progress, no_progress
from mftool.log.reader import CORRUPT_DATA_ERRORS, MAGIC, read_footer, summary_crc

#: Called for every complete message with its Schema (None for schemaless channels) and Channel records.
OnMessage = Callable[[Schema | None, Channel, Message], None]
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


def _records(path: Path, scan: Scan, summary: Summary | None) -> Iterator[tuple[int, McapRecord]]:
    """(offset, record) for every complete top-level record; a problem is noted where the walk stops.

    When a record is damaged but the summary is intact, the chunks and metadata records the summary indexes
    after that point are still read, each at its indexed offset.
    """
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
                break
            end = f.tell()
            declared = _declared_end(peek, offset)
            if declared is not None and declared > scan.size:
                scan.problems.append(Problem(_cut_reason(peek, offset, scan.size, None), offset))
                break
            yield offset, record
            offset = end
        if summary is not None and scan.footer is None:
            yield from _indexed_from(f, summary, offset, scan)


def _indexed_from(f: BinaryIO, summary: Summary, start: int, scan: Scan) -> Iterator[tuple[int, McapRecord]]:
    """The chunks and metadata records at or after ``start``, read where the summary's indexes point."""
    targets = [
        (ci.chunk_start_offset, Chunk) for ci in summary.chunk_indexes if ci.chunk_start_offset >= start
    ]
    targets += [(mi.offset, Metadata) for mi in summary.metadata_indexes if mi.offset >= start]
    if targets:
        scan.problems.append(
            Problem(f"resumed past the damage at {len(targets)} record(s) the summary indexes")
        )
        scan.statistics = summary.statistics
    for offset, kind in sorted(targets, key=lambda t: t[0]):
        f.seek(offset + 9)  # past the opcode and the record length, which is what may be damaged
        try:
            record = kind.read(ReadDataStream(f))
        except _RECORD_ERRORS as exc:
            scan.problems.append(
                Problem(f"indexed {kind.__name__} unreadable ({type(exc).__name__})", offset)
            )
            continue
        yield offset, record


def _cut_reason(peek: BinaryIO, offset: int, size: int, exc: BaseException | None) -> str:
    declared = _declared_end(peek, offset)
    if offset >= size:
        return "file ends without a footer: truncated or unfinished (writer killed before close?)"
    if declared is None or declared > size:
        need = "its length" if declared is None else f"{declared - offset} bytes"
        return f"record cut off: it needs {need} but the file ends at {size}; truncated or corrupt"
    return f"unreadable record ({type(exc).__name__}: {exc}); the rest of the file is lost"


def scan_log(path: Path, *, on_message: OnMessage | None = None, progress: Progress = no_progress) -> Scan:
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
    for offset, record in progress(_records(path, scan, summary), desc=f"scanning {path.name}"):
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
    crcs = summary_crc(path)
    if read_footer(path) is None or (crcs is not None and crcs[0] != crcs[1]):
        return None
    with path.open("rb") as f:
        try:
            return make_reader(f).get_summary()
        except _RECORD_ERRORS:
            return None


def _chunk_error(exc: BaseException) -> str:
    if isinstance(exc, CRCValidationError):
        return "CRC mismatch"
    return f"does not decompress: {type(exc).__name__}: {exc}"


def _take(scan: Scan, offset: int, record: McapRecord, on_message: OnMessage | None) -> None:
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
        scan.footer = record
