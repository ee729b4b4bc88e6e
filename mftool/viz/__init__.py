"""Logs to rerun: ``view_log`` draws every kind an mftool log holds into an .rrd recording."""

from mftool.viz.rerun_view import ViewConfig, ViewResult, view_log

__all__ = ["ViewConfig", "ViewResult", "view_log"]
