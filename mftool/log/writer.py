"""Atomic, deterministic MCAP writing of registry channels, with a provenance metadata record."""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from google.protobuf.message import Message as ProtoMessage
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

import mftool
from mftool.errors import InputError, LogError
from mftool.log.channels import channel_for

if TYPE_CHECKING:  # reader imports this module
    from mftool.log.reader import RawMessage

PROFILE = "mftool"
PROVENANCE = "mftool.provenance"
RECORD_WALL_TIME_ENV = "MFTOOL_RECORD_WALL_TIME"


@dataclass
class Provenance:
    """What made a log: the stage, the resolved parameters and content hashes of its inputs.

    ``wall_time_s`` (seconds from opening the writer to closing it) is recorded only when the environment sets
    ``MFTOOL_RECORD_WALL_TIME=1``: it differs run to run, and by default the same inputs and parameters must
    give byte-identical output.
    """

    stage: str
    params: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, str] = field(default_factory=dict)
    history: list[dict[str, str]] = field(default_factory=list)
    wall_time_s: float | None = None

    def to_record(self) -> dict[str, str]:
        record = {
            "stage": self.stage,
            "mftool_version": mftool.__version__,
            "params": json.dumps(self.params, sort_keys=True, default=str),
            "inputs": json.dumps(self.inputs, sort_keys=True),
            "history": json.dumps(self.history, sort_keys=True),
        }
        if self.wall_time_s is not None:
            record["wall_time_s"] = f"{self.wall_time_s:.3f}"
        return record


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class LogWriter:
    """Write registry channels to ``path`` atomically: a temporary file in the same folder, renamed on success.

    An exception inside the ``with`` block removes the temporary file and leaves ``path`` untouched. Time
    stamps are always explicit, so the same calls give byte-identical files.
    """

    def __init__(self, path: str | os.PathLike[str], *, provenance: Provenance | None = None) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"{self.path}: is a folder; give an output file name ending in .mcap")
        if not self.path.parent.exists():
            raise InputError(f"{self.path.parent}: output folder does not exist")
        self.provenance = provenance
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        self._tmp = Path(tmp)
        self._stream = os.fdopen(fd, "wb")
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
        self._writer.start(profile=PROFILE, library=f"mftool/{mftool.__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._closed = False
        self._t_open = time.perf_counter()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def _schema_id(self, name: str, data: bytes, encoding: str = "protobuf") -> int:
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(name=name, encoding=encoding, data=data)
        return self._schemas[name]

    def _channel_id(
        self,
        topic: str,
        schema_name: str,
        schema_data: bytes,
        metadata: dict[str, str],
        encodings: tuple[str, str] = ("protobuf", "protobuf"),
    ) -> int:
        key = f"{topic}\0{schema_name}"
        if key not in self._channels:
            schema_id = self._schema_id(schema_name, schema_data, encodings[0])
            self._channels[key] = self._writer.register_channel(
                topic=topic, message_encoding=encodings[1], schema_id=schema_id, metadata=metadata
            )
        return self._channels[key]

    def write(self, topic: str, message: ProtoMessage, log_time_ns: int) -> None:
        """Write one message on a registry topic at ``log_time_ns`` (integer nanoseconds)."""
        channel = channel_for(topic)
        if not isinstance(message, channel.types):
            raise LogError(
                self.path,
                f"expected {' or '.join(channel.schema_names)}, got {message.DESCRIPTOR.full_name}",
                channel=topic,
            )
        self.write_message(
            topic, message, log_time_ns, metadata={"frame_id": channel.frame_id, "units": channel.units}
        )

    def write_message(
        self, topic: str, message: ProtoMessage, log_time_ns: int, *, metadata: dict[str, str]
    ) -> None:
        """Write one protobuf message on any topic, registry or not, with the schema of its own class (the
        FileDescriptorSet ``mcap_protobuf`` builds); ``metadata`` is the channel's, used when the topic first
        appears. ``write`` checks a registry topic and comes here; ``mftool export foxglove`` writes the
        derived drawing channels, which are not mftool's contract, with it."""
        name = message.DESCRIPTOR.full_name
        if f"{topic}\0{name}" not in self._channels:
            data = build_file_descriptor_set(type(message)).SerializeToString(deterministic=True)
        else:
            data, metadata = b"", {}
        self.write_raw(
            topic, name, data, metadata, message.SerializeToString(deterministic=True), log_time_ns
        )

    def write_raw(
        self,
        topic: str,
        schema_name: str,
        schema_data: bytes,
        metadata: dict[str, str],
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        *,
        schema_encoding: str = "protobuf",
        message_encoding: str = "protobuf",
    ) -> None:
        """Write already-encoded bytes (used to carry input channels through a stage unchanged, and by
        ``doctor --recover``, which passes other encodings such as ros2msg/cdr through as they were)."""
        encodings = (schema_encoding, message_encoding)
        channel_id = self._channel_id(topic, schema_name, schema_data, metadata, encodings)
        seq = self._sequence.get(channel_id, 0)
        self._sequence[channel_id] = seq + 1
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        self._writer.add_message(
            channel_id, log_time=log_time_ns, data=data, publish_time=publish, sequence=seq
        )

    def copy(self, raw: RawMessage) -> None:
        """Write a message read with ``LogReader.iter_raw`` unchanged: its schema, channel metadata, encodings,
        bytes and times (how a stage carries its input's channels along)."""
        schema = raw.schema
        self.write_raw(
            raw.channel.topic,
            schema.name if schema else "",
            schema.data if schema else b"",
            dict(raw.channel.metadata),
            raw.data,
            raw.log_time_ns,
            raw.publish_time_ns,
            schema_encoding=schema.encoding if schema else "protobuf",
            message_encoding=raw.channel.message_encoding,
        )

    def add_metadata(self, name: str, record: dict[str, str]) -> None:
        """Write a metadata record (``doctor --recover`` carries surviving records over with this)."""
        self._writer.add_metadata(name, dict(record))

    def close(self) -> None:
        """Finish the log (summary, indexes, provenance) and move it into place."""
        if self._closed:
            return
        try:
            if self.provenance is not None:
                if os.environ.get(RECORD_WALL_TIME_ENV) == "1":
                    self.provenance.wall_time_s = time.perf_counter() - self._t_open
                self._writer.add_metadata(PROVENANCE, self.provenance.to_record())
            self._writer.finish()
            self._stream.close()
            # mkstemp makes the file readable by its owner only; give the log the usual umask permissions.
            os.chmod(self._tmp, 0o666 & ~_umask())
            os.replace(self._tmp, self.path)
        except BaseException:
            self.abort()
            raise
        self._closed = True

    def abort(self) -> None:
        """Drop everything written so far; ``path`` is left as it was."""
        if self._closed:
            return
        self._stream.close()
        self._tmp.unlink(missing_ok=True)
        self._closed = True
