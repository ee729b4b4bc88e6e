"""Commands: `mftool sim ...`, the simulator. One small ``register_<name>(subparsers)`` per subcommand."""

from __future__ import annotations

import argparse
import dataclasses

from mftool.cli._common import add_json_flag, emit_json, help_formatter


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
