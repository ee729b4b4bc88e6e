"""Export a log's colour frames and hand keypoints for ``bench/hands.py`` (run in a venv without mftool).

Writes into OUTDIR: ``frame_NNNNN.jpg`` (the /camera/color JPEG bytes as logged, not re-encoded) and
``frames.json``::

    {"log": str, "function": str | null, "tool": str | null, "width": int, "height": int,
     "frames": [{"index": int, "t_ns": int, "image": "frame_00000.jpg",
                 "hands": [{"handedness": "right" | "left", "pixels": [[u, v] x 21]}]}]}

``hands`` holds the /hand/keypoints messages stamped with the frame's time (pixels in MANO joint order).

    .venv/bin/python bench/hand_frames.py LOG OUTDIR
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from mftool.log.reader import LogReader


def export(log: str, out_dir: Path) -> dict:
    """Write the frames of ``log`` into ``out_dir`` and return the ``frames.json`` document."""
    out_dir.mkdir(parents=True, exist_ok=True)
    hands: dict[int, list[dict]] = defaultdict(list)
    frames, width, height = [], 0, 0
    with LogReader(log) as reader:
        params = (reader.provenance() or {}).get("params", {})
        for m in reader.iter_messages(["/hand/keypoints", "/camera/calibration"]):
            if m.topic == "/camera/calibration":
                width, height = m.proto.width, m.proto.height
                continue
            px = list(m.proto.pixels)
            hands[m.log_time_ns].append(
                {"handedness": m.proto.handedness, "pixels": [px[i : i + 2] for i in range(0, len(px), 2)]}
            )
        for index, m in enumerate(reader.iter_messages("/camera/color")):
            name = f"frame_{index:05d}.jpg"
            (out_dir / name).write_bytes(m.proto.data)
            frames.append(
                {"index": index, "t_ns": m.log_time_ns, "image": name, "hands": hands[m.log_time_ns]}
            )
    doc = {
        "log": str(log),
        "function": params.get("function"),
        "tool": params.get("tool"),
        "width": width,
        "height": height,
        "frames": frames,
    }
    (out_dir / "frames.json").write_text(json.dumps(doc))
    return doc


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("log", metavar="LOG")
    parser.add_argument("out_dir", metavar="OUTDIR", type=Path)
    args = parser.parse_args()
    export(args.log, args.out_dir)


if __name__ == "__main__":
    main()
