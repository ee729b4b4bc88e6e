"""``mftool export foxglove``: a copy of a log with the channels Foxglove's 3D panel draws, derived from it.

Every channel of the input is copied unchanged (the typed mftool channels stay the source of truth); after each
message that has a 3-D picture come its drawings (:mod:`mftool.viz.foxglove_scene`) on ``/foxglove/...``
channels, at the same log time, each channel's metadata naming the topic it is ``derived_from``. Their schemas
are the Foxglove schemas package's own, so Foxglove needs nothing of mftool to draw them. The
input's ``/foxglove/...`` channels, from an earlier export, are dropped and derived anew.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from google.protobuf.message import DecodeError

from mftool.errors import ConfigError, InputError, LogError
from mftool.log.channels import KNOWN_TYPES
from mftool.log.info import Progress, no_progress
from mftool.log.reader import LogReader, Message, RawMessage, file_sha256
from mftool.log.writer import PROVENANCE, LogWriter, Provenance
from mftool.viz.foxglove_scene import DRAWERS, PREFIX, derive

#: Length of drawn pose and function-frame axes unless told otherwise (m), as in ``mftool view``.
AXIS_LENGTH_M = 0.05


@dataclass
class FoxgloveExport:
    """What :func:`export_foxglove` wrote: messages copied per input topic, derived per new topic, and the
    input's earlier ``/foxglove/...`` messages dropped per topic."""

    output: str
    copied: dict[str, int] = field(default_factory=dict)
    derived: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return {
            "output": self.output,
            "copied": self.copied,
            "derived": self.derived,
            "dropped": self.dropped,
        }

    def format_text(self) -> str:
        lines = [
            f"{self.output}: {sum(self.copied.values())} messages copied from {len(self.copied)} channels, "
            f"{sum(self.derived.values())} derived on {len(self.derived)} Foxglove channels"
        ]
        lines += [f"  {topic}: {n}" for topic, n in self.derived.items()]
        lines += [
            f"  dropped {topic}: {n} messages of an earlier export" for topic, n in self.dropped.items()
        ]
        return "\n".join(lines)


def _decode(path: Path, raw: RawMessage) -> Message | None:
    """``raw`` decoded when its kind has a drawer, else None."""
    schema = raw.schema
    if schema is None or schema.encoding != "protobuf" or raw.channel.message_encoding != "protobuf":
        return None
    if schema.name not in DRAWERS:
        return None
    try:
        proto = KNOWN_TYPES[schema.name].FromString(raw.data)
    except DecodeError as exc:
        raise LogError(
            path, f"corrupt message: protobuf decoding failed ({exc})", channel=raw.channel.topic
        ) from None
    return Message(raw.channel.topic, raw.log_time_ns, raw.publish_time_ns, schema.name, proto)


def export_foxglove(
    path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    axis_length_m: float = AXIS_LENGTH_M,
    progress: Progress = no_progress,
) -> FoxgloveExport:
    """Copy the log at ``path`` to ``out_path`` (written atomically) with its Foxglove drawings.

    The input's metadata records are carried over; the provenance record names this export, its parameters and
    the input's hash, with the input's own provenance as history. Raises ``LogError`` for an unreadable log,
    ``InputError`` for an unusable output path and ``ConfigError`` for a non-positive axis length.
    """
    if not axis_length_m > 0:
        raise ConfigError(f"axis length: expected a positive length in metres, got {axis_length_m}")
    src, dst = Path(path), Path(out_path)
    if dst.exists() and src.exists() and dst.resolve() == src.resolve():
        raise InputError(f"{dst}: the output would overwrite the input log; choose another -o")
    result = FoxgloveExport(str(dst))
    with LogReader(src) as reader:
        metadata = reader.metadata()
        provenance = Provenance(
            stage="export foxglove",
            params={"axis_length_m": axis_length_m},
            inputs={src.name: file_sha256(src)},
            history=[metadata[PROVENANCE]] if PROVENANCE in metadata else [],
        )
        summary = reader.summary
        total = summary.statistics.message_count if summary and summary.statistics else None
        with LogWriter(dst, provenance=provenance) as writer:
            for raw in progress(reader.iter_raw(), desc=f"exporting {src.name}", total=total):
                topic = raw.channel.topic
                if topic.startswith(f"{PREFIX}/"):
                    result.dropped[topic] = result.dropped.get(topic, 0) + 1
                    continue
                writer.copy(raw)
                result.copied[topic] = result.copied.get(topic, 0) + 1
                msg = _decode(src, raw)
                try:
                    drawings = derive(msg, axis_length_m) if msg else []
                except ValueError as exc:
                    raise LogError(src, f"cannot draw: {exc}", channel=topic) from None
                for derived_topic, drawing in drawings:
                    writer.write_message(
                        derived_topic, drawing, raw.log_time_ns, metadata={"derived_from": topic}
                    )
                    result.derived[derived_topic] = result.derived.get(derived_topic, 0) + 1
            for name, record in metadata.items():
                if name != PROVENANCE:
                    writer.add_metadata(name, record)
    result.copied, result.derived = dict(sorted(result.copied.items())), dict(sorted(result.derived.items()))
    return result
