"""Tiny RGB-D folders and ROS bags (ROS 2 MCAP and sqlite3, ROS 1), made in tmp_path."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from rosbags.interfaces import Nodetype
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

W, H = 8, 6
FX, FY, CX, CY = 50.0, 52.0, 3.5, 2.5


def color_pixels(i: int) -> np.ndarray:
    """Frame i's colour (H, W, 3) RGB uint8: a gradient that differs per frame."""
    yy, xx = np.mgrid[0:H, 0:W]
    return np.stack([xx * 30 + i, yy * 40, np.full_like(xx, 10 * i)], axis=-1).astype(np.uint8)


def depth_mm(i: int) -> np.ndarray:
    """Frame i's depth (H, W) uint16 mm, with one invalid (0) pixel."""
    d = np.full((H, W), 500 + 10 * i, dtype=np.uint16)
    d[0, 0] = 0
    return d


@pytest.fixture
def rgbd_folder(tmp_path: Path) -> Callable[..., Path]:
    """Make an RGB-D folder: colour png/jpg in ``color_name``/, 16-bit depth png in depth/, Open3D intrinsics."""

    def make(
        n: int = 3, *, color_name: str = "color", jpg: tuple[int, ...] = (), drop_depth: tuple[int, ...] = ()
    ):
        root = tmp_path / "rec"
        (root / color_name).mkdir(parents=True)
        (root / "depth").mkdir()
        for i in range(n):
            bgr = cv2.cvtColor(color_pixels(i), cv2.COLOR_RGB2BGR)
            cv2.imwrite(str(root / color_name / f"{i:06d}.{'jpg' if i in jpg else 'png'}"), bgr)
            if i not in drop_depth:
                cv2.imwrite(str(root / "depth" / f"{i:06d}.png"), depth_mm(i))
        column_major = [FX, 0.0, 0.0, 0.0, FY, 0.0, CX, CY, 1.0]
        (root / "intrinsic.json").write_text(
            json.dumps({"width": W, "height": H, "intrinsic_matrix": column_major})
        )
        return root

    return make


def _header(t_ns: int, frame_id: str = "cam") -> dict:
    return {"stamp": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}, "frame_id": frame_id}


def image_msg(t_ns: int, arr: np.ndarray, encoding: str, frame_id: str = "cam") -> dict:
    h, w = arr.shape[:2]
    data = np.ascontiguousarray(arr).tobytes()
    return {
        "header": _header(t_ns, frame_id),
        "height": h,
        "width": w,
        "encoding": encoding,
        "is_bigendian": 0,
        "step": len(data) // h,
        "data": data,
    }


def compressed_msg(t_ns: int, rgb: np.ndarray, fmt: str = "png") -> dict:
    ok, buf = cv2.imencode(f".{fmt}", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return {"header": _header(t_ns), "format": fmt, "data": buf.tobytes()}


def info_msg(
    t_ns: int, model: str = "plumb_bob", d: tuple[float, ...] = (0.0,) * 5, frame_id: str = "cam"
) -> dict:
    k = [FX, 0.0, CX, 0.0, FY, CY, 0.0, 0.0, 1.0]
    roi = {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}
    return {
        "header": _header(t_ns, frame_id),
        "height": H,
        "width": W,
        "distortion_model": model,
        "d": list(d),
        "k": k,
        "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
        "p": [FX, 0, CX, 0, 0, FY, CY, 0, 0, 0, 1.0, 0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": roi,
    }


MSGTYPES = {
    "image": "sensor_msgs/msg/Image",
    "compressed": "sensor_msgs/msg/CompressedImage",
    "info": "sensor_msgs/msg/CameraInfo",
}
#: Bag formats the fixture writes: ROS 2 with MCAP or sqlite3 storage, and ROS 1.
STORAGES = ("mcap", "sqlite3", "ros1")


def ros_message(typestore: Typestore, msgtype: str, values: dict) -> object:
    """A rosbags message of ``msgtype`` from a dict of its fields (ROS 2 names; ROS 1 capitals are matched)."""
    _, fields = typestore.fielddefs[msgtype]
    kwargs = {}
    for name, (node, arg) in fields:
        value = values.get(name, values.get(name.lower(), 0))  # ROS 1's Header.seq is left 0
        if node == Nodetype.NAME:
            value = ros_message(typestore, arg, value)
        elif node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            kind = arg[0][1][0]
            value = np.frombuffer(value, np.uint8) if kind == "uint8" else np.array(value, dtype=np.float64)
        kwargs[name] = value
    return typestore.types[msgtype](**kwargs)


@pytest.fixture
def write_bag(tmp_path: Path) -> Callable[..., Path]:
    """Write a bag with rosbags' writers from {topic: (kind, [message dict, ...])}; kinds are "image",
    "compressed" and "info". ``storage`` "mcap" or "sqlite3" makes a ROS 2 bag folder NAME/ (metadata.yaml +
    NAME.mcap or NAME.db3), "ros1" a ROS 1 file NAME.bag. Messages are written at log time = header stamp.
    """

    def make(topics: dict[str, tuple[str, list[dict]]], name: str = "bag", storage: str = "mcap") -> Path:
        rows = sorted(
            (m["header"]["stamp"]["sec"] * 1_000_000_000 + m["header"]["stamp"]["nanosec"], topic, kind, m)
            for topic, (kind, ms) in topics.items()
            for m in ms
        )
        if storage == "ros1":
            typestore, path = get_typestore(Stores.ROS1_NOETIC), tmp_path / f"{name}.bag"
            writer, serialize = Ros1Writer(path), typestore.serialize_ros1
        else:
            typestore, path = get_typestore(Stores.ROS2_HUMBLE), tmp_path / name
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            writer, serialize = Ros2Writer(path, version=9, storage_plugin=plugin), typestore.serialize_cdr
        with writer:
            conns = {
                t: writer.add_connection(t, MSGTYPES[k], typestore=typestore) for t, (k, _) in topics.items()
            }
            for t, topic, kind, m in rows:
                msgtype = MSGTYPES[kind]
                writer.write(conns[topic], t, serialize(ros_message(typestore, msgtype, m), msgtype))
        return path

    return make


def _run_cli(*args: str | Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.fixture
def cli() -> Callable[..., subprocess.CompletedProcess]:
    """Run ``python -m mftool.cli.main ARGS`` in a subprocess (returncode, stdout, stderr as text)."""
    return _run_cli


@pytest.fixture
def data() -> SimpleNamespace:
    """The fixtures' pixel and message makers and camera constants, for the tests to compare against."""
    return SimpleNamespace(
        W=W,
        H=H,
        FX=FX,
        FY=FY,
        CX=CX,
        CY=CY,
        color_pixels=color_pixels,
        depth_mm=depth_mm,
        image_msg=image_msg,
        compressed_msg=compressed_msg,
        info_msg=info_msg,
    )
