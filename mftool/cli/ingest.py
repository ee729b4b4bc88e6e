"""Commands: ``mftool import folder`` and ``mftool import rosbag``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mftool.cli._common import add_json_flag, emit_json, help_formatter, progress

if TYPE_CHECKING:
    from mftool.ingest import ImportSummary

FOLDER_HELP = """\
Import an RGB-D image folder: colour (jpg/png) in color/, rgb/ or image/ beside 16-bit depth pngs in depth/,
frames paired by file stem, or a TUM RGB-D benchmark folder (rgb.txt and depth.txt with time stamps, depth
5000 units per metre, colour paired with the nearest depth within 20 ms); intrinsics from intrinsic.json, camera_intrinsic.json or intrinsics.json (Open3D
PinholeCameraIntrinsic, column-major intrinsic_matrix) or a file with fx, fy, cx, cy. Frames missing colour or
depth are reported and skipped.

Time stamps: timestamps.txt / timestamps.csv in DIR (or --timestamps FILE), one line per colour image in
sorted order ("STAMP") or per frame by name ("NAME,STAMP"); stamps with a decimal point are seconds, integers
nanoseconds (override with --timestamp-unit). Without one, frame i is at i / fps seconds: --fps, else the
frame count over an Azure Kinect recorder's stream_length_usec (in intrinsic.json), else an assumed 30 fps.

Task rule: "use the <tool> to <function> ... the <target>" fills tool, function and target; other text is
kept with the fields empty.
"""

ROSBAG_HELP = """\
Import a ROS bag: a ROS 2 bag folder (MCAP or sqlite3 storage), a lone .mcap or .db3 file, or a ROS 1 .bag
(one file or a folder of split ones): sensor_msgs Image / CompressedImage colour, 16UC1 (mm) or 32FC1 (m)
depth, and CameraInfo, whose distortion model and coefficients are kept. A kind with one candidate topic is
picked by itself; every kind with several or none is listed in one error.
Depth is paired with the nearest colour frame by header stamp within the tolerance, each used once; unpaired
frames are reported. Log times are the bag's colour header stamps, unchanged.
"""


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="LOG", help="output log (.mcap)")
    parser.add_argument(
        "--mask",
        action="append",
        default=[],
        metavar="ROLE=PATH[@FRAME]",
        help="object mask (role tool or target; .npy of bool/integers, nonzero = object, or .png) for frame "
        "FRAME of the log (default 0); repeatable",
    )
    parser.add_argument("--task", metavar="TEXT", help='task text, e.g. "use the mug to pour into the bowl"')
    add_json_flag(parser)


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    group = sub.add_parser(
        "import", help="import a recording (RGB-D or TUM folder, ROS 1 or ROS 2 bag) into a log"
    )
    kinds = group.add_subparsers(dest="source", metavar="SOURCE", required=True)

    folder = kinds.add_parser(
        "folder", help="an RGB-D image folder", description=FOLDER_HELP, formatter_class=help_formatter
    )
    folder.add_argument("dir", type=Path, metavar="DIR", help="the RGB-D folder")
    folder.add_argument(
        "--color-dir", type=Path, metavar="DIR", help="colour images folder (default: found in DIR)"
    )
    folder.add_argument(
        "--depth-dir", type=Path, metavar="DIR", help="depth images folder (default: DIR/depth)"
    )
    folder.add_argument(
        "--intrinsics", type=Path, metavar="FILE", help="intrinsics file (default: found in DIR)"
    )
    folder.add_argument(
        "--depth-scale",
        type=float,
        metavar="UNITS",
        help="depth png units per metre (default 1000 = mm, stored as 16UC1, or 5000 for a TUM folder; other "
        "values are stored as 32FC1 m)",
    )
    folder.add_argument(
        "--fps",
        type=float,
        help="frames per second without time stamps (default: from an Azure Kinect intrinsic.json's "
        "stream_length_usec, else 30, which the summary says)",
    )
    folder.add_argument(
        "--timestamps", type=Path, metavar="FILE", help="time stamps file (default: found in DIR)"
    )
    folder.add_argument(
        "--timestamp-unit",
        default="auto",
        help="unit of the time stamps: s, ns, or auto (decimal point = s, integers = ns; default)",
    )
    _add_common(folder)
    folder.set_defaults(func=_run_folder)

    rosbag = kinds.add_parser(
        "rosbag", help="a ROS 1 or ROS 2 bag", description=ROSBAG_HELP, formatter_class=help_formatter
    )
    rosbag.add_argument(
        "bag", type=Path, metavar="BAG", help="ROS 2 bag folder, .mcap or .db3 file, or ROS 1 .bag file"
    )
    rosbag.add_argument("--color", metavar="TOPIC", help="colour Image or CompressedImage topic")
    rosbag.add_argument("--depth", metavar="TOPIC", help="depth Image topic (16UC1 mm or 32FC1 m)")
    rosbag.add_argument("--info", metavar="TOPIC", help="CameraInfo topic of the colour camera")
    rosbag.add_argument(
        "--sync-tolerance-ms",
        type=float,
        default=20.0,
        metavar="MS",
        help="largest colour-depth header stamp difference to pair, in milliseconds (default 20)",
    )
    _add_common(rosbag)
    rosbag.set_defaults(func=_run_rosbag)


def _progress(items: Iterable[Any], total: int) -> Iterable[Any]:
    return progress(items, desc="import", total=total)


def _report(summary: ImportSummary, as_json: bool) -> int:
    from mftool.ingest.frames import skipped_lines

    for line in skipped_lines(summary.skipped):
        print(f"mftool: warning: {line}", file=sys.stderr)
    if as_json:
        emit_json(summary.to_dict())
    else:
        frames = f"{summary.frames} frame{'' if summary.frames == 1 else 's'}"
        rate = "" if summary.rate_fps is None else f", {summary.rate_fps:g} fps"
        print(
            f"wrote {frames} ({summary.width}x{summary.height}, colour {summary.color_format}, "
            f"depth {summary.depth_encoding}{rate}) to {summary.output}; skipped {len(summary.skipped)}; "
            f"times from {summary.rate_from}"
        )
    return 0


def _run_folder(args: argparse.Namespace) -> int:
    from mftool.ingest import FolderConfig, MaskSpec, import_folder  # imported here: keeps start-up fast

    config = FolderConfig(
        color_dir=args.color_dir,
        depth_dir=args.depth_dir,
        intrinsics=args.intrinsics,
        depth_scale=args.depth_scale,
        fps=args.fps,
        timestamps=args.timestamps,
        timestamp_unit=args.timestamp_unit,
        masks=tuple(MaskSpec.parse(m) for m in args.mask),
        task=args.task,
    )
    return _report(import_folder(args.dir, args.output, config, progress=_progress), args.json)


def _run_rosbag(args: argparse.Namespace) -> int:
    from mftool.ingest import MaskSpec, RosbagConfig, import_rosbag

    config = RosbagConfig(
        color=args.color,
        depth=args.depth,
        info=args.info,
        sync_tolerance_ms=args.sync_tolerance_ms,
        masks=tuple(MaskSpec.parse(m) for m in args.mask),
        task=args.task,
    )
    return _report(import_rosbag(args.bag, args.output, config, progress=_progress), args.json)
