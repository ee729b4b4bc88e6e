"""Stage 2a, functional keypoint transfer (paper section 3.3, algorithm 1): ``stage`` holds the typed function
(:func:`transfer`), ``log`` its channel adapter (:func:`run_transfer`, ``mftool transfer``)."""

from mftool.stages.transfer.log import TransferSummary, read_demo, read_scene, run_transfer
from mftool.stages.transfer.stage import DemoTool, Scene, Transfer, TransferConfig, transfer

__all__ = [
    "DemoTool",
    "Scene",
    "Transfer",
    "TransferConfig",
    "TransferSummary",
    "read_demo",
    "read_scene",
    "run_transfer",
    "transfer",
]
