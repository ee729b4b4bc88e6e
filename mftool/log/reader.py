"""Reading MCAP logs with CRC validation, decoding protobuf channels, and one-line errors for bad files."""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import zstandard
from google.protobuf.message import DecodeError
from google.protobuf.message import Message as ProtoMessage
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel as McapChannel
from mcap.records import Schema
from mcap.summary import Summary
from mcap_protobuf.decoder import DecoderFactory

from mftool.errors import LogError
from mftool.log.channels import KNOWN_TYPES
from mftool.log.writer import PROVENANCE

MAGIC = b"\x89MCAP0\r\n"
#: What decompressing a damaged chunk raises besides McapError: zstd and lz4 errors, and a MemoryError when a
#: flipped bit turns a size field into an absurd allocation.
CORRUPT_DATA_ERRORS: tuple[type[BaseException], ...] = (zstandard.ZstdError, RuntimeError, MemoryError)
RECOVER_HINT = "run `mftool doctor --recover` to salvage the complete messages"
IMPORT_HINT = "import it first: `mftool import rosbag {path} -o LOG.mcap`"
#: The Footer record: opcode, record length, summary_start, summary_offset_start, summary_crc.
_FOOTER = struct.Struct("<BQQQI")
#: The DataEnd record: opcode, record length, data_section_crc.
_DATA_END = struct.Struct("<BQI")


@dataclass(frozen=True)
class Message:
    """One decoded message: its topic, time stamps (integer nanoseconds) and protobuf object."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    schema_name: str
    proto: ProtoMessage


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: schema and channel records plus the encoded bytes."""

    schema: Schema | None
    channel: McapChannel
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def ros_bag_kind(path: Path) -> str | None:
    """ "a ROS 1 bag", "a ROS 2 bag" or None: whether ``path`` is a raw ROS recording rather than an mftool log,
    by its first bytes (a ROS 2 MCAP file by the ``ros2`` profile in its Header record)."""
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "a ROS 2 bag"
        return "a folder of ROS 1 bags" if any(path.glob("*.bag")) else None
    with path.open("rb") as f:
        head = f.read(len(MAGIC) + 1 + 8 + 4 + 4)
    if head.startswith(b"#ROSBAG V2.0"):
        return "a ROS 1 bag"
    if head.startswith(b"SQLite format 3\0"):
        return "a ROS 2 bag (sqlite3 storage)"
    if head.startswith(MAGIC) and head[len(MAGIC)] == Opcode.HEADER and head[-8:] == b"\x04\0\0\0ros2":
        return "a ROS 2 bag"
    return None


def check_magic(path: Path) -> None:
    """Raise a one-line LogError when ``path`` is missing, empty, not MCAP, has no footer, or is a raw ROS bag
    (with the command that imports it)."""
    if not path.exists():
        raise LogError(path, "no such file")
    kind = ros_bag_kind(path)
    if kind is not None:
        raise LogError(path, f"is {kind}, not an mftool log; {IMPORT_HINT.format(path=path)}")
    if path.is_dir():
        raise LogError(path, "is a folder, not an MCAP log")
    size = path.stat().st_size
    if size == 0:
        raise LogError(path, "empty file (0 bytes), not an MCAP log")
    with path.open("rb") as f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogError(path, "not an MCAP log (bad magic bytes at the start)")
        f.seek(max(0, size - len(MAGIC)))
        if size < 2 * len(MAGIC) or f.read(len(MAGIC)) != MAGIC:
            raise LogError(path, f"truncated or unfinished (no MCAP footer); {RECOVER_HINT}")


@dataclass(frozen=True)
class FooterInfo:
    """The Footer record: where it starts, where the summary starts (0: none), and the recorded summary CRC."""

    offset: int
    summary_start: int
    summary_crc: int


def read_footer(path: Path) -> FooterInfo | None:
    """The footer of ``path``, or None when the file does not end in a Footer record and the closing magic."""
    size = path.stat().st_size
    offset = size - len(MAGIC) - _FOOTER.size
    if offset < len(MAGIC):
        return None
    with path.open("rb") as f:
        f.seek(offset)
        tail = f.read(_FOOTER.size + len(MAGIC))
    opcode, length, summary_start, _, crc = _FOOTER.unpack(tail[: _FOOTER.size])
    if opcode != Opcode.FOOTER or length != _FOOTER.size - 9 or tail[_FOOTER.size :] != MAGIC:
        return None
    return FooterInfo(offset, summary_start, crc)


def summary_crc(path: Path) -> tuple[int, int] | None:
    """(recorded, computed) CRC32 of the summary section; None when the file has no footer or records no CRC."""
    footer = read_footer(path)
    if footer is None or footer.summary_crc == 0:
        return None
    start = footer.summary_start or footer.offset
    with path.open("rb") as f:
        f.seek(start)
        # The CRC covers the summary and the footer up to (not including) its own summary_crc field.
        return footer.summary_crc, zlib.crc32(f.read(footer.offset + _FOOTER.size - 4 - start))


def crc32_range(path: Path, start: int, stop: int) -> int:
    """CRC32 of the bytes ``[start, stop)`` of ``path``, read in 1 MiB blocks."""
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


def data_crc(path: Path) -> tuple[int, int] | None:
    """(recorded, computed) CRC32 of the data section (everything before the DataEnd record, magic included);
    None when the file has no footer, no DataEnd where the footer puts it, or records no CRC."""
    footer = read_footer(path)
    if footer is None:
        return None
    at = (footer.summary_start or footer.offset) - _DATA_END.size
    with path.open("rb") as f:
        f.seek(max(0, at))
        opcode, length, recorded = _DATA_END.unpack(f.read(_DATA_END.size).ljust(_DATA_END.size, b"\0"))
    if at < len(MAGIC) or opcode != Opcode.DATA_END or length != 4 or recorded == 0:
        return None
    return recorded, crc32_range(path, 0, at)


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Content hash of a file, for provenance records."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _decoder(schema: Schema | None) -> Any:
    if schema is not None and schema.name in KNOWN_TYPES:
        return KNOWN_TYPES[schema.name].FromString
    return None


class LogReader:
    """Read an mftool (or any protobuf) MCAP log, validating CRCs.

    Every failure becomes a ``LogError`` naming the file, and the channel where one is known.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        check_magic(self.path)
        crcs = summary_crc(self.path)
        if crcs is not None and crcs[0] != crcs[1]:
            raise LogError(
                self.path, f"corrupt: summary CRC mismatch (the index at the end is damaged); {RECOVER_HINT}"
            )
        self._fallback = DecoderFactory()
        self._stream: IO[bytes] = self.path.open("rb")
        try:
            self._reader = make_reader(self._stream, validate_crcs=True)
            self._summary: Summary | None = self._guard(self._reader.get_summary)
        except BaseException:
            self._stream.close()
            raise

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stream.close()

    def _guard(self, fn: Any, channel: str | None = None) -> Any:
        try:
            return fn()
        except LogError:
            raise
        except (
            McapError,
            ValueError,
            struct.error,
            EOFError,
            KeyError,
            DecodeError,
            *CORRUPT_DATA_ERRORS,
        ) as exc:
            raise LogError(self.path, _describe(exc), channel=channel) from None

    @property
    def summary(self) -> Summary | None:
        return self._summary

    def topics(self) -> list[str]:
        """Topics present in the log, sorted."""
        if self._summary is not None:
            return sorted({c.topic for c in self._summary.channels.values()})
        return sorted({m.channel.topic for m in self.iter_raw()})

    def message_counts(self) -> dict[str, int]:
        """Messages per topic."""
        counts: dict[str, int] = {}
        if self._summary is not None and self._summary.statistics is not None:
            for cid, n in self._summary.statistics.channel_message_counts.items():
                topic = self._summary.channels[cid].topic
                counts[topic] = counts.get(topic, 0) + n
            return dict(sorted(counts.items()))
        for m in self.iter_raw():
            counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        return dict(sorted(counts.items()))

    def iter_raw(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Messages as stored, in log-time order."""
        wanted = None if topics is None else list(topics)
        it = self._guard(lambda: self._reader.iter_messages(topics=wanted))
        while True:
            item = self._guard(lambda: next(it, None))
            if item is None:
                return
            schema, channel, msg = item
            yield RawMessage(schema, channel, msg.log_time, msg.publish_time, msg.data)

    def iter_messages(self, topics: Iterable[str] | str | None = None) -> Iterator[Message]:
        """Decoded messages in log-time order; ``topics`` limits them."""
        wanted = [topics] if isinstance(topics, str) else topics
        for raw in self.iter_raw(wanted):
            decode = _decoder(raw.schema) or self._guard(
                lambda raw=raw: self._fallback.decoder_for("protobuf", raw.schema), raw.channel.topic
            )
            if decode is None:
                raise LogError(self.path, "no protobuf schema to decode with", channel=raw.channel.topic)
            proto = self._guard(lambda raw=raw, decode=decode: decode(raw.data), raw.channel.topic)
            name = raw.schema.name if raw.schema is not None else ""
            yield Message(raw.channel.topic, raw.log_time_ns, raw.publish_time_ns, name, proto)

    def read(self, topic: str) -> list[Message]:
        """All messages on ``topic``; a LogError when the log has none."""
        messages = list(self.iter_messages(topic))
        if not messages:
            raise LogError(self.path, "channel missing or empty", channel=topic)
        return messages

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records by name."""
        return {m.name: dict(m.metadata) for m in self._guard(lambda: list(self._reader.iter_metadata()))}

    def provenance(self) -> dict[str, Any] | None:
        """The provenance record, with its JSON fields decoded, or None for a log mftool did not write."""
        record = self.metadata().get(PROVENANCE)
        if record is None:
            return None
        out: dict[str, Any] = dict(record)
        for key in ("params", "inputs", "history"):
            if key in out:
                out[key] = json.loads(out[key])
        return out


def _describe(exc: BaseException) -> str:
    name = type(exc).__name__
    if isinstance(exc, CORRUPT_DATA_ERRORS):
        return f"corrupt: a chunk does not decompress ({name}: {exc}); {RECOVER_HINT}"
    if name == "CRCValidationError":
        return f"corrupt: CRC check failed ({exc}); {RECOVER_HINT}"
    if isinstance(exc, DecodeError):
        return f"corrupt message: protobuf decoding failed ({exc})"
    if isinstance(exc, (struct.error, EOFError)) or name in ("EndOfFile", "RecordLengthLimitExceeded"):
        return f"truncated or corrupt record ({name}); {RECOVER_HINT}"
    return f"unreadable MCAP ({name}: {exc}); {RECOVER_HINT}"
