"""Decoded messages as JSON lines, for scripts and jq (``mftool export json``).

One line per message: ``{"topic", "log_time_ns", "schema", "message"}``, the message as
``google.protobuf.json_format.MessageToDict`` gives it (proto field names, zero values included). Pixel data is
summarised, never dumped: images get an ``"image"`` entry in place of ``data``, object masks a pixel count in
place of ``mask``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from google.protobuf.json_format import MessageToDict
from google.protobuf.message import Message as ProtoMessage

from mftool.errors import InputError
from mftool.log.convert import decode_image
from mftool.log.info import Progress, no_progress
from mftool.log.reader import LogReader, Message

#: Schemas whose pixels are summarised (and in mftool diff decoded and compared) rather than dumped.
IMAGE_SCHEMAS = ("foxglove.RawImage", "foxglove.CompressedImage")
MASK_SCHEMA = "mftool.ObjectMask"


def _to_dict(proto: ProtoMessage) -> dict[str, Any]:
    return MessageToDict(proto, preserving_proto_field_name=True, always_print_fields_with_no_presence=True)


def without_field(proto: ProtoMessage, field_name: str) -> ProtoMessage:
    """A copy of ``proto`` with ``field_name`` cleared (the pixels of an image, the bytes of a mask)."""
    copy = type(proto)()
    copy.CopyFrom(proto)
    copy.ClearField(field_name)
    return copy


def image_summary(msg: Message) -> dict[str, Any]:
    """``{"width", "height", "encoding" or "format", "bytes"}`` of a RawImage or CompressedImage."""
    proto = msg.proto
    if msg.schema_name == "foxglove.RawImage":
        return {
            "width": proto.width,
            "height": proto.height,
            "encoding": proto.encoding,
            "bytes": len(proto.data),
        }
    arr = decode_image(proto)
    return {"width": arr.shape[1], "height": arr.shape[0], "format": proto.format, "bytes": len(proto.data)}


def message_record(msg: Message) -> dict[str, Any]:
    """The JSON-ready record of one decoded message."""
    if msg.schema_name in IMAGE_SCHEMAS:
        body = _to_dict(without_field(msg.proto, "data"))
        body.pop("data", None)
        body["image"] = image_summary(msg)
    elif msg.schema_name == MASK_SCHEMA:
        body = _to_dict(without_field(msg.proto, "mask"))
        mask = msg.proto.mask
        body["mask"] = {"bytes": len(mask), "object_pixels": len(mask) - mask.count(0)}
    else:
        body = _to_dict(msg.proto)
    return {"topic": msg.topic, "log_time_ns": msg.log_time_ns, "schema": msg.schema_name, "message": body}


def iter_records(
    reader: LogReader, topics: Sequence[str] | None = None, *, progress: Progress = no_progress
) -> Iterator[dict[str, Any]]:
    """Records of the messages on ``topics`` (all when None), in log-time order.

    A topic the log does not have is an InputError that lists the topics it has.
    """
    if topics:
        present = reader.topics()
        missing = [t for t in topics if t not in present]
        if missing:
            raise InputError(
                f"{reader.path}: no channel {', '.join(missing)}; the log has {', '.join(present)}"
            )
    total = None
    summary = reader.summary
    if not topics and summary is not None and summary.statistics is not None:
        total = summary.statistics.message_count
    wanted = list(topics) if topics else None
    for msg in progress(reader.iter_messages(wanted), desc=f"exporting {reader.path.name}", total=total):
        yield message_record(msg)


def export_json(
    path: str | os.PathLike[str],
    out: TextIO,
    topics: Sequence[str] | None = None,
    *,
    progress: Progress = no_progress,
) -> dict[str, int]:
    """Write one JSON line per message of ``path`` to ``out``; return the messages written per topic."""
    counts: dict[str, int] = {}
    with LogReader(path) as reader:
        for record in iter_records(reader, topics, progress=progress):
            out.write(json.dumps(record, sort_keys=True) + "\n")
            counts[record["topic"]] = counts.get(record["topic"], 0) + 1
    return dict(sorted(counts.items()))


def export_json_file(
    path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    topics: Sequence[str] | None = None,
    *,
    progress: Progress = no_progress,
) -> dict[str, int]:
    """Like export_json into the file ``out_path``, written atomically (temporary file, then rename)."""
    src, dst = Path(path), Path(out_path)
    if dst.exists() and src.exists() and dst.resolve() == src.resolve():
        raise InputError(f"{dst}: the output would overwrite the input log")
    if not dst.parent.exists():
        raise InputError(f"{dst.parent}: output folder does not exist")
    tmp = dst.parent / f".{dst.name}.{os.getpid()}.tmp"
    try:
        with tmp.open("x", encoding="utf-8") as out:
            counts = export_json(src, out, topics, progress=progress)
        os.replace(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return counts
