"""rosbags' MCAP writer with chunk CRCs and flushing, for :class:`~i24_msgs_py.bag.BagWriter`.

rosbags (0.11) writes every chunk's ``uncompressed_crc`` as 0 ("not available"), keeps
chunks in memory up to 1 MiB and leaves them in Python's file buffer.  :class:`CrcMcapWriter`
lets rosbags write the chunk record unchanged, then patches in the CRC-32 of the
uncompressed records (the field at byte 9 + 24 of the chunk record, where the MCAP spec
puts it and where rosbags' and the ``mcap`` library's readers check it) and flushes the file,
so a closed chunk survives a SIGKILL.  :meth:`CrcMcapWriter.flush` closes the open chunk
early (the time-based flush of a recorder).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter

__all__ = ["CRC_OFFSET", "CrcMcapWriter", "CrcWriter"]

#: where ``uncompressed_crc`` sits in a chunk record: opcode (1) + length (8) + start, end and
#: uncompressed size (3 x 8)
CRC_OFFSET = 9 + 24


class CrcMcapWriter(McapWriter):
    """rosbags' ``McapWriter``, each chunk with its CRC-32 and flushed to the OS when closed."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self.bio.flush()  # the magic and header: from the start, the file reads as MCAP

    def close_chunk(self) -> None:
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + CRC_OFFSET)
        self.bio.write(crc.to_bytes(4, "little"))
        self.bio.seek(end)
        self.bio.flush()

    @property
    def pending_messages(self) -> bool:
        """Whether the open chunk holds messages (schemas and channels alone do not count)."""
        return bool(self.chunk.msgs)

    def flush(self) -> None:
        """Close the open chunk if it holds messages: they are then in the file."""
        if self.pending_messages:
            self.close_chunk()


class CrcWriter(Writer):
    """rosbags' rosbag2 ``Writer`` whose MCAP storage is :class:`CrcMcapWriter`."""

    STORAGE_PLUGINS: Mapping[StoragePlugin, type] = {
        **Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: CrcMcapWriter}
