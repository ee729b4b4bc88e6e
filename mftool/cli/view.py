"""Commands: view (a log as a rerun recording)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mftool.cli._common import add_axis_length_flag, add_json_flag, emit_json, help_formatter, progress

VIEW_HELP = """\
Draw everything the log holds (images, depth, masks, hands, keypoints, function frames, poses,
trajectories, evidence plots, reports) into a rerun recording, on a `frame` timeline (the video
frame) and a `time` timeline (seconds since the log's first message). The 3-D scene is the robot
base frame when the log has camera extrinsics, else the camera's; docs/viewing.md says where each
channel is drawn. Open the result with `rerun OUT.rrd`.

For Foxglove instead: mftool export foxglove LOG -o OUT.mcap.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    p = sub.add_parser(
        "view",
        help="save a log as a rerun recording (.rrd), optionally opening the viewer",
        description=VIEW_HELP,
        formatter_class=help_formatter,
    )
    p.add_argument("log", type=Path, metavar="LOG", help="the MCAP log to draw")
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        metavar="OUT.rrd",
        help="the recording to write (default: LOG with the suffix .rrd, in LOG's folder)",
    )
    p.add_argument(
        "--spawn",
        action="store_true",
        help="also start the rerun viewer and stream the recording to it (needs a display)",
    )
    add_axis_length_flag(p)
    add_json_flag(p)
    p.set_defaults(func=run_view)


def run_view(args: argparse.Namespace) -> int:
    from mftool.viz import ViewConfig, view_log  # imported here: rerun is slow to import

    axis = {} if args.axis_length is None else {"axis_length_m": args.axis_length}
    config = ViewConfig(out_path=args.output, spawn=args.spawn, **axis)
    result = view_log(args.log, config, progress=progress)
    if args.json:
        emit_json(result.to_json())
        return 0
    drawn = sum(result.drawn.values())
    print(f"{result.rrd_path}: {drawn} messages on {len(result.drawn)} topics drawn")
    for topic, n in result.skipped.items():
        print(f"  skipped {topic}: {n} messages of a kind not drawn")
    return 0
