"""Tiny RGB-D folders and ROS 2 bags, made in tmp_path."""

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
from mcap_ros2.writer import Writer as Ros2Writer

W, H = 8, 6
FX, FY, CX, CY = 50.0, 52.0, 3.5, 2.5

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_DEPS = (
    "================================================================================\n"
    f"MSG: std_msgs/Header\n{_HEADER}"
    "================================================================================\n"
    f"MSG: builtin_interfaces/Time\n{_TIME}"
)
IMAGE_MSG = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
    "uint32 step\nuint8[] data\n" + _DEPS
)
COMPRESSED_MSG = "std_msgs/Header header\nstring format\nuint8[] data\n" + _DEPS
CAMERA_INFO_MSG = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\n"
    "float64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n"
    + _DEPS
    + "================================================================================\n"
    "MSG: sensor_msgs/RegionOfInterest\n"
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"
)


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


def image_msg(t_ns: int, arr: np.ndarray, encoding: str) -> dict:
    h, w = arr.shape[:2]
    data = np.ascontiguousarray(arr).tobytes()
    return {
        "header": _header(t_ns),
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


def info_msg(t_ns: int) -> dict:
    k = [FX, 0.0, CX, 0.0, FY, CY, 0.0, 0.0, 1.0]
    roi = {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}
    return {
        "header": _header(t_ns),
        "height": H,
        "width": W,
        "distortion_model": "plumb_bob",
        "d": [0.0] * 5,
        "k": k,
        "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
        "p": [FX, 0, CX, 0, 0, FY, CY, 0, 0, 0, 1.0, 0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": roi,
    }


@pytest.fixture
def write_bag(tmp_path: Path) -> Callable[..., Path]:
    """Write a ROS 2 bag folder (metadata.yaml + bag_0.mcap) from {topic: [(schema kind, message dict), ...]}.

    Messages are written with log time = header stamp; kinds are "image", "compressed" and "info".
    """
    defs = {
        "image": ("sensor_msgs/msg/Image", IMAGE_MSG),
        "compressed": ("sensor_msgs/msg/CompressedImage", COMPRESSED_MSG),
        "info": ("sensor_msgs/msg/CameraInfo", CAMERA_INFO_MSG),
    }

    def make(topics: dict[str, tuple[str, list[dict]]], name: str = "bag") -> Path:
        folder = tmp_path / name
        folder.mkdir()
        (folder / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  storage_identifier: mcap\n")
        with (folder / "bag_0.mcap").open("wb") as f:
            writer = Ros2Writer(f)
            schemas = {k: writer.register_msgdef(*v) for k, v in defs.items()}
            rows = [
                (m["header"]["stamp"], topic, kind, m) for topic, (kind, ms) in topics.items() for m in ms
            ]
            for st, topic, kind, m in sorted(rows, key=lambda r: (r[0]["sec"], r[0]["nanosec"], r[1])):
                t = st["sec"] * 1_000_000_000 + st["nanosec"]
                writer.write_message(topic, schemas[kind], m, log_time=t, publish_time=t)
            writer.finish()
        return folder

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
