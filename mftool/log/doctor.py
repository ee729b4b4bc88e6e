"""Diagnose a log (``mftool doctor``): structure, CRCs, counts against the statistics, decodability."""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders
from mcap_ros2.decoder import DecoderFactory as Ros2Decoders

from mftool.errors import InputError
from mftool.log.info import Progress, format_fields, format_table, no_progress
from mftool.log.reader import MAGIC, FooterInfo, crc32_range, data_crc, read_footer, summary_crc
from mftool.log.scan import Problem, Scan, scan_log


@dataclass
class DoctorReport:
    """The health of one log. ``healthy`` is True when ``problems`` is empty; ``warnings`` say what could not
    be checked (schemas mftool cannot decode) without the file being damaged."""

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
    warnings: list[str]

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
        lines = [f"{self.path} ({self.size_bytes} bytes)", format_fields(checks, indent="  "), ""]
        topics = sorted(set(self.messages) | set(self.expected_messages or {}) | set(self.lost_messages))
        expected = self.expected_messages or {}
        rows = [
            (
                t,
                self.messages.get(t, 0),
                expected.get(t, 0) if self.expected_messages is not None else "-",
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
        lines += [f"warning: {w}" for w in self.warnings]
        if self.healthy:
            lines.append("healthy")
        else:
            lines.append(f"{len(self.problems)} problem(s):")
            lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


class _Decoding:
    """Decode every complete message with the schema the file carries; count failures per topic.

    A schema the decoders cannot parse (a ROS 2 service definition, say) is a warning, not damage: the CRCs
    say whether the file is sound. What the decoders print while they fail is kept off stderr.
    """

    def __init__(self) -> None:
        self._factories = (ProtobufDecoders(), Ros2Decoders())
        self._decoders: dict[int, Any] = {}
        self.verdicts: dict[str, str] = {}
        self.failed: dict[str, int] = {}
        self.warnings: list[str] = []

    def _decoder(self, schema: Schema | None, channel: Channel) -> Any:
        if channel.id in self._decoders:
            return self._decoders[channel.id]
        label = schema.name if schema is not None else f"(no schema) on {channel.topic}"
        decode = None
        try:
            with contextlib.redirect_stderr(io.StringIO()):  # the ROS 2 parser prints "Error with: ..."
                for factory in self._factories:
                    decode = decode or factory.decoder_for(channel.message_encoding, schema)
        except Exception as exc:  # a schema can fail anywhere inside protobuf or the ROS 2 parser
            reason = f"{type(exc).__name__}: {str(exc).strip() or 'unparsable definition'}"
            self.verdicts[label] = f"not decodable by mftool ({reason})"
            self.warnings.append(
                f"schema {label} of {channel.topic}: mftool cannot decode it ({reason}); its messages were not checked"
            )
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
    problems = list(scan.problems)
    if scan.size == 0:
        problems = [Problem("empty file (0 bytes), not an MCAP log")]
    elif scan.magic and not scan.header:
        problems.append(Problem("no Header record right after the magic", len(MAGIC)))
    footer = read_footer(path)
    data_crc = _check_data_crc(path, scan, footer, problems)
    summary_crc_verdict = _check_summary_crc(path, footer, problems)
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
        footer=footer is not None,
        summary=footer is not None and footer.summary_start != 0,
        summary_crc=summary_crc_verdict,
        data_crc=data_crc,
        chunks=scan.chunks,
        damaged_chunks=scan.damaged_chunks,
        messages=scan.by_topic(scan.counts),
        expected_messages=expected,
        lost_messages=scan.by_topic(scan.lost),
        undecodable_messages=dict(sorted(decoding.failed.items())),
        schemas=dict(sorted(decoding.verdicts.items())),
        problems=problems,
        warnings=decoding.warnings,
    )


def _check_data_crc(path: Path, scan: Scan, footer: FooterInfo | None, problems: list[Problem]) -> str:
    if footer is not None:
        crcs = data_crc(path)
    elif scan.data_end is not None and scan.data_end_offset is not None:  # cut inside the summary
        crcs = scan.data_end.data_section_crc, crc32_range(path, 0, scan.data_end_offset)
    else:
        return "missing (no DataEnd record)"
    if crcs is None or crcs[0] == 0:
        return "not recorded"
    if crcs[0] != crcs[1]:
        problems.append(
            Problem(
                f"data section CRC mismatch (recorded {crcs[0]:#010x}, computed {crcs[1]:#010x}): "
                "bytes before the summary are damaged"
            )
        )
        return "MISMATCH"
    return "ok"


def _check_summary_crc(path: Path, footer: FooterInfo | None, problems: list[Problem]) -> str:
    if footer is None:
        return "missing (no footer)"
    crcs = summary_crc(path)
    if crcs is None:
        return "not recorded"
    if crcs[0] != crcs[1]:
        problems.append(Problem("summary CRC mismatch: the summary section is damaged", footer.summary_start))
        return "MISMATCH"
    return "ok"
