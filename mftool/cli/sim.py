"""Commands: `mftool sim ...`, the simulator. One small ``register_<name>(subparsers)`` per subcommand."""

from __future__ import annotations

import argparse
import dataclasses
import textwrap

from mftool.cli._common import add_json_flag, emit_json, help_formatter
from mftool.functions import FUNCTIONS


def register(sub: argparse._SubParsersAction) -> None:
    """Register the `sim` group and its subcommands."""
    parser = sub.add_parser(
        "sim",
        help="simulator: procedural tools, demo and scene logs, physics checks",
        description="Simulated tools, targets, human demos and robot scenes with ground truth on /gt/...",
        formatter_class=help_formatter,
    )
    subcommands = parser.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    register_tools(subcommands)
    register_demo(subcommands)
    register_scene(subcommands)
    register_samples(subcommands)
    register_sheet(subcommands)
    register_oracle(subcommands)
    register_check(subcommands)


def register_tools(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tools",
        help="list the built-in tools and targets",
        description="List the built-in tool and target specs: function, name, level (demo: the tool shown in "
        "demos; instance: same category, other proportions; category: another kind of tool for the same "
        "function), category and default target.",
        formatter_class=help_formatter,
    )
    p.add_argument(
        "--function", choices=("pour", "cut", "scoop", "brush", "pound"), help="only this function"
    )
    add_json_flag(p)
    p.set_defaults(func=_run_tools)


def _run_tools(args: argparse.Namespace) -> int:
    from mftool.sim import assets

    entries = [e for e in assets.catalog() if args.function in (None, e.function)]
    tools = [e for e in entries if e.role == "tool"]
    targets = [e for e in entries if e.role == "target"]
    if args.json:
        emit_json(
            {
                "tools": [dataclasses.asdict(e) for e in tools],
                "targets": [dataclasses.asdict(e) for e in targets],
            }
        )
        return 0
    print(f"{'function':<9} {'name':<18} {'level':<9} {'category':<14} default target")
    for e in tools:
        print(f"{e.function:<9} {e.name:<18} {e.level:<9} {e.category:<14} {e.default_target}")
    print(f"\n{'function':<9} {'target':<18} category")
    for e in targets:
        print(f"{e.function:<9} {e.name:<18} {e.category}")
    return 0


# --- demo, scene, samples, sheet (rendering) ----------------------------------------------------------------


def _add_object_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--function", required=True, choices=FUNCTIONS, help="the function the tool performs")
    p.add_argument("--tool", required=True, help="tool name (see `mftool sim tools`) or a tool spec .yaml")
    p.add_argument("--target", help="target name or a target spec .yaml (default: the tool's default target)")
    p.add_argument(
        "--shape-seed",
        type=int,
        default=0,
        help="seed that draws the tool's and target's dimensions within their spec ranges (default 0)",
    )


_PRESETS_HEADING = "camera presets for --preset (--size, and in demos --fps, override theirs):"


class _PresetsFormatter(argparse.RawDescriptionHelpFormatter):
    """Help that lists the camera presets under the epilog ``_PRESETS_HEADING``, read from the simulator only
    when help is shown (importing it takes most of a second, too long for every command line)."""

    def add_text(self, text: str | None) -> None:
        if text == _PRESETS_HEADING:
            from mftool.sim import camera

            rows = (
                textwrap.fill(
                    f"{p.name:<15} {p.width}x{p.height} px, {p.fps:g} fps, depth {p.depth_fov_deg[0]:g} x "
                    f"{p.depth_fov_deg[1]:g} deg, {p.depth_min_range_m:g}-{p.depth_max_range_m:g} m: "
                    f"{p.description}",
                    100,
                    initial_indent="  ",
                    subsequent_indent=" " * 18,
                )
                for p in camera.PRESETS.values()
            )
            text = "\n".join((text, *rows))
        super().add_text(text)


def _presets_formatter(prog: str) -> argparse.HelpFormatter:
    return _PresetsFormatter(prog, max_help_position=32)


def _add_camera_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--preset",
        metavar="NAME",
        help="a real camera's colour intrinsics, image size, frame rate and depth footprint (listed below; "
        "default: kinect-720p's camera and depth at 640x360 and 15 fps)",
    )
    p.add_argument(
        "--size",
        metavar="WxH",
        help="image size in pixels (default: the preset's, else 640x360); the intrinsics scale with the "
        "width and other aspect ratios crop or pad rows",
    )
    p.add_argument(
        "--clean-depth",
        action="store_true",
        help="write noise-free depth (1 mm quantised; 0 only where nothing is hit) instead of sensor-like "
        "depth (range-dependent noise, edge and dark-surface dropout)",
    )
    p.add_argument(
        "--jpeg-quality", type=int, default=90, help="JPEG quality of /camera/color, 1-100 (default 90)"
    )
    p.add_argument("-o", "--output", required=True, help="output MCAP log (.mcap)")


def _recording_options(args: argparse.Namespace) -> dict:
    """The RecordingConfig fields that `sim demo` and `sim scene` share, from their common options (the
    size only when --size or --preset gives one)."""
    from mftool.sim import camera, recording

    options = {
        "function": args.function,
        "tool": args.tool,
        "target": recording.resolve_target(args.tool, args.target),
        "shape_seed": args.shape_seed,
        "clean_depth": args.clean_depth,
        "jpeg_quality": args.jpeg_quality,
        "preset": args.preset,
    }
    if args.size:
        options["width"], options["height"] = camera.parse_size(args.size)
    elif args.preset:
        preset = camera.preset(args.preset)
        options["width"], options["height"] = preset.width, preset.height
    return options


def register_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="write a simulated human demo log (RGB-D video, hand, task, ground truth)",
        description=textwrap.fill(
            "Render a human demonstration: the hand reaches, grasps the tool at its handle (t_g), "
            "performs the function on the target (t_f), puts the tool back and lets go. Writes /camera/color, "
            "/camera/depth, /camera/calibration, /task, /masks (frame 0), /hand/keypoints and ground truth on "
            "/gt/... (camera frame).",
            100,
        ),
        epilog=_PRESETS_HEADING,
        formatter_class=_presets_formatter,
    )
    _add_object_options(p)
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the layout, motion timing and sensor noise (default 0)"
    )
    p.add_argument("--fps", type=float, help="frames per second (default: the preset's, else 15)")
    p.add_argument("--no-hand-keypoints", action="store_true", help="leave /hand/keypoints out of the log")
    p.add_argument(
        "--second-hand",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the left hand steadies the target (--no-second-hand: never; default: drawn from --seed, in"
        " about 30 %% of demos)",
    )
    p.add_argument(
        "--particles",
        type=int,
        default=None,
        metavar="N",
        help="pour, scoop, brush: how many beads, beans or crumbs MuJoCo moves in the video (default: as the"
        " physics check has them; 0 for none, which is faster)",
    )
    _add_camera_options(p)
    p.set_defaults(func=_run_demo)


def _run_demo(args: argparse.Namespace) -> int:
    import sys

    from mftool.sim import camera, demo

    options = _recording_options(args)
    if args.fps is not None:
        options["fps"] = args.fps
    elif args.preset:
        options["fps"] = camera.preset(args.preset).fps
    config = demo.DemoConfig(
        **options,
        seed=args.seed,
        hand_keypoints=not args.no_hand_keypoints,
        second_hand=args.second_hand,
        particles=args.particles,
    )
    demo.write_demo(args.output, config, progress=sys.stderr.isatty())
    print(f"wrote {args.output}")
    return 0


def register_scene(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scene",
        help="write a simulated robot scene log (one RGB-D frame of a random layout, ground truth)",
        description=textwrap.fill(
            "Place the tool (resting) and the target at random in the robot workspace "
            "(x 0.35-0.70 m, y -0.25-0.25 m in frame base) and the camera view, and write one RGB-D frame, "
            "/camera/extrinsics, /task, /masks and ground truth on /gt/... (base frame).",
            100,
        ),
        epilog=_PRESETS_HEADING,
        formatter_class=_presets_formatter,
    )
    _add_object_options(p)
    p.add_argument(
        "--layout-seed", type=int, default=0, help="seed of the placement and sensor noise (default 0)"
    )
    _add_camera_options(p)
    p.set_defaults(func=_run_scene)


def _run_scene(args: argparse.Namespace) -> int:
    from mftool.sim import scene

    config = scene.SceneConfig(**_recording_options(args), layout_seed=args.layout_seed)
    scene.write_scene(args.output, config)
    print(f"wrote {args.output}")
    return 0


def register_samples(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "samples",
        help="regenerate the sample logs (F_demo.mcap, F_scene.mcap per function)",
        description=textwrap.fill(
            "Write the sample logs of sample_logs/ into a folder: per function a demo with the demo tool "
            "and a scene with a category variant, demos at 320x180 pixels and 5 fps, scenes at 640x360. "
            "Byte for byte on the machine that made them; on another, depth may differ by 1 mm (compare with mftool diff --topic-atol "
            "/camera/depth=1).",
            100,
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("-o", "--output", required=True, help="output folder (must exist)")
    p.add_argument("--function", action="append", choices=FUNCTIONS, help="only this function (repeatable)")
    p.set_defaults(func=_run_samples)


def _run_samples(args: argparse.Namespace) -> int:
    import sys

    from mftool.sim import samples

    functions = tuple(args.function) if args.function else FUNCTIONS
    for path in samples.write_samples(args.output, functions=functions, progress=sys.stderr.isatty()):
        print(f"wrote {path}")
    return 0


def register_sheet(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sheet",
        help="draw a contact sheet PNG of a log",
        description=textwrap.fill(
            "A grid of frames of a log (the ground-truth keyframes when present, else evenly spaced): "
            "colour with frame-0 masks, hand skeleton and ground-truth keypoints, and colourised depth below.",
            100,
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("log", help="input MCAP log")
    p.add_argument("-o", "--output", required=True, help="output PNG file")
    p.add_argument("--columns", type=int, default=6, help="number of frames to show (default 6)")
    p.set_defaults(func=_run_sheet)


def _run_sheet(args: argparse.Namespace) -> int:
    from mftool.sim import contact_sheet

    print(f"wrote {contact_sheet.write_sheet(args.log, args.output, columns=args.columns)}")
    return 0


def register_oracle(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "oracle",
        help="write the scripted expert plan for a scene (upper bound, positive control)",
        description="Plan from the scene's ground truth (/gt/scene only): grasp at the tool's grasp point and "
        "the scripted function motion, as /plan/grasp, /plan/ee_trajectory (end effector in base) and "
        "/plan/tool_trajectory (function frames in the target frame). The scene's channels are carried "
        "through. Same scene, same plan, byte for byte.",
        formatter_class=help_formatter,
    )
    p.add_argument("scene", help="scene log (from `mftool sim scene`, or any log with /gt/scene in base)")
    p.add_argument("-o", "--output", required=True, help="plan log to write (.mcap)")
    p.add_argument("--fps", type=float, default=50.0, help="plan samples per second (Hz; default 50)")
    p.set_defaults(func=_run_oracle)


def _run_oracle(args: argparse.Namespace) -> int:
    from mftool.sim import oracle

    plan = oracle.write_oracle(args.scene, args.output, fps=args.fps)
    print(f"wrote {args.output}: {len(plan.t_s)} end-effector poses over {plan.t_s[-1]:.2f} s")
    return 0


def register_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check",
        help="execute a plan in MuJoCo on a scene and report success",
        description="Rebuild the scene's layout from /gt/scene, execute the plan's /plan/ee_trajectory with "
        "the tool held rigidly at /plan/grasp, and judge the scene's function with measurable conditions "
        "(pour: a share of the particles poured into the target with few spilled beside it; cut: the edge's "
        "depth in the block and its stroke along itself; scoop: particles held after lifting; pound: strikes "
        "that each drive the nail; brush: the face's slide along the surface and the crumbs it moves). "
        "First, without "
        "physics, execution gates fail a plan a Franka Panda with the Franka Hand could not run: the "
        "end effector over the arm's Cartesian limits (1.7 m/s, 2.5 rad/s, 13 m/s^2, 25 rad/s^2, from the "
        "trajectory's samples), a grasp that is not the trajectory's first pose, does not hold the tool "
        "where it lies, is not on its handle, or puts a finger inside it. Exit status 0 "
        "whether or not the task succeeded (success is data: see `success` in --json); non-zero only when "
        "the inputs cannot be used.",
        formatter_class=help_formatter,
    )
    p.add_argument("scene", help="scene log with /gt/scene")
    p.add_argument("plan", help="plan log with /plan/grasp and /plan/ee_trajectory")
    p.add_argument("-o", "--output", help="also write scene + plan + /sim/success to this log (.mcap)")
    p.add_argument(
        "--dt", type=float, default=0.002, help="physics time step (s; 0.001 to 0.002, default 0.002)"
    )
    add_json_flag(p)
    p.set_defaults(func=_run_check)


def _run_check(args: argparse.Namespace) -> int:
    from mftool.errors import InputError
    from mftool.sim import checks

    lo, hi = checks.DT_RANGE_S
    if not lo <= args.dt <= hi:
        raise InputError(f"--dt {args.dt}: expected a time step in [{lo:g}, {hi:g}] seconds")
    report = checks.check_logs(
        args.scene, args.plan, out_path=args.output, config=checks.PhysicsConfig(dt_s=args.dt)
    )
    result = checks.report_dict(report)
    if args.json:
        emit_json(result)
        return 0
    print(
        f"{result['function']} with {result['tool']} on {result['target']}: {'success' if result['success'] else 'failure'}"
    )
    print(f"  {result['reason']}")
    for name, m in result["metrics"].items():
        print(f"  {name}: {m['value']:.4g} {m['unit']}")
    return 0
