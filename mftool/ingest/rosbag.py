"""``mftool import rosbag``: a ROS 2 bag with MCAP storage (folder with metadata.yaml + *.mcap, or one .mcap).

Reads sensor_msgs/msg/Image, CompressedImage and CameraInfo with the definitions embedded in the bag. Colour:
rgb8, bgr8, rgba8, bgra8, mono8 (stored as RawImage rgb8) or compressed jpeg/png (stored with the original
bytes; ``compressedDepth`` topics are not colour). Depth: 16UC1 in mm (stored as 16UC1) or 32FC1 in m
(stored as 32FC1, NaN/inf as 0).

Each colour frame is paired with the depth frame nearest to it by header stamp, within the sync tolerance;
pairs are accepted closest first and each depth frame is used at most once. Log times are the bag's colour
header stamps as they are (not shifted to start at 0); each depth message keeps its own header stamp in its
``timestamp`` field and is logged at its colour frame's time.
"""

from __future__ import annotations

import bisect
import struct
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from mftool.errors import ConfigError, InputError
from mftool.ingest.annotations import MaskSpec
from mftool.ingest.frames import (
    Frame,
    ImportSummary,
    Progress,
    Skipped,
    depth_image,
    no_progress,
    relative_name,
    write_frames,
)
from mftool.log.channels import CAMERA
from mftool.log.convert import raw_image, stamp
from mftool.log.reader import check_magic, file_sha256
from mftool.log.writer import Provenance

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
INFO = "sensor_msgs/msg/CameraInfo"
#: Raw colour encodings -> (channels, channel order to take for RGB).
COLOR_ENCODINGS = {
    "rgb8": (3, [0, 1, 2]),
    "bgr8": (3, [2, 1, 0]),
    "rgba8": (4, [0, 1, 2]),
    "bgra8": (4, [2, 1, 0]),
}
COLOR_ENCODINGS["mono8"] = (1, [0, 0, 0])
#: Depth encodings -> (dtype, depth units per metre).
DEPTH_ENCODINGS = {"16UC1": (np.uint16, 1000.0), "32FC1": (np.float32, 1.0)}


@dataclass(frozen=True)
class RosbagConfig:
    """Options of a bag import: topics (None = the only candidate), sync tolerance in milliseconds, extras."""

    color: str | None = None
    depth: str | None = None
    info: str | None = None
    sync_tolerance_ms: float = 20.0
    masks: tuple[MaskSpec, ...] = field(default_factory=tuple)
    task: str | None = None

    def __post_init__(self) -> None:
        if not self.sync_tolerance_ms >= 0:
            raise ConfigError(
                f"--sync-tolerance-ms must be >= 0 (milliseconds), got {self.sync_tolerance_ms}"
            )


def bag_files(bag: Path) -> list[Path]:
    """The .mcap files of a bag folder (sorted), or the one file given."""
    if not bag.exists():
        raise InputError(f"{bag}: bag not found")
    if bag.is_file():
        return [bag]
    files = sorted(p for p in bag.iterdir() if p.suffix == ".mcap" and p.is_file())
    if not files:
        raise InputError(
            f"{bag}: no .mcap file in the bag folder (only ROS 2 bags with MCAP storage are read)"
        )
    return files


class _Bag:
    """The bag's files opened for reading; every read error becomes an InputError naming the file."""

    def __init__(self, files: list[Path], stack: ExitStack) -> None:
        self._readers = []
        for path in files:
            check_magic(path)
            stream = stack.enter_context(path.open("rb"))
            with _guard(path):
                self._readers.append((path, make_reader(stream, decoder_factories=[DecoderFactory()])))
        self.schemas: dict[str, str] = {}
        for path, reader in self._readers:
            with _guard(path):
                summary = reader.get_summary()
                channels = (
                    [(c.topic, summary.schemas.get(c.schema_id)) for c in summary.channels.values()]
                    if summary is not None
                    else [(c.topic, s) for s, c, _ in reader.iter_messages()]
                )
            for topic, schema in channels:
                self.schemas.setdefault(topic, schema.name if schema is not None else "")

    def messages(self, topic: str) -> Iterator[Any]:
        """Decoded messages on ``topic``, file by file, in log-time order."""
        for path, reader in self._readers:
            with _guard(path, topic):
                for _, _, _, decoded in reader.iter_decoded_messages(topics=[topic]):
                    yield decoded


@contextmanager
def _guard(path: Path, topic: str | None = None) -> Iterator[None]:
    try:
        yield
    except (McapError, ValueError, struct.error, EOFError, KeyError, UnicodeDecodeError) as exc:
        where = f"{path}" if topic is None else f"{path} [{topic}]"
        raise InputError(f"{where}: unreadable bag ({type(exc).__name__}: {exc})") from None


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _kinds(bag: _Bag) -> dict[str, list[str]]:
    """Candidate topics by kind ("color", "depth", "info"); a raw Image topic's first encoding tells its kind."""
    kinds: dict[str, list[str]] = {"color": [], "depth": [], "info": []}
    for topic, schema in sorted(bag.schemas.items()):
        if schema == COMPRESSED:
            first = next(bag.messages(topic), None)
            if first is not None and "compresseddepth" not in first.format.lower():
                kinds["color"].append(topic)
        elif schema == INFO:
            kinds["info"].append(topic)
        elif schema == IMAGE:
            first = next(bag.messages(topic), None)
            if first is not None and first.encoding in DEPTH_ENCODINGS:
                kinds["depth"].append(topic)
            elif first is not None and first.encoding in COLOR_ENCODINGS:
                kinds["color"].append(topic)
    return kinds


def _choose(bag_path: Path, bag: _Bag, kinds: dict[str, list[str]], kind: str, given: str | None) -> str:
    flag = f"--{kind}"
    allowed = (INFO,) if kind == "info" else (IMAGE, COMPRESSED)
    if given is not None:
        if given not in bag.schemas:
            raise InputError(
                f"{bag_path}: bad topic name {given!r} ({flag}): not in the bag; topics: {', '.join(sorted(bag.schemas))}"
            )
        if bag.schemas[given] not in allowed:
            raise InputError(
                f"{bag_path}: topic {given!r} ({flag}) is {bag.schemas[given]}, not {' or '.join(allowed)}"
            )
        return given
    found = kinds[kind]
    if len(found) == 1:
        return found[0]
    label = {"color": "colour image", "depth": "depth image (16UC1/32FC1)", "info": "CameraInfo"}[kind]
    if not found:
        raise InputError(f"{bag_path}: no {label} topic found; give {flag} TOPIC")
    raise InputError(
        f"{bag_path}: {len(found)} {label} topics ({', '.join(found)}); pick one with {flag} TOPIC"
    )


def pair_by_stamp(color_ns: list[int], depth_ns: list[int], tolerance_ns: int) -> list[tuple[int, int]]:
    """Pairs (colour index, depth index) within ``tolerance_ns``: closest first, each index used once.

    Returned in colour-stamp order (ties by index).
    """
    order = sorted(range(len(depth_ns)), key=lambda j: (depth_ns[j], j))
    sorted_d = [depth_ns[j] for j in order]
    candidates = []
    for i, t in enumerate(color_ns):
        lo = bisect.bisect_left(sorted_d, t - tolerance_ns)
        hi = bisect.bisect_right(sorted_d, t + tolerance_ns)
        candidates += [(abs(sorted_d[k] - t), i, order[k]) for k in range(lo, hi)]
    used_c: set[int] = set()
    used_d: set[int] = set()
    pairs = []
    for _, i, j in sorted(candidates):
        if i not in used_c and j not in used_d:
            used_c.add(i)
            used_d.add(j)
            pairs.append((i, j))
    return sorted(pairs, key=lambda p: (color_ns[p[0]], p[0]))


class _Fetcher:
    """Messages of one topic by index, read forward once, holding only those still wanted later."""

    def __init__(self, messages: Iterator[Any], wanted: set[int]) -> None:
        self._messages = enumerate(messages)
        self._wanted = wanted
        self._held: dict[int, Any] = {}

    def get(self, index: int) -> Any:
        while index not in self._held:
            k, msg = next(self._messages)
            if k in self._wanted:
                self._held[k] = msg
        return self._held.pop(index)


def _pixels(msg: Any, dtype: type, channels: int, where: str) -> np.ndarray:
    """A raw sensor_msgs Image -> (H, W, C) array of ``dtype``, honouring step and byte order."""
    itemsize = np.dtype(dtype).itemsize
    row = msg.width * channels * itemsize
    data = bytes(msg.data)
    if msg.step < row or len(data) < msg.step * msg.height:
        raise InputError(f"{where}: image data too short for {msg.width}x{msg.height} {msg.encoding}")
    buf = np.frombuffer(data, np.uint8)[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row]
    order = ">" if msg.is_bigendian else "<"
    arr = np.ascontiguousarray(buf).view(np.dtype(dtype).newbyteorder(order))
    return arr.astype(dtype).reshape(msg.height, msg.width, channels)


def _color_frame(msg: Any, t_ns: int, where: str) -> tuple[Any, tuple[int, int]]:
    if hasattr(msg, "format"):
        fmt = msg.format.lower()
        fmt = "jpeg" if ("jpeg" in fmt or "jpg" in fmt) else "png" if "png" in fmt else fmt
        if fmt not in ("jpeg", "png"):
            raise InputError(f"{where}: compressed format {msg.format!r}; expected jpeg or png")
        data = bytes(msg.data)
        arr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if arr is None or arr.dtype != np.uint8:
            raise InputError(f"{where}: unreadable {fmt} image (expected 8-bit colour)")
        out = CompressedImage(timestamp=stamp(t_ns), frame_id=CAMERA, format=fmt, data=data)
        return out, (arr.shape[1], arr.shape[0])
    if msg.encoding not in COLOR_ENCODINGS:
        raise InputError(
            f"{where}: colour encoding {msg.encoding!r}; expected one of {', '.join(COLOR_ENCODINGS)}"
        )
    channels, take = COLOR_ENCODINGS[msg.encoding]
    rgb = _pixels(msg, np.uint8, channels, where)[..., take]
    return raw_image(rgb, "rgb8", t_ns), (msg.width, msg.height)


def _depth_frame(msg: Any, where: str) -> Any:
    if msg.encoding not in DEPTH_ENCODINGS:
        raise InputError(f"{where}: depth encoding {msg.encoding!r}; expected 16UC1 (mm) or 32FC1 (m)")
    dtype, units_per_m = DEPTH_ENCODINGS[msg.encoding]
    depth = _pixels(msg, dtype, 1, where)[..., 0]
    if dtype == np.float32:
        depth = np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0)
    return depth_image(depth, units_per_m, _stamp_ns(msg))


def _intrinsics(bag_path: Path, topic: str, info: Any, width: int, height: int) -> np.ndarray:
    K = np.array(info.k, dtype=float).reshape(3, 3)
    if not K[0, 0] > 0 or not K[1, 1] > 0:
        raise InputError(f"{bag_path} [{topic}]: CameraInfo k has no focal length (uncalibrated camera)")
    if (info.width, info.height) not in ((0, 0), (width, height)):
        raise InputError(
            f"{bag_path} [{topic}]: CameraInfo is {info.width}x{info.height}, images are {width}x{height}"
        )
    return K


def import_rosbag(
    bag: str | Path,
    output: str | Path,
    config: RosbagConfig | None = None,
    *,
    progress: Progress = no_progress,
) -> ImportSummary:
    """Import a ROS 2 MCAP bag into the log ``output``; see the module docstring for pairing and time."""
    config = config or RosbagConfig()
    bag, output = Path(bag), Path(output)
    files = bag_files(bag)
    root = bag if bag.is_dir() else bag.parent
    with ExitStack() as stack:
        reader = _Bag(files, stack)
        if not any(s in (IMAGE, COMPRESSED) for s in reader.schemas.values()):
            raise InputError(
                f"{bag}: no image topics ({IMAGE} or {COMPRESSED}); topics: {', '.join(sorted(reader.schemas)) or 'none'}"
            )
        kinds = _kinds(reader)
        topics = {k: _choose(bag, reader, kinds, k, getattr(config, k)) for k in ("color", "depth", "info")}
        color_ns = [_stamp_ns(m) for m in reader.messages(topics["color"])]
        depth_ns = [_stamp_ns(m) for m in reader.messages(topics["depth"])]
        for kind, stamps in (("color", color_ns), ("depth", depth_ns)):
            if any(t < 0 for t in stamps):
                raise InputError(f"{bag} [{topics[kind]}]: header stamp before 1970 (negative sec)")
        info = next(reader.messages(topics["info"]), None)
        if info is None:
            raise InputError(f"{bag} [{topics['info']}]: no CameraInfo message")
        pairs = pair_by_stamp(color_ns, depth_ns, round(config.sync_tolerance_ms * 1e6))
        tolerance = f"no {{}} frame within {config.sync_tolerance_ms:g} ms"
        if not pairs:
            raise InputError(
                f"{bag}: no colour frame has a depth frame within {config.sync_tolerance_ms:g} ms "
                f"({len(color_ns)} colour, {len(depth_ns)} depth); see --sync-tolerance-ms"
            )
        paired_c, paired_d = {i for i, _ in pairs}, {j for _, j in pairs}
        skipped = [
            Skipped(f"{topics['color']} @ {color_ns[i] / 1e9:.6f} s", tolerance.format("depth"))
            for i in range(len(color_ns))
            if i not in paired_c
        ] + [
            Skipped(f"{topics['depth']} @ {depth_ns[j] / 1e9:.6f} s", tolerance.format("colour"))
            for j in range(len(depth_ns))
            if j not in paired_d
        ]

        def frames() -> Iterator[Frame]:
            colors = _Fetcher(reader.messages(topics["color"]), paired_c)
            depths = _Fetcher(reader.messages(topics["depth"]), paired_d)
            for i, j in pairs:
                t_ns = color_ns[i]
                color, size = _color_frame(colors.get(i), t_ns, f"{bag} [{topics['color']}] @ {t_ns}")
                depth = _depth_frame(depths.get(j), f"{bag} [{topics['depth']}] @ {depth_ns[j]}")
                yield Frame(f"{topics['color']} @ {t_ns / 1e9:.6f} s", t_ns, color, depth, size)

        params = {
            "topics": topics,
            "sync_tolerance_ms": config.sync_tolerance_ms,
            "masks": [f"{m.role}={relative_name(m.path, root)}@{m.frame_index}" for m in config.masks],
            "task": config.task,
        }
        inputs = {
            relative_name(p, root): file_sha256(p) for p in [*files, bag / "metadata.yaml"] if p.is_file()
        }
        inputs |= {relative_name(m.path, root): file_sha256(m.path) for m in config.masks if m.path.is_file()}
        return write_frames(
            output,
            lambda: Provenance(stage="import rosbag", params=params, inputs=inputs),
            frames(),
            len(pairs),
            lambda w, h: _intrinsics(bag, topics["info"], info, w, h),
            masks=config.masks,
            task=config.task,
            skipped=skipped,
            source={f"{k}_topic": v for k, v in topics.items()},
            progress=progress,
        )
