"""Importers: recordings from elsewhere (RGB-D and TUM folders, ROS 1 and ROS 2 bags) to mftool logs."""

from mftool.ingest.annotations import MaskSpec, parse_task
from mftool.ingest.folder import FolderConfig, import_folder
from mftool.ingest.frames import ImportSummary, Skipped
from mftool.ingest.rosbag import RosbagConfig, import_rosbag

__all__ = [
    "FolderConfig",
    "ImportSummary",
    "MaskSpec",
    "RosbagConfig",
    "Skipped",
    "import_folder",
    "import_rosbag",
    "parse_task",
]
