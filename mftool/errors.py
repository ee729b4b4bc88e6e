"""One error root for everything a user can cause; the CLI turns it into one line and an exit code."""

from __future__ import annotations


class MftoolError(Exception):
    """A problem with the user's input or setup, explained in one line. Only bugs raise anything else."""

    exit_code = 2


class InputError(MftoolError):
    """A file, folder, argument or option that cannot be used as given."""


class LogError(MftoolError):
    """An MCAP log that cannot be read: truncated, unfinished, corrupt, or missing a channel."""

    def __init__(self, path: object, problem: str, *, channel: str | None = None) -> None:
        where = f"{path}" if channel is None else f"{path} [{channel}]"
        super().__init__(f"{where}: {problem}")
        self.path = path
        self.channel = channel


class ConfigError(MftoolError):
    """A recipe, parameter or plugin name that does not resolve."""
