"""Commands: the MimicFunc stages (extract, transfer, align, plan)."""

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
mug's lip to a teapot's spout tip; registered aligns the demo tool's points onto the scene tool's and
carries the keypoints through; q_func and q_grasp under 1 cm apart are an error). q_center: the 3D bounding-box centre of the test tool's points. Writes
/transfer/target_frame, /transfer/points, /transfer/keypoints (with a confidence and source per keypoint) and
/transfer/backend_answers, and carries the scene's /camera/*, /masks, /task and the demo's /extract/*
channels that align and plan read.

examples:
  mftool extract sample_logs/pour_demo.mcap -o out/pour.extract.mcap
  mftool transfer out/pour.extract.mcap sample_logs/pour_scene.mcap -o out/pour.transfer.mcap
"""


PLAN_HELP = """\
Stage 3 of MimicFunc (paper section 3.4, appendix C): from the aligned function keyframe to a robot plan.
The demo's function frames Pi_H^t (from its grasp t_g on) are warped into the scene, and the tool's
function frame trajectory Pi_R^t is optimised (CasADi, IPOPT): it tracks the demo (after the first 30 %%),
starts at Pi_init and meets Pi_func at t_f exactly, keeps the end effector within the Franka Panda's
Cartesian limits (speed, turn rate and their accelerations; the time step is chosen so it can), and keeps
the tool clear of the target's bounding box (except while the demo's interaction brings it there) and
of the table. A 6-DoF grasp for the Franka Hand is sampled around q_grasp and ranked; the end effector
follows the tool rigidly from it.

Reads the align log (`mftool align`; it carries the transfer and extract channels): /align/function_keyframe,
/extract/function_frames, /extract/function_plan, /transfer/keypoints, /transfer/points,
/transfer/target_frame, /camera/extrinsics. Writes /plan/tool_trajectory, /plan/grasp, /plan/ee_trajectory
and /plan/grasp_candidates (every grasp, ranked) with every input channel carried along, the form
`mftool sim check SCENE OUT` reads. An infeasible problem is an error naming the constraint that binds;
--retries N relaxes it (slower, or less clearance) up to N times.

examples:
  mftool plan out/pour.align.mcap -o out/pour.plan.mcap
  mftool plan pour.align.mcap -o pour.plan.mcap --clearance 0.02 --retries 2 --json
"""


ALIGN_HELP = """\
Function keyframe alignment (paper section 3.3, appendices B and C): where the test tool must be at the
demo's function keyframe t_f. Pi_R^0 is built from the test tool's keypoints K_R^0; the demo's function
frame at t_f, turned about the target's up axis by its symmetry so the tool works from its own side, sets
three interaction primitives (point: q_func onto p_func; axis: v_R onto v_H; plane: the function planes'
normals), composed into Pi_func. An evaluator then judges the keyframe (default: geometric, per function,
plus tool-target collision); when it is not valid it names the primitive at fault and a new candidate is
drawn around that constraint (point and axis uniformly, seeded; the plane's roll over the full turn about
the axis, nearest the demo's first), until one is valid or --budget candidates were tried (then the best is
kept, and the output says it is not valid).

Reads what `mftool transfer` writes: /transfer/keypoints, /transfer/points, /transfer/target_frame, the
scene's /camera/calibration and /task, and the demo's /extract/function_plan and /extract/function_frames.
Carries every channel and adds /align/function_keyframe, /align/candidates (every candidate with its
verdict) and /align/backend_answers (a learned evaluator's answers).

examples:
  mftool align scene.transfer.mcap -o scene.align.mcap
  mftool align scene.transfer.mcap -o scene.align.mcap --budget 200 --seed 3 --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands, in the chain's order."""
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
        help="the fine point transfer: a backend of kind keypoint_transfer (docs/backends.md): geometric (the "
        "default, from the two tools' boxes), registered (the demo tool's points aligned onto the scene's), or "
        "a plug-in such as DINOv2",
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
    _register_align(sub)
    p = sub.add_parser(
        "plan",
        help="stage 3: the tool's trajectory, a grasp and the end effector's path from an align log",
        description=PLAN_HELP,
        formatter_class=help_formatter,
    )
    p.add_argument("log", type=Path, metavar="ALIGN.mcap", help="the align log (`mftool align`'s output)")
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.mcap", help="the plan log to write"
    )
    p.add_argument(
        "--clearance",
        type=float,
        default=0.01,
        metavar="M",
        help="how far (m) the tool keeps from the target's bounding box outside the interaction (default 0.01)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=0,
        metavar="N",
        help="relaxed retries of an infeasible problem: each slows the plan 1.5x when a limit binds, or "
        "divides the binding clearance by 1.5 (default 0: an infeasible problem is an error)",
    )
    p.add_argument(
        "--scale",
        type=float,
        default=1.0,
        metavar="S",
        help="trajectory warping: scale the demo's motion by S about the function keyframe (default 1)",
    )
    p.add_argument(
        "--align-axis",
        choices=("x", "y", "z"),
        help="trajectory warping: turn the demo about this target axis by the angle between the initial "
        "function points p_func^0 and q_func^0 (default: no turn)",
    )
    p.add_argument(
        "--symmetry-deg",
        type=float,
        default=0.0,
        metavar="DEG",
        help="trajectory warping: reposition the demo by this turn about the target's z (a symmetric target)",
    )
    add_json_flag(p)
    p.set_defaults(func=run_plan_cmd)


def _register_align(sub: argparse._SubParsersAction) -> None:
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


def run_transfer_cmd(args: argparse.Namespace) -> int:
    from mftool.stages.transfer import TransferConfig, run_transfer

    config = TransferConfig(correspondence=args.correspondence, region=args.region)
    summary = run_transfer(args.extract, args.scene, args.output, config)
    if args.json:
        emit_json(asdict(summary))
        return 0
    print(
        f"{summary.output}: {summary.function}, {summary.tool_points} test tool points"
        f" ({summary.mask_added_px} tool mask pixels added)"
    )
    for k, kp in summary.keypoints.items():
        x, y, z = kp["p"]
        print(f"  {k}: ({x:+.3f}, {y:+.3f}, {z:+.3f}) m, confidence {kp['confidence']:.2f}, {kp['source']}")
    return 0


def run_plan_cmd(args: argparse.Namespace) -> int:
    from mftool.errors import InputError
    from mftool.stages.plan import OptimiserConfig, PlanConfig, WarpConfig, run_plan

    if args.retries < 0:
        raise InputError(f"--retries {args.retries}: expected 0 or more")
    if args.clearance < 0:
        raise InputError(f"--clearance {args.clearance}: expected a distance >= 0 (m)")
    config = PlanConfig(
        warp=WarpConfig(symmetry_deg=args.symmetry_deg, align_axis=args.align_axis, scale=args.scale),
        optimiser=OptimiserConfig(retries=args.retries),
        clearance_m=args.clearance,
    )
    summary = run_plan(args.log, args.output, config)
    if args.json:
        emit_json(asdict(summary))
        return 0
    k = summary.keyframes
    print(f"{summary.output}: {summary.steps} poses over {summary.duration_s:.1f} s (t_f at {k['t_f']})")
    print(
        f"  grasp: opening {summary.grasp_width_m * 1000:.0f} mm, score {summary.grasp_score:.2f}"
        f" ({summary.grasps_kept} of {summary.grasps_sampled} candidates kept)"
    )
    print(
        f"  trajectory: cost {summary.cost:.4f}, {summary.iterations} IPOPT iterations, {summary.solve_s * 1000:.0f} ms"
    )
    for r in summary.relaxations:
        print(f"  relaxed: {r}")
    return 0
