"""Commands: eval (quality reports of a stage's output against the simulator's ground truth)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mftool.cli._common import add_json_flag, emit_json, help_formatter

EVAL_EXTRACT_HELP = """\
Compare an extract log with the ground truth (/gt/...) of the simulated demo it was made from: keyframe
errors (frames, and frames at 15 fps), the tool's rotation and translation error per frame, each keypoint's
error at the true t_0 and t_f, and the target frame's z axis and origin. Targets (issue 8, medians over
demos): keyframes within 3 frames at 15 fps; rotation median <= 5 deg, 95th percentile <= 10 deg;
translation median <= 1 cm; keypoints within 1.5 cm; target z within 5 deg, origin within 1 cm.

example:
  mftool sim demo --function pour --tool mug -o pour.mcap
  mftool extract pour.mcap -o pour.extract.mcap && mftool eval extract pour.mcap pour.extract.mcap
"""

GT_EXTRACT_HELP = """\
Write the extract log a perfect stage 1 would write for a simulated demo, from its ground truth (/gt/...):
the true function plan, keypoints K_H^t and function frames Pi_H^t, the tool's true motion, the true target
frame (the target model's axes, its bounding-box centre), and the tool's and target's surfaces in view at
frame 0 (ray-cast from their models, exact depth), in the channels and frames of `mftool extract`, with the
demo's camera channels carried along. An upper-bound input for the later stages (transfer, align, plan):
ground truth, for simulated demos only; the tracker's state, masks, evidence and backend answers, which have no
truth, are not written.

example:
  mftool eval gt-extract sample_logs/pour_demo.mcap -o pour.gt_extract.mcap
  mftool eval extract sample_logs/pour_demo.mcap pour.gt_extract.mcap   # every error 0
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    p = sub.add_parser(
        "eval", help="score a stage's output against a simulated demo's ground truth; ground-truth inputs"
    )
    ev = p.add_subparsers(dest="eval_command", metavar="STAGE", required=True)
    e = ev.add_parser(
        "extract",
        help="score an extract log against its demo's ground truth",
        description=EVAL_EXTRACT_HELP,
        formatter_class=help_formatter,
    )
    e.add_argument("demo", type=Path, metavar="DEMO.mcap", help="the simulated demo (with /gt/ channels)")
    e.add_argument("extract", type=Path, metavar="EXTRACT.mcap", help="what `mftool extract DEMO` wrote")
    add_json_flag(e)
    e.set_defaults(func=run_eval_extract)
    g = ev.add_parser(
        "gt-extract",
        help="an extract log from a simulated demo's ground truth (upper-bound input for later stages)",
        description=GT_EXTRACT_HELP,
        formatter_class=help_formatter,
    )
    g.add_argument("demo", type=Path, metavar="DEMO.mcap", help="the simulated demo (with /gt/ channels)")
    g.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.mcap", help="the log to write")
    add_json_flag(g)
    g.set_defaults(func=run_gt_extract)


def run_eval_extract(args: argparse.Namespace) -> int:
    from mftool.eval.extract import score_extract

    s = score_extract(args.demo, args.extract).summary()
    if args.json:
        emit_json(s)
        return 0
    cm = 100.0
    print(
        f"{s['demo']} ({s['function']}, {s['frames']} frames at {s['fps']:.1f} fps, {s['bridged_frames']} bridged)"
    )
    print(f"  t_g error {s['t_g_err_frames']:.0f} frames ({s['t_g_err_15fps']:.1f} at 15 fps)")
    print(f"  t_f error {s['t_f_err_frames']:.0f} frames ({s['t_f_err_15fps']:.1f} at 15 fps)")
    print(f"  rotation error median {s['rot_err_median_deg']:.2f} deg, p95 {s['rot_err_p95_deg']:.2f} deg")
    print(f"  translation error median {s['trans_err_median_m'] * cm:.2f} cm")
    for when in ("t0", "tf"):
        errs = s[f"keypoint_err_{when}_m"]
        print(f"  keypoints at {when}: " + ", ".join(f"{k} {v * cm:.2f} cm" for k, v in errs.items()))
    print(
        f"  target z error {s['target_z_err_deg']:.2f} deg, origin error {s['target_origin_err_m'] * cm:.2f} cm"
    )
    return 0


def run_gt_extract(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from mftool.eval.gt_extract import write_gt_extract

    summary = write_gt_extract(args.demo, args.output)
    if args.json:
        emit_json(asdict(summary))
        return 0
    print(f"{summary.output}: {summary.frames} frames of ground truth")
    print(f"  frame 0 in view: {summary.tool_points} tool points, {summary.target_points} target points")
    for s in summary.steps:
        print(f"  {s['function']}: t_0 {s['t_0']}, t_g {s['t_g']}, t_f {s['t_f']}, t_end {s['t_end']}")
    return 0
