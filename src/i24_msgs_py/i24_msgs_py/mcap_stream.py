"""A forgiving streaming reader of MCAP records: every complete message before a cut is read.

MCAP (https://mcap.dev/spec) is a sequence of ``opcode (u8) | length (u64) | content`` records
after an 8-byte magic.  This reader walks them in file order, expands chunks (zstd, lz4 or
uncompressed) and yields schemas, channels and messages.  Where the file ends early (a
recorder killed mid-write), it stops at the cut instead of failing: a partial chunk is
decompressed as far as its bytes go and its complete message records are still yielded, and
:attr:`McapStream.truncated` says what happened.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import lz4.frame
import zstandard

from i24_msgs_py.errors import BagError

__all__ = ["MAGIC", "McapChannel", "McapMessage", "McapSchema", "McapStream"]

MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x0F)
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_MSG_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


@dataclass(frozen=True)
class McapSchema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class McapChannel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class McapMessage:
    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


class _Cursor:
    """Little-endian field reader over one record's bytes."""

    def __init__(self, buf: bytes | memoryview) -> None:
        self.buf, self.pos = memoryview(buf), 0

    def take(self, st: struct.Struct) -> int:
        (value,) = st.unpack_from(self.buf, self.pos)
        self.pos += st.size
        return int(value)

    def string(self) -> str:
        n = self.take(_U32)
        self.pos += n
        return bytes(self.buf[self.pos - n:self.pos]).decode()

    def blob(self, length: struct.Struct = _U32) -> bytes:
        n = self.take(length)
        self.pos += n
        return bytes(self.buf[self.pos - n:self.pos])

    def string_map(self) -> dict[str, str]:
        end = self.take(_U32) + self.pos
        out = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


def _decompress(kind: str, data: bytes, size: int, partial: bool) -> bytes:
    if kind == "":
        return data
    if kind == "zstd":
        if partial:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == "lz4":
        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {kind!r}")


Record = McapSchema | McapChannel | McapMessage


class McapStream:
    """Iterate the schemas, channels and messages of one ``.mcap`` file in file order.

    Attributes:
        truncated: ``None`` while the file was whole, else a sentence saying where it was cut.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.truncated: str | None = None

    def __iter__(self) -> Iterator[Record]:
        try:
            f = self.path.open("rb")
        except OSError as exc:
            raise BagError(self.path, f"cannot open: {exc.strerror}") from None
        with f:
            if f.read(8) != MAGIC:
                raise BagError(self.path, "not an MCAP file (bad magic)")
            yield from self._records(f)

    def _cut(self, where: str) -> None:
        self.truncated = f"{self.path}: file ends early ({where}); read up to the cut"

    def _records(self, f: BinaryIO) -> Iterator[Record]:
        while True:
            head = f.read(9)
            if len(head) < 9:
                self._cut("inside a record header" if head else "before the footer")
                return
            opcode, length = head[0], _U64.unpack_from(head, 1)[0]
            body = f.read(length)
            whole = len(body) == length
            if opcode in (_OP_FOOTER, _OP_DATA_END):
                return
            if opcode == _OP_CHUNK:
                yield from self._chunk(body, whole)
            elif whole:
                record = self._parse(opcode, body)
                if record is not None:
                    yield record
            if not whole:
                self._cut(f"inside a record of opcode 0x{opcode:02x}")
                return

    def _chunk(self, body: bytes, whole: bool) -> Iterator[Record]:
        cur = _Cursor(body)
        try:
            _, _, size, _ = _CHUNK_HEAD.unpack_from(body, 0)
            cur.pos = _CHUNK_HEAD.size
            kind = cur.string()
            n = cur.take(_U64)
        except struct.error:
            return
        data = bytes(cur.buf[cur.pos:cur.pos + n])
        try:
            raw = _decompress(kind, data, size, partial=not whole or len(data) < n)
        except (ValueError, zstandard.ZstdError, RuntimeError) as exc:
            if whole:
                raise BagError(self.path, f"corrupt chunk: {exc}") from None
            return
        pos = 0
        while pos + 9 <= len(raw):
            opcode, length = raw[pos], _U64.unpack_from(raw, pos + 1)[0]
            if pos + 9 + length > len(raw):
                break
            record = self._parse(opcode, raw[pos + 9:pos + 9 + length])
            if record is not None:
                yield record
            pos += 9 + length

    @staticmethod
    def _parse(opcode: int, body: bytes | memoryview) -> Record | None:
        cur = _Cursor(body)
        if opcode == _OP_MESSAGE:
            channel, seq, log_time, pub_time = _MSG_HEAD.unpack_from(body, 0)
            return McapMessage(channel, seq, log_time, pub_time, bytes(body[_MSG_HEAD.size:]))
        if opcode == _OP_SCHEMA:
            sid = cur.take(_U16)
            return McapSchema(sid, cur.string(), cur.string(), cur.blob())
        if opcode == _OP_CHANNEL:
            cid, sid = cur.take(_U16), cur.take(_U16)
            return McapChannel(cid, sid, cur.string(), cur.string(), cur.string_map())
        return None
