"""mftool: the reference open implementation of MimicFunc (CoRL 2025) as a log-centric offline tool."""

__version__ = "0.1.0"
