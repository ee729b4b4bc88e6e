"""The log layer: MCAP I/O, the channel registry and the generated message types."""

from mftool.log.channels import CHANNELS, Channel, channel_for
from mftool.log.reader import LogReader, Message
from mftool.log.writer import LogWriter

__all__ = ["CHANNELS", "Channel", "LogReader", "LogWriter", "Message", "channel_for"]
