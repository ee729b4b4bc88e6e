"""Reading ROS bags through the ``rosbags`` package: ROS 1 ``.bag`` files, ROS 2 bag folders (metadata.yaml
with MCAP or sqlite3 storage), and a lone ROS 2 ``.mcap`` or ``.db3`` file.

Messages are decoded with the definitions the bag carries; a ROS 2 bag without them (sqlite3 before Iron)
is decoded with the ROS 2 Humble definitions. Types are built per topic when a topic is first read, so a
topic whose definition cannot be parsed (a service event, say) does not stop the others being read.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1 import ReaderError as ReaderError1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2 import ReaderError as ReaderError2
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore

from mftool.errors import InputError

#: What reading a bag raises on a damaged or foreign file, besides the readers' own errors.
_READ_ERRORS = (
    ReaderError1,
    ReaderError2,
    SerdeError,
    TypesysError,
    ValueError,
    struct.error,
    KeyError,
    EOFError,
)
_IDL_SEPARATOR = "=" * 80 + "\n"


def bag_inputs(bag: Path) -> list[Path]:
    """The files a bag is read from: the given file, or every file of the bag folder (sorted)."""
    return [bag] if bag.is_file() else sorted(p for p in bag.iterdir() if p.is_file())


@contextmanager
def _guard(bag: Path, topic: str | None = None) -> Iterator[None]:
    try:
        yield
    except _READ_ERRORS as exc:
        where = f"{bag}" if topic is None else f"{bag} [{topic}]"
        raise InputError(f"{where}: unreadable bag ({type(exc).__name__}: {exc})") from None


class BagReader:
    """An open bag: its topics and their message types, counts, and decoded messages per topic.

    Use as a context manager; every read error becomes a one-line InputError naming the bag (and topic).
    """

    def __init__(self, bag: str | Path) -> None:
        self.path = Path(bag)
        if not self.path.exists():
            raise InputError(f"{self.path}: bag not found")
        self.ros1 = self.path.suffix == ".bag" or (
            self.path.is_dir() and not (self.path / "metadata.yaml").is_file()
        )
        if self.ros1:
            paths = sorted(self.path.glob("*.bag")) if self.path.is_dir() else [self.path]
            if not paths:
                raise InputError(
                    f"{self.path}: neither a ROS 2 bag folder (no metadata.yaml) nor a folder of ROS 1 .bag files"
                )
        elif self.path.is_file() and self.path.suffix not in (".mcap", ".db3"):
            raise InputError(
                f"{self.path}: not a ROS bag (expected a .bag, .mcap or .db3 file, or a ROS 2 bag folder)"
            )
        else:
            paths = [self.path]
        with _guard(self.path):
            self._readers: list[Any] = [Reader1(p) if self.ros1 else Reader2(p) for p in paths]
        self._store = get_typestore(Stores.EMPTY)
        self._default = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        self._ready: set[str] = set()
        #: Topic -> the (reader, connection) pairs that carry it.
        self.connections: dict[str, list[tuple[Any, Connection]]] = {}

    def __enter__(self) -> BagReader:
        opened = []
        try:
            for reader in self._readers:
                with _guard(self.path):
                    reader.open()
                opened.append(reader)
        except BaseException:
            for reader in opened:
                reader.close()
            raise
        for reader in self._readers:
            for conn in reader.connections:
                self.connections.setdefault(conn.topic, []).append((reader, conn))
        return self

    def __exit__(self, *exc: object) -> None:
        for reader in self._readers:
            reader.close()

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type (``sensor_msgs/msg/Image``: ROS 1 names are given in the ROS 2 form)."""
        return {t: conns[0][1].msgtype for t, conns in sorted(self.connections.items())}

    def count(self, topic: str) -> int:
        """The number of messages on ``topic``, from the bag's index."""
        return sum(c.msgcount for _, c in self.connections[topic])

    def _register(self, topic: str) -> None:
        """Build the message types of ``topic`` from the definition the bag carries (or the default ones)."""
        if topic in self._ready:
            return
        for _, conn in self.connections[topic]:
            fmt, text = conn.msgdef.format, conn.msgdef.data
            if fmt == MessageDefinitionFormat.MSG:
                types = get_types_from_msg(text, conn.msgtype)
            elif fmt == MessageDefinitionFormat.IDL and text.startswith(f"{_IDL_SEPARATOR}IDL: "):
                types = {}
                for part in text.split(_IDL_SEPARATOR)[1:]:
                    types |= get_types_from_idl(part.split("\n", 1)[1])
            elif fmt == MessageDefinitionFormat.IDL:
                types = get_types_from_idl(text)
            else:
                types = dict(self._default.fielddefs)
            self._store.register(types)
        self._ready.add(topic)

    def messages(self, topic: str) -> Iterator[Any]:
        """Decoded messages on ``topic``, in log-time order (file by file for a split ROS 1 recording)."""
        with _guard(self.path, topic):
            self._register(topic)
            decode = self._store.deserialize_ros1 if self.ros1 else self._store.deserialize_cdr
            for reader in self._readers:
                conns = [c for r, c in self.connections[topic] if r is reader]
                if conns:
                    for conn, _, raw in reader.messages(connections=conns):
                        yield decode(raw, conn.msgtype)
