"""Commands that look at logs: `mftool info`, `diff`, `export json|foxglove`, `doctor [--recover]`, `channels`."""

from __future__ import annotations

import argparse
import sys
import textwrap

from mftool.cli._common import add_axis_length_flag, add_json_flag, emit_json, help_formatter, progress


def _wrap(text: str) -> str:
    """Fill each paragraph of a --help description to 100 columns (the formatter keeps line breaks as given)."""
    return "\n\n".join(textwrap.fill(p, 100) for p in text.split("\n\n"))


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    register_info(sub)
    register_diff(sub)
    register_export(sub)
    register_doctor(sub)
    register_channels(sub)


def register_info(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "info",
        help="what a log holds: channels, counts, time range, schemas, provenance",
        description=_wrap(
            "Describe an MCAP log: per channel the topic, schema, encoding, message count, frame_id and "
            "units; the time range and duration; the schemas; the provenance record; file size and compression. "
            "Every message is read once, so a damaged log is reported (then try `mftool doctor`)."
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("log", metavar="LOG", help="the .mcap log to describe")
    add_json_flag(p)
    p.set_defaults(func=_run_info)


def _run_info(args: argparse.Namespace) -> int:
    from mftool.log.info import log_info

    info = log_info(args.log, progress=progress)
    if args.json:
        emit_json(info.to_dict())
    else:
        print(info.format_text())
    return 0


def register_diff(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "diff",
        help="compare two logs channel by channel, numbers within tolerances",
        description=_wrap(
            "Compare log A with log B per channel: message counts, log time stamps, and every decoded "
            "field (numbers within |a - b| <= atol + rtol * |b|, strings, bools and bytes exactly, repeated fields "
            "by length then element-wise). Images are decoded and summarised (shape, dtype, max |pixel diff|, "
            "fraction of pixels differing). --topic-atol gives a channel a tolerance of its own. Provenance and "
            "other metadata differences are listed but do NOT make the logs unequal.\n\nExit status: 0 equal within tolerance, 1 different, 2 error."
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("a", metavar="A", help="first .mcap log")
    p.add_argument("b", metavar="B", help="second .mcap log")
    p.add_argument(
        "--atol",
        type=float,
        default=1e-6,
        help="absolute tolerance, in each field's own units (m, s, pixel values...) (default: 1e-6)",
    )
    p.add_argument(
        "--rtol", type=float, default=0.0, help="relative tolerance, a fraction of |b| (default: 0)"
    )
    p.add_argument(
        "--topic-atol",
        action="append",
        default=[],
        metavar="TOPIC=ATOL",
        help="an absolute tolerance of one channel's own (rtol 0), e.g. /camera/depth=1 (16-bit depth in "
        "mm: within 1 mm); repeat for several",
    )
    add_json_flag(p)
    p.set_defaults(func=_run_diff)


def _run_diff(args: argparse.Namespace) -> int:
    from mftool.errors import InputError
    from mftool.log.diff import Tolerance, diff_logs

    per_topic = {}
    for item in args.topic_atol:
        topic, sep, value = item.rpartition("=")
        try:
            per_topic[topic] = Tolerance(float(value))
        except ValueError:
            sep = ""
        if not (sep and topic):
            raise InputError(f"--topic-atol {item!r}: expected TOPIC=ATOL, e.g. /camera/depth=1")
    result = diff_logs(
        args.a,
        args.b,
        tolerance=Tolerance(args.atol, args.rtol),
        topic_tolerances=per_topic,
        progress=progress,
    )
    if args.json:
        emit_json(result.to_dict())
    else:
        print(result.format_text())
    return 0 if result.equal else 1


def register_export(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="the log in another form: JSON lines, or an MCAP for Foxglove",
        description=_wrap(
            "Export a log's decoded messages for scripts (json), or a copy that Foxglove draws in 3-D (foxglove)."
        ),
        formatter_class=help_formatter,
    )
    formats = p.add_subparsers(dest="export_format", metavar="FORMAT", required=True)
    j = formats.add_parser(
        "json",
        help="JSON lines: one decoded message per line",
        description=_wrap(
            'One JSON object per message, in log-time order: {"topic", "log_time_ns" (integer '
            'nanoseconds), "schema", "message"}; "message" uses the proto field names and includes zero values. '
            'Images are summarised as "image": {"width", "height", "encoding" or "format", "bytes"} and object '
            'masks as "mask": {"bytes", "object_pixels"}, not dumped.\n\n'
            "Example: mftool export json run.mcap --topic /extract/keypoints | jq .message.p_func"
        ),
        formatter_class=help_formatter,
    )
    j.add_argument("log", metavar="LOG", help="the .mcap log to export")
    j.add_argument(
        "--topic",
        action="append",
        metavar="TOPIC",
        help="only this topic; repeat for several (default: all topics)",
    )
    j.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    j.set_defaults(func=_run_export_json)
    f = formats.add_parser(
        "foxglove",
        help="an MCAP copy with what Foxglove's 3D panel draws of mftool's channels",
        description=_wrap(
            "Copy the log to OUT.mcap, every channel unchanged, and add channels that Foxglove's 3D panel "
            "draws, derived from mftool's own messages: hand joints, functional "
            "keypoints, function frames with their plane, alignment candidates, trajectories and grasps as "
            "foxglove.SceneUpdate on /foxglove/<topic>, function frames as foxglove.FrameTransforms on "
            "/foxglove/<topic>/transforms, trajectories as foxglove.PosesInFrame on /foxglove/<topic>/poses. "
            "They use the official Foxglove schemas, so nothing of mftool is needed to open the file. "
            "docs/viewing.md lists every derived channel.\n\n"
            "Example: mftool export foxglove run.plan.mcap -o run.foxglove.mcap, then open it in Foxglove and "
            "add a 3D panel."
        ),
        formatter_class=help_formatter,
    )
    f.add_argument("log", metavar="LOG", help="the .mcap log to export")
    f.add_argument("-o", "--output", required=True, metavar="OUT.mcap", help="the copy to write")
    add_axis_length_flag(f)
    add_json_flag(f)
    f.set_defaults(func=_run_export_foxglove)


def _run_export_json(args: argparse.Namespace) -> int:
    from mftool.log.export import export_json, export_json_file

    if args.output:
        counts = export_json_file(args.log, args.output, args.topic, progress=progress)
        print(f"wrote {sum(counts.values())} messages to {args.output}", file=sys.stderr)
        return 0
    export_json(args.log, sys.stdout, args.topic, progress=progress)
    return 0


def _run_export_foxglove(args: argparse.Namespace) -> int:
    from mftool.viz.foxglove_export import export_foxglove

    axis = {} if args.axis_length is None else {"axis_length_m": args.axis_length}
    result = export_foxglove(args.log, args.output, progress=progress, **axis)
    if args.json:
        emit_json(result.to_dict())
    else:
        print(result.format_text())
    return 0


def register_doctor(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "doctor",
        help="check a log for damage; --recover salvages its complete messages",
        description=_wrap(
            "Check an MCAP log: magic bytes, header, footer and summary, the summary and data-section "
            "CRCs, every chunk's CRC, message counts per channel against the statistics record, and that every "
            "schema and message decodes; damaged records are listed with their byte offsets. An MCAP ROS 2 bag is "
            "checked too: a schema mftool cannot decode (a ROS 2 service event, say) is a warning, not damage.\n\n"
            "With --recover, copy every complete message (chunks whose CRC holds, up to any cut) into a new "
            "valid log, keeping the metadata records that survived, and say what was recovered and lost.\n\n"
            "Exit status: 0 healthy (or recovered), 1 damaged, 2 error."
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("log", metavar="LOG", help="the .mcap log to check (never modified)")
    p.add_argument("--recover", action="store_true", help="salvage the complete messages into -o FILE")
    p.add_argument(
        "-o", "--output", metavar="FILE", help="the recovered log (.mcap); required with --recover"
    )
    add_json_flag(p)
    p.set_defaults(func=_run_doctor)


def _run_doctor(args: argparse.Namespace) -> int:
    from mftool.errors import InputError
    from mftool.log.doctor import check_log
    from mftool.log.recover import recover_log

    if args.recover:
        if not args.output:
            raise InputError("doctor --recover needs -o FILE for the recovered log")
        result = recover_log(args.log, args.output, progress=progress)
        status = 0
    else:
        if args.output:
            raise InputError("-o is only used with --recover")
        result = check_log(args.log, progress=progress)
        status = 0 if result.healthy else 1
    if args.json:
        emit_json(result.to_dict())
    else:
        print(result.format_text())
    return status


def register_channels(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "channels",
        help="the channel registry: every topic, its message type, frame and units",
        description=_wrap(
            "Print the channel registry (mftool/log/channels.py). --markdown prints docs/channels.md: "
            "regenerate it with `mftool channels --markdown > docs/channels.md`."
        ),
        formatter_class=help_formatter,
    )
    p.add_argument(
        "--markdown", action="store_true", help="print docs/channels.md (intro and Markdown table)"
    )
    add_json_flag(p)
    p.set_defaults(func=_run_channels)


def _run_channels(args: argparse.Namespace) -> int:
    from mftool.log.info import channels_document, format_table, registry_rows

    rows = registry_rows()
    if args.json:
        emit_json(rows)
    elif args.markdown:
        sys.stdout.write(channels_document())
    else:
        table = [
            (r["topic"], " or ".join(r["schemas"]), r["frame_id"] or "-", r["units"] or "-", r["writer"])
            for r in rows
        ]
        print(format_table(("topic", "message type", "frame id", "units", "written by"), table))
    return 0
