"""I/O benchmark: import an RGB-D folder into a log, and read its frames back as numpy arrays.

Generates ``--frames`` frames of a textured synthetic tabletop (colour JPEG + 16-bit depth PNG with about 40 %
zero pixels, as a recorder writes them) in a temporary folder, then times

1. ``mftool.ingest.folder.import_folder`` on it (decode, check, write the MCAP log), and
2. reading every colour and depth frame back through ``LogReader`` + ``convert.decode_image`` / ``depth_m``,

and compares each with a floor: ``cv2.imdecode`` of the same in-memory JPEG/PNG bytes, without MCAP.
The three steps run in turn ``--repeat`` times and each one's best time counts (the machine is shared). Throughput is MB of
decoded pixels per second (colour 3 bytes + depth 2 bytes per pixel, MB = 1e6 bytes).

    .venv/bin/python bench/io.py [--frames 100] [--width 1280] [--height 720] [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import cv2
import numpy as np

from mftool.ingest.folder import import_folder
from mftool.log import convert
from mftool.log.reader import LogReader

T = TypeVar("T")
SEED = 0
ZERO_FRACTION = 0.4


def _texture(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A wood-grain table (H, W, 3) uint8 with fine noise: compresses like a real scene, not flat colour."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    grain = np.sin(x / 9.0 + 6.0 * np.sin(y / 57.0)) * 0.5 + 0.5
    rings = np.sin(np.hypot(x - w * 0.3, y - h * 1.4) / 23.0) * 0.5 + 0.5
    base = 0.6 * grain + 0.4 * rings
    wood = np.stack([150 + 70 * base, 100 + 50 * base, 60 + 30 * base], axis=-1)
    wood += rng.normal(0, 6, wood.shape)
    return np.clip(wood, 0, 255).astype(np.uint8)


def _frame(
    rng: np.random.Generator, table: np.ndarray, i: int, h: int, w: int
) -> tuple[np.ndarray, np.ndarray]:
    """Colour (H, W, 3) RGB uint8 and depth (H, W) uint16 mm of frame ``i``: a drifting view, two moving objects."""
    dx, dy = (3 * i) % (table.shape[1] - w), (i // 2) % (table.shape[0] - h)
    rgb = table[dy : dy + h, dx : dx + w].copy()
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    depth = 700 + 500 * y / h + 80 * x / w + rng.normal(0, 2.0, (h, w)).astype(np.float32)
    objects = (
        ((0.35 + 0.002 * i) * w, 0.55 * h, 0.12 * w, (40, 90, 200), 520.0),
        ((0.7 - 0.001 * i) * w, 0.45 * h, 0.08 * w, (200, 60, 50), 610.0),
    )
    for cx, cy, r, color, z in objects:
        inside = (x - cx) ** 2 + ((y - cy) * 1.3) ** 2 < r**2
        shade = 0.6 + 0.4 * np.clip(1 - np.hypot(x - cx + r / 3, y - cy + r / 3) / (1.5 * r), 0, 1)
        rgb[inside] = (np.array(color, np.float32) * shade[inside, None]).astype(np.uint8)
        depth[inside] = z - 40 * shade[inside]
    rgb = np.clip(rgb.astype(np.int16) + rng.integers(-4, 5, rgb.shape), 0, 255).astype(np.uint8)
    holes = cv2.GaussianBlur(rng.random((h // 8, w // 8), dtype=np.float32), (0, 0), 2.0)
    holes = cv2.resize(holes, (w, h), interpolation=cv2.INTER_LINEAR)
    depth[holes > np.quantile(holes, 1 - ZERO_FRACTION)] = 0
    return rgb, depth.astype(np.uint16)


def make_folder(folder: Path, frames: int, w: int, h: int) -> list[tuple[bytes, bytes]]:
    """Write color/NNNNNN.jpg, depth/NNNNNN.png and intrinsic.json; return the encoded bytes per frame."""
    rng = np.random.default_rng(SEED)
    (folder / "color").mkdir(parents=True)
    (folder / "depth").mkdir()
    f = 0.8 * w
    (folder / "intrinsic.json").write_text(
        json.dumps({"fx": f, "fy": f, "cx": w / 2, "cy": h / 2, "width": w, "height": h})
    )
    table = _texture(rng, h + 60, w + 3 * frames + 1)
    encoded = []
    for i in range(frames):
        rgb, depth = _frame(rng, table, i, h, w)
        jpg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1]
        png = cv2.imencode(".png", depth, [cv2.IMWRITE_PNG_COMPRESSION, 3])[1]
        (folder / "color" / f"{i:06d}.jpg").write_bytes(jpg.tobytes())
        (folder / "depth" / f"{i:06d}.png").write_bytes(png.tobytes())
        encoded.append((jpg.tobytes(), png.tobytes()))
    return encoded


def _timed(fn: Callable[[], T]) -> tuple[float, T]:
    """Wall time of one call, in seconds, and its result."""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def floor_decode(encoded: list[tuple[bytes, bytes]]) -> float:
    """cv2.imdecode of every in-memory JPEG and PNG; returns the fraction of zero depth pixels."""
    zeros = pixels = 0
    for jpg, png in encoded:
        cv2.imdecode(np.frombuffer(jpg, np.uint8), cv2.IMREAD_UNCHANGED)
        depth = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
        zeros += depth.size - np.count_nonzero(depth)
        pixels += depth.size
    return zeros / pixels


def read_back(log: Path) -> tuple[int, int]:
    """Every colour frame as RGB uint8 and depth frame as float32 metres; returns (colour, depth) counts."""
    n_color = n_depth = 0
    with LogReader(log) as reader:
        for msg in reader.iter_messages(["/camera/color", "/camera/depth"]):
            if msg.topic == "/camera/color":
                convert.decode_image(msg.proto)
                n_color += 1
            else:
                convert.depth_m(msg.proto)
                n_depth += 1
    return n_color, n_depth


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=100, help="frames to generate (default: 100)")
    parser.add_argument("--width", type=int, default=1280, help="frame width in pixels (default: 1280)")
    parser.add_argument("--height", type=int, default=720, help="frame height in pixels (default: 720)")
    parser.add_argument(
        "--repeat", type=int, default=3, help="runs of each timed step; the best is reported (default: 3)"
    )
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON document")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="mftool-bench-io-") as tmp:
        folder, log = Path(tmp) / "demo", Path(tmp) / "demo.mcap"
        t_gen, encoded = _timed(lambda: make_folder(folder, args.frames, args.width, args.height))
        decoded_mb = args.frames * args.width * args.height * (3 + 2) / 1e6
        encoded_mb = sum(len(j) + len(p) for j, p in encoded) / 1e6
        # the steps take turns, so a busy spell on the shared machine slows all three alike
        t_floor = t_import = t_read = float("inf")
        for _ in range(args.repeat):
            t, zero = _timed(lambda: floor_decode(encoded))
            t_floor = min(t_floor, t)
            t, _ = _timed(lambda: import_folder(folder, log))
            t_import = min(t_import, t)
            t, (n_color, n_depth) = _timed(lambda: read_back(log))
            t_read = min(t_read, t)
        if n_color != args.frames or n_depth != args.frames:
            print(
                f"bench/io.py: read back {n_color} colour, {n_depth} depth of {args.frames} frames",
                file=sys.stderr,
            )
            return 1
        figures = {
            "frames": args.frames,
            "size": f"{args.width}x{args.height}",
            "repeat": args.repeat,
            "decoded_MB": round(decoded_mb, 1),
            "folder_MB": round(encoded_mb, 1),
            "log_MB": round(log.stat().st_size / 1e6, 1),
            "depth_zero_fraction": round(zero, 3),
            "generate_s": round(t_gen, 2),
            "floor_s": round(t_floor, 3),
            "floor_MBps": round(decoded_mb / t_floor, 1),
            "import_s": round(t_import, 3),
            "import_MBps": round(decoded_mb / t_import, 1),
            "import_vs_floor": round(t_floor / t_import, 3),
            "read_s": round(t_read, 3),
            "read_MBps": round(decoded_mb / t_read, 1),
            "read_vs_floor": round(t_floor / t_read, 3),
        }
    if args.json:
        json.dump(figures, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(
        f"{figures['frames']} frames {figures['size']}: {figures['decoded_MB']} MB decoded pixels, "
        f"folder {figures['folder_MB']} MB (jpg + png16, {100 * zero:.0f} % zero depth), log {figures['log_MB']} MB"
    )
    print(f"{'step':<34}{'s':>8}{'MB/s':>9}{'vs floor':>10}")
    rows = (
        ("floor: cv2.imdecode from memory", t_floor, figures["floor_MBps"], 1.0),
        ("import folder (import_folder)", t_import, figures["import_MBps"], figures["import_vs_floor"]),
        ("read back (LogReader + decode)", t_read, figures["read_MBps"], figures["read_vs_floor"]),
    )
    for name, seconds, mbps, ratio in rows:
        print(f"{name:<34}{seconds:>8.2f}{mbps:>9.1f}{ratio:>10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
