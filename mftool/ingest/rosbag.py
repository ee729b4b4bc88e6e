"""``mftool import rosbag``: a ROS bag (read by :mod:`mftool.ingest.bag`) to a log.

ROS 2 bag folders (metadata.yaml + MCAP or sqlite3 storage), a lone ``.mcap`` or ``.db3`` file, and ROS 1
``.bag`` files (one, or a folder of split ones). Reads sensor_msgs Image, CompressedImage and CameraInfo. Colour:
rgb8, bgr8, rgba8, bgra8, mono8 (stored as RawImage rgb8) or compressed jpeg/png (stored with the original
bytes; ``compressedDepth`` topics are not colour). Depth: 16UC1 in mm (stored as 16UC1) or 32FC1 in m
(stored as 32FC1, NaN/inf as 0).

Each colour frame is paired with the depth frame nearest to it by header stamp, within the sync tolerance;
pairs are accepted closest first and each depth frame is used at most once. Log times are the bag's colour
header stamps as they are (not shifted to start at 0); each depth message keeps its own header stamp in its
``timestamp`` field and is logged at its colour frame's time.

The camera is the first CameraInfo message: K, and its distortion model and coefficients (``plumb_bob``,
``rational_polynomial``, ``equidistant``) kept in /camera/calibration. The source frame ids (colour, depth,
CameraInfo headers) are recorded in the provenance's ``frame_ids`` and the summary; the log's own frame is
``camera``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

from mftool.errors import ConfigError, InputError
from mftool.geometry import pinhole
from mftool.ingest.annotations import MaskSpec
from mftool.ingest.bag import BagReader, bag_inputs
from mftool.ingest.frames import (
    Frame,
    ImportSummary,
    Progress,
    Skipped,
    depth_image,
    no_progress,
    pair_by_stamp,
    relative_name,
    write_frames,
)
from mftool.log.channels import CAMERA
from mftool.log.convert import raw_image, stamp
from mftool.log.reader import file_sha256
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


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _kinds(bag: BagReader) -> dict[str, list[str]]:
    """Candidate topics by kind ("color", "depth", "info"); a raw Image topic's first encoding tells its kind."""
    kinds: dict[str, list[str]] = {"color": [], "depth": [], "info": []}
    for topic, schema in bag.topics.items():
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


_LABELS = {"color": "colour image", "depth": "depth image (16UC1/32FC1)", "info": "CameraInfo"}


def _choose(bag: BagReader, kinds: dict[str, list[str]], kind: str, given: str | None) -> str:
    """The topic of ``kind``: the one given, else the only candidate; a one-sentence ValueError otherwise."""
    flag = f"--{kind}"
    allowed = (INFO,) if kind == "info" else (IMAGE, COMPRESSED)
    if given is not None:
        if given not in bag.topics:
            raise ValueError(
                f"bad topic name {given!r} ({flag}): not in the bag; topics: {', '.join(bag.topics)}"
            )
        if bag.topics[given] not in allowed:
            raise ValueError(f"topic {given!r} ({flag}) is {bag.topics[given]}, not {' or '.join(allowed)}")
        return given
    found = kinds[kind]
    if len(found) == 1:
        return found[0]
    if not found:
        raise ValueError(f"no {_LABELS[kind]} topic found; give {flag} TOPIC")
    raise ValueError(f"{len(found)} {_LABELS[kind]} topics ({', '.join(found)}); pick one with {flag} TOPIC")


def choose_topics(bag: BagReader, config: RosbagConfig) -> dict[str, str]:
    """The colour, depth and CameraInfo topics; every kind that is missing or ambiguous in one InputError."""
    kinds = _kinds(bag)
    topics, problems = {}, []
    for kind in ("color", "depth", "info"):
        try:
            topics[kind] = _choose(bag, kinds, kind, getattr(config, kind))
        except ValueError as exc:
            problems.append(str(exc))
    if problems:
        raise InputError(f"{bag.path}: " + "; ".join(problems))
    return topics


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


def _field(msg: Any, name: str) -> Any:
    """A CameraInfo field by its ROS 2 name (``k``, ``d``); ROS 1 spells the matrices in capitals."""
    return getattr(msg, name) if hasattr(msg, name) else getattr(msg, name.upper())


def _camera(bag: Path, topic: str, info: Any, width: int, height: int) -> pinhole.Camera:
    """The camera model of a CameraInfo message: K, and the distortion model with its coefficients D."""
    K = np.array(_field(info, "k"), dtype=float).reshape(3, 3)
    if not K[0, 0] > 0 or not K[1, 1] > 0:
        raise InputError(f"{bag} [{topic}]: CameraInfo k has no focal length (uncalibrated camera)")
    if (info.width, info.height) not in ((0, 0), (width, height)):
        raise InputError(
            f"{bag} [{topic}]: CameraInfo is {info.width}x{info.height}, images are {width}x{height}"
        )
    D = np.array(_field(info, "d"), dtype=float)
    try:
        return pinhole.Camera(K, D, info.distortion_model or "plumb_bob") if D.any() else pinhole.Camera(K)
    except ValueError as exc:
        raise InputError(f"{bag} [{topic}]: CameraInfo {exc}") from None


def import_rosbag(
    bag: str | Path,
    output: str | Path,
    config: RosbagConfig | None = None,
    *,
    progress: Progress = no_progress,
) -> ImportSummary:
    """Import a ROS bag into the log ``output``; see the module docstring for the formats, pairing and time."""
    config = config or RosbagConfig()
    bag, output = Path(bag), Path(output)
    root = bag if bag.is_dir() else bag.parent
    with BagReader(bag) as reader:
        if not any(s in (IMAGE, COMPRESSED) for s in reader.topics.values()):
            raise InputError(
                f"{bag}: no image topics ({IMAGE} or {COMPRESSED}); topics: {', '.join(reader.topics) or 'none'}"
            )
        topics = choose_topics(reader, config)
        firsts = {k: next(reader.messages(t), None) for k, t in topics.items()}
        info = firsts["info"]
        if info is None:
            raise InputError(f"{bag} [{topics['info']}]: no CameraInfo message")
        color_ns = [_stamp_ns(m) for m in reader.messages(topics["color"])]
        depth_ns = [_stamp_ns(m) for m in reader.messages(topics["depth"])]
        for kind, stamps in (("color", color_ns), ("depth", depth_ns)):
            if any(t < 0 for t in stamps):
                raise InputError(f"{bag} [{topics[kind]}]: header stamp before 1970 (negative sec)")
        pairs = pair_by_stamp(color_ns, depth_ns, round(config.sync_tolerance_ms * 1e6))
        tolerance = f"no {{}} frame within {config.sync_tolerance_ms:g} ms"
        if not pairs:
            raise InputError(
                f"{bag}: no colour frame has a depth frame within {config.sync_tolerance_ms:g} ms "
                f"({len(color_ns)} colour, {len(depth_ns)} depth); see --sync-tolerance-ms"
            )
        paired_c, paired_d = {i for i, _ in pairs}, {j for _, j in pairs}
        skipped = [
            Skipped(f"{topics['color']} @ {color_ns[i] / 1e9:.6f} s", tolerance.format("depth"), i)
            for i in range(len(color_ns))
            if i not in paired_c
        ] + [
            Skipped(f"{topics['depth']} @ {depth_ns[j] / 1e9:.6f} s", tolerance.format("colour"), j)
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

        frame_ids = {k: m.header.frame_id for k, m in firsts.items() if m is not None}
        params = {
            "topics": topics,
            "frame_ids": frame_ids,
            "sync_tolerance_ms": config.sync_tolerance_ms,
            "masks": [f"{m.role}={relative_name(m.path, root)}@{m.frame_index}" for m in config.masks],
            "task": config.task,
        }
        inputs = {relative_name(p, root): file_sha256(p) for p in bag_inputs(bag)}
        inputs |= {relative_name(m.path, root): file_sha256(m.path) for m in config.masks if m.path.is_file()}
        return write_frames(
            output,
            lambda: Provenance(stage="import rosbag", params=params, inputs=inputs),
            frames(),
            len(pairs),
            lambda w, h: _camera(bag, topics["info"], info, w, h),
            masks=config.masks,
            task=config.task,
            skipped=skipped,
            source={**{f"{k}_topic": v for k, v in topics.items()}, "frame_ids": frame_ids},
            rate_from="header stamps",
            progress=progress,
        )
