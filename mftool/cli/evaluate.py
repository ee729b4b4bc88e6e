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


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    p = sub.add_parser("eval", help="score a stage's output against a simulated demo's ground truth")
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
