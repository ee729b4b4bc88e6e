"""`mftool` entry point. Each command group lives in its own module with a ``register(subparsers)``."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import mftool
from mftool.cli import evaluate, ingest, inspect, recipes, sim, stages, view
from mftool.errors import MftoolError

COMMAND_MODULES = (ingest, inspect, view, stages, recipes, evaluate, sim)

DESCRIPTION = """\
mftool: imitate tool use from one RGB-D human video (MimicFunc, CoRL 2025).

Every command reads and writes typed MCAP logs (see `mftool channels`). Logs open in rerun
(`mftool view`), in Foxglove, or with the plain `mcap` Python package.
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mftool", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"mftool {mftool.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # inside the try, so a closed pipe is caught below rather than at exit
        return status
    except BrokenPipeError:
        # Whoever read stdout stopped early (`mftool export json LOG | head`): not an error.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except MftoolError as exc:
        print(f"mftool: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mftool: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
