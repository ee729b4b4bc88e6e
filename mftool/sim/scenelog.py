"""Scene and plan logs as the simulator's commands read and write them: the /gt/scene of a robot scene, and
channels carried from one log into another unchanged."""

from __future__ import annotations

import os
from collections.abc import Callable

from mftool.errors import InputError
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter


def read_scene(path: str | os.PathLike[str]) -> tuple[SimScene, int]:
    """The /gt/scene message of a scene log and its log time (ns)."""
    with LogReader(path) as r:
        msg = r.read("/gt/scene")[0]
    if msg.proto.frame_id != "base":
        raise InputError(
            f"{path}: /gt/scene is in frame {msg.proto.frame_id!r}; the oracle needs a robot scene (base)"
        )
    return msg.proto, msg.log_time_ns


def is_sim_scene(path: str | os.PathLike[str]) -> bool:
    """Whether the log at ``path`` holds a /gt/scene, the layout the simulator's checks and expert rebuild."""
    with LogReader(path) as r:
        return "/gt/scene" in r.topics()


def carry(w: LogWriter, path: str | os.PathLike[str], skip: Callable[[str], bool]) -> set[str]:
    """Copy every channel of the log at ``path`` into ``w`` unchanged, except topics where ``skip`` is true;
    returns the topics copied."""
    with LogReader(path) as r:
        raws = [m for m in r.iter_raw() if not skip(m.channel.topic)]
    for m in raws:
        w.copy(m)
    return {m.channel.topic for m in raws}
