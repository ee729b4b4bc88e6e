"""Small helpers shared by the command modules: JSON output and progress bars."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

from tqdm import tqdm

T = TypeVar("T")


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout, for scripts")


def add_axis_length_flag(parser: argparse.ArgumentParser) -> None:
    """``--axis-length M``, shared by ``mftool view`` and ``mftool export foxglove`` so both draw alike."""
    parser.add_argument(
        "--axis-length",
        type=float,
        metavar="M",
        help="length of drawn pose and function-frame axes, in metres (default: 0.05)",
    )


def emit_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=True, default=str)
    sys.stdout.write("\n")


def progress(items: Iterable[T], *, desc: str, total: int | None = None, enabled: bool = True) -> Iterator[T]:
    """A progress bar on stderr, shown only when stderr is a terminal."""
    return iter(
        tqdm(items, desc=desc, total=total, disable=not (enabled and sys.stderr.isatty()), leave=False)
    )


def help_formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)
