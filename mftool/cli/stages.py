"""Commands: the MimicFunc stages (extract, align; transfer and plan as they land)."""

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


ALIGN_HELP = """\
Function keyframe alignment (paper section 3.3, appendices B and C): where the test tool must be at the
demo's function keyframe t_f. Pi_R^0 is built from the test tool's keypoints K_R^0; the demo's function
frame at t_f, turned about the target's up axis by its symmetry so the tool works from its own side, sets
three interaction primitives (point: q_func onto p_func; axis: v_R onto v_H; plane: the function planes'
normals), composed into Pi_func. An evaluator then judges the keyframe (default: geometric, per function,
plus tool-target collision); when it is not valid it names the primitive at fault and a new candidate is
drawn uniformly around that constraint (seeded), until one is valid or --budget candidates were tried (then
the best is kept, and the output says it is not valid).

Reads what `mftool transfer` writes: /transfer/keypoints, /transfer/points, /transfer/target_frame, the
scene's /camera/calibration and /task, and the demo's /extract/function_plan and /extract/function_frames.
Carries every channel and adds /align/function_keyframe, /align/candidates (every candidate with its
verdict) and /align/backend_answers (a learned evaluator's answers).

examples:
  mftool align scene.transfer.mcap -o scene.align.mcap
  mftool align scene.transfer.mcap -o scene.align.mcap --budget 200 --seed 3 --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    register_extract(sub)
    register_align(sub)


def register_extract(sub: argparse._SubParsersAction) -> None:
    """Register `mftool extract`."""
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


def register_align(sub: argparse._SubParsersAction) -> None:
    """Register `mftool align`."""
    p = sub.add_parser(
        "align",
        help="stage 2b: the function keyframe Pi_func on the test tool, from the transfer log",
        description=ALIGN_HELP,
        formatter_class=help_formatter,
    )
    p.add_argument("log", type=Path, metavar="S.transfer.mcap", help="what `mftool transfer` wrote")
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.mcap", help="the align log to write"
    )
    p.add_argument(
        "--evaluator",
        metavar="NAME",
        default="geometric",
        help="the keyframe evaluator: a backend of kind keyframe_evaluator, e.g. a VLM plug-in (docs/backends.md; "
        "default: geometric)",
    )
    p.add_argument("--budget", type=int, default=64, metavar="N", help="most candidates tried (default: 64)")
    p.add_argument("--seed", type=int, default=0, help="seed of the resampling (default: 0)")
    p.add_argument(
        "--symmetry",
        default="auto",
        metavar="KIND",
        help="the target's symmetry about its up axis: auto (read off its points), none, revolution, or an "
        "order such as 2 (default: auto)",
    )
    add_json_flag(p)
    p.set_defaults(func=run_align_cmd)


def run_align_cmd(args: argparse.Namespace) -> int:
    from mftool.stages.align import AlignConfig, run_align

    config = AlignConfig(evaluator=args.evaluator, budget=args.budget, seed=args.seed, symmetry=args.symmetry)
    summary = run_align(args.log, args.output, config)
    if args.json:
        emit_json(asdict(summary))
        return 0
    state = "valid" if summary.valid else "NOT valid (the best of the budget)"
    print(f"{summary.output}: {summary.function} keyframe at demo frame {summary.t_f}")
    print(f"  candidate {summary.accepted} of {summary.candidates} accepted, {state}: {summary.verdict}")
    x, y, z = (100.0 * c for c in summary.pi_func_origin)
    print(
        f"  Pi_func origin ({x:.1f}, {y:.1f}, {z:.1f}) cm in the target frame; target symmetry {summary.symmetry}"
    )
    return 0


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
