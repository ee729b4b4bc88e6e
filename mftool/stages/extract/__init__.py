"""Stage 1, function-centric extraction (paper section 3.2): ``stage`` holds the typed function
(:func:`extract`), ``log`` its channel adapter (:func:`run_extract`, ``mftool extract``)."""

from mftool.stages.extract.log import ExtractSummary, LogVideo, first_masks, run_extract, task_functions
from mftool.stages.extract.stage import ExtractConfig, Extraction, Frame, Video, extract

__all__ = [
    "ExtractConfig",
    "ExtractSummary",
    "Extraction",
    "Frame",
    "LogVideo",
    "Video",
    "extract",
    "first_masks",
    "run_extract",
    "task_functions",
]
