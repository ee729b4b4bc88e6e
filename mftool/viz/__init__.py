"""Logs drawn for viewers: ``view_log`` draws every kind an mftool log holds into a rerun .rrd recording
(``mftool view``); :mod:`mftool.viz.foxglove_export` copies a log with the channels Foxglove's 3D panel draws
(``mftool export foxglove``). rerun is imported only when the rerun view is asked for: it is slow to import."""

from __future__ import annotations

from typing import Any

__all__ = ["ViewConfig", "ViewResult", "view_log"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from mftool.viz import rerun_view

        return getattr(rerun_view, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
