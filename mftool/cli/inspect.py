"""Commands: inspect (being built)."""

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
