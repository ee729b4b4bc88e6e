"""Salvage every complete message of a damaged log into a new, valid one (``mftool doctor --recover``)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Schema

from mftool.errors import InputError, LogError
from mftool.log.info import Progress, format_table, no_progress
from mftool.log.reader import file_sha256
from mftool.log.scan import Problem, scan_log
from mftool.log.writer import PROVENANCE, LogWriter, Provenance


@dataclass
class RecoveryReport:
    """What ``recover_log`` salvaged into ``output`` and what it had to leave behind."""

    input: str
    output: str
    recovered: dict[str, int]
    lost: dict[str, int]
    skipped_channels: dict[str, str]
    metadata: list[str]
    problems: list[Problem]

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["problems"] = [asdict(p) | {"text": str(p)} for p in self.problems]
        return out

    def format_text(self) -> str:
        topics = sorted(set(self.recovered) | set(self.lost))
        rows = [(t, self.recovered.get(t, 0), self.lost.get(t, 0)) for t in topics]
        lines = [
            f"recovered {sum(self.recovered.values())} messages from {self.input} into {self.output}",
            format_table(("topic", "recovered", "lost in damaged chunks"), rows),
        ]
        lines += [f"  skipped {t}: {why}" for t, why in sorted(self.skipped_channels.items())]
        lines.append("metadata kept: " + (", ".join(self.metadata) or "none"))
        if self.problems:
            lines.append("problems met (messages after a cut cannot be counted):")
            lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


def recover_log(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], *, progress: Progress = no_progress
) -> RecoveryReport:
    """Copy every complete message of ``src`` into a new, valid log at ``dst``, in file order.

    Schema, Channel and Message records are re-emitted, including those inside chunks whose CRC holds; chunks
    that fail their CRC are skipped and their messages counted as lost (from the message indexes that follow
    them). The walk stops at the first cut or unreadable record. Metadata records that survived are kept; a log
    without provenance gets one naming this recovery. Every encoding (protobuf, ROS 2 cdr, json...) is carried
    over as it was; only channels without a schema record are skipped.
    """
    src, dst = Path(src), Path(dst)
    if not src.is_file():
        raise InputError(f"{src}: no such file")
    if dst.exists() and dst.resolve() == src.resolve():
        raise InputError(f"{dst}: recovery never overwrites its input; give another output file")
    if src.stat().st_size == 0:
        raise LogError(src, "empty file (0 bytes): nothing to recover")
    recovered: dict[str, int] = {}
    skipped: dict[str, str] = {}
    with LogWriter(dst) as writer:

        def emit(schema: Schema | None, channel: Channel, message: Message) -> None:
            if schema is None:
                skipped[channel.topic] = "a channel without a schema record"
                return
            writer.write_raw(
                channel.topic,
                schema.name,
                schema.data,
                dict(channel.metadata),
                message.data,
                message.log_time,
                message.publish_time,
                schema_encoding=schema.encoding,
                message_encoding=channel.message_encoding,
            )
            recovered[channel.topic] = recovered.get(channel.topic, 0) + 1

        scan = scan_log(src, on_message=emit, progress=progress)
        if not scan.magic:
            raise LogError(src, "not an MCAP log (bad magic bytes at the start): nothing to recover")
        names = [m.name for m in scan.metadata]
        for record in scan.metadata:
            writer.add_metadata(record.name, record.metadata)
        if PROVENANCE not in names:
            writer.provenance = Provenance(stage="doctor --recover", inputs={src.name: file_sha256(src)})
    return RecoveryReport(
        input=str(src),
        output=str(dst),
        recovered=dict(sorted(recovered.items())),
        lost=scan.by_topic(scan.lost),
        skipped_channels=skipped,
        metadata=names + ([] if PROVENANCE in names else [PROVENANCE]),
        problems=scan.problems,
    )
