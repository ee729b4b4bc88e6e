"""Commands: the MimicFunc stages (extract, transfer; align and plan as they land)."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path

from mftool.cli._common import add_json_flag, emit_json, help_formatter, progress

EXTRACT_HELP = """\
Stage 1 of MimicFunc (paper section 3.2): from one RGB-D human demo to the function plan (keyframes
t_0 < t_g < t_f), the functional keypoints K = [p_func, p_grasp, p_center] in every frame and the function
frames (function axis v, grasp vector u, normal n), all in the target object's frame.

Reads what `mftool import folder|rosbag` and `mftool sim demo` write: /camera/color, /camera/depth,
/camera/calibration, /task, and /masks and /hand/keypoints when present. Without /masks the tool and target
are segmented from depth; without /hand/keypoints the hand is estimated (MediaPipe Hands, offline on the CPU)
with a depth-and-motion fallback. Writes the /extract/* channels (`mftool channels`) and carries the camera
channels along, so `mftool view OUT` shows the keypoints, frames, track, keyframes and evidence curves over
the video.

examples:
  mftool extract sample_logs/pour_demo.mcap -o out/pour.extract.mcap
  mftool extract wipe_demo.mcap --function wipe -o wipe.extract.mcap --json
"""


TRANSFER_HELP = """\
Stage 2a of MimicFunc (paper section 3.3, algorithm 1): carry the demo's functional keypoints K_H^0 =
[p_func, p_grasp, p_center] to the robot scene's test tool, K_R^0 = [q_func, q_grasp, q_center], in the
scene's target frame (built from its target's points as extract builds the demo's).

Reads the extract log (`mftool extract`) and a scene log with one RGB-D frame, /camera/calibration, /masks
(tool, target) and /task, as `mftool sim scene` writes it; never /gt/. q_func and q_grasp: a region proposer
(--region, a VLM in the paper; none by default) and a fine point transfer (--correspondence; the default,
geometric, matches the two tools' shapes: handle end to handle end, extremities to extremities, e.g. a
mug's lip to a teapot's spout tip). q_center: the 3D bounding-box centre of the test tool's points. Writes
/transfer/target_frame, /transfer/points, /transfer/keypoints (with a confidence and source per keypoint) and
/transfer/backend_answers, and carries the scene's /camera/*, /masks, /task and the demo's /extract/*
channels that align and plan read.

examples:
  mftool extract sample_logs/pour_demo.mcap -o out/pour.extract.mcap
  mftool transfer out/pour.extract.mcap sample_logs/pour_scene.mcap -o out/pour.transfer.mcap
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    p = sub.add_parser(
        "extract",
        help="stage 1: function plan, functional keypoints and function frames from a human demo",
        description=EXTRACT_HELP,
        formatter_class=help_formatter,
    )
    p.add_argument("log", type=Path, metavar="DEMO.mcap", help="the demo log (imported or simulated)")
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.mcap", help="the extract log to write"
    )
    p.add_argument(
        "--function",
        metavar="WORD",
        help="the function the demo performs, over what /task says (pour, cut, scoop, brush, pound, or an "
        "everyday word: wipe, sweep, hit, slice, ladle ...)",
    )
    p.add_argument(
        "--hand-backend",
        metavar="NAME",
        default="mediapipe",
        help="hand estimator when the log has no /hand/keypoints: a registered backend (docs/backends.md), or "
        "none for the depth-and-motion fallback alone (default: mediapipe)",
    )
    p.add_argument(
        "--tracker",
        metavar="NAME",
        default="klt-icp",
        help="the tool tracker: a registered backend of kind tracker (docs/backends.md; default: klt-icp)",
    )
    p.add_argument(
        "--keyframes",
        metavar="NAME",
        default="evidence",
        help="the keyframe detector: a backend of kind keyframes (default: evidence, the hand-tool contact and "
        "tool-motion curves)",
    )
    p.add_argument(
        "--function-point",
        metavar="NAME",
        default="geometric",
        help="the function point's finder: a backend of kind function_point, e.g. a VLM plug-in (default: "
        "geometric, from the tool and target at t_f)",
    )
    add_json_flag(p)
    p.set_defaults(func=run_extract_cmd)

    p = sub.add_parser(
        "transfer",
        help="stage 2a: carry the demo's functional keypoints to the test tool of a robot scene",
        description=TRANSFER_HELP,
        formatter_class=help_formatter,
    )
    p.add_argument("extract", type=Path, metavar="D.extract.mcap", help="the demo's extract log")
    p.add_argument("scene", type=Path, metavar="SCENE.mcap", help="the robot's test scene (one RGB-D frame)")
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.mcap", help="the transfer log to write"
    )
    p.add_argument(
        "--correspondence",
        metavar="NAME",
        default="geometric",
        help="the fine point transfer: a backend of kind keypoint_transfer (docs/backends.md), e.g. a DINOv2 "
        "plug-in (default: geometric, from the two tools' shapes)",
    )
    p.add_argument(
        "--region",
        metavar="NAME",
        default="none",
        help="the coarse region proposer: a backend of kind region, e.g. a VLM plug-in, or none to search the "
        "whole tool (default: none)",
    )
    add_json_flag(p)
    p.set_defaults(func=run_transfer_cmd)


def _bar(items: Iterable, total: int) -> Iterable:
    return progress(items, desc="extract", total=total)


def run_extract_cmd(args: argparse.Namespace) -> int:
    from mftool.stages.extract import ExtractConfig, run_extract

    config = ExtractConfig(
        hand_backend=args.hand_backend,
        tracker=args.tracker,
        keyframes=args.keyframes,
        function_point=args.function_point,
    )
    summary = run_extract(args.log, args.output, config, function=args.function, progress=_bar)
    if args.json:
        emit_json(asdict(summary))
        return 0
    print(f"{summary.output}: {summary.frames} frames, {summary.tracked} tracked, {summary.bridged} bridged")
    print(f"  masks {summary.masks}; hands {summary.hands}")
    for s in summary.steps:
        print(f"  {s['function']}: t_0 {s['t_0']}, t_g {s['t_g']}, t_f {s['t_f']}, t_end {s['t_end']}")
    return 0


def run_transfer_cmd(args: argparse.Namespace) -> int:
    from mftool.stages.transfer import TransferConfig, run_transfer

    config = TransferConfig(correspondence=args.correspondence, region=args.region)
    summary = run_transfer(args.extract, args.scene, args.output, config)
    if args.json:
        emit_json(asdict(summary))
        return 0
    print(f"{summary.output}: {summary.function}, {summary.tool_points} test tool points")
    for k, kp in summary.keypoints.items():
        x, y, z = kp["p"]
        print(f"  {k}: ({x:+.3f}, {y:+.3f}, {z:+.3f}) m, confidence {kp['confidence']:.2f}, {kp['source']}")
    return 0
