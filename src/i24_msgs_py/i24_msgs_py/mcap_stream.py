"""A forgiving, checking streaming reader of MCAP records: every complete message before a cut
is read, nothing wrong is read silently.

MCAP (https://mcap.dev/spec) is a sequence of ``opcode (u8) | length (u64) | content`` records
after an 8-byte magic.  This reader walks them in file order, expands chunks (zstd, lz4 or
uncompressed) and yields schemas, channels and messages.

* A file that ends early (a recorder killed mid-write; no closing magic) is read up to the
  cut: a partial chunk is decompressed as far as its bytes go and its complete message
  records are still yielded (they cannot be CRC-checked), and :attr:`McapStream.truncated`
  says where.
* A whole chunk is checked before any of its records is yielded: the chunk fields fill the
  record, it decompresses to its stated size, its ``uncompressed_crc`` (where not 0, "not
  written") matches, its records fit.  A chunk that fails is skipped and named in
  :attr:`McapStream.problems` (the other chunks are still read: one bad sector does not cost a
  whole recording, and the problem list keeps it from being silent).
* Lengths are bounded before anything is allocated: a record longer than what is left of the
  file is a cut in an unfinished file; in a finished one (that ends in the magic) it, or an
  undefined opcode, is a :class:`BagError` (the framing is broken: nothing after it can be
  found).  Decompression runs in blocks and stops past the stated size.
* ``strict``: an unfinished file or a failing chunk raises :class:`BagError` instead.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import lz4.frame
import zstandard

from i24_msgs_py.errors import BagError

__all__ = ["MAGIC", "McapChannel", "McapMessage", "McapSchema", "McapStream", "Record"]

MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x0F)
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_MSG_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_BLOCK = 1 << 22   # decompression block: memory grows with the real output, never a claim
#: Whole chunks stating at most this size are decompressed in one call (a claim this small
#: may be allocated at once).
_ONE_SHOT = 1 << 26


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


Record = McapSchema | McapChannel | McapMessage


class _Malformed(Exception):
    """A field does not fit its record (internal; turned into a problem naming the place)."""


class _Cursor:
    """Little-endian field reader over one record's bytes; overruns raise :class:`_Malformed`."""

    def __init__(self, buf: bytes | memoryview, pos: int = 0) -> None:
        self.buf, self.pos = memoryview(buf), pos

    def take(self, st: struct.Struct) -> int:
        try:
            (value,) = st.unpack_from(self.buf, self.pos)
        except struct.error:
            raise _Malformed(f"a field at byte {self.pos} overruns the record") from None
        self.pos += st.size
        return int(value)

    def blob(self, length: struct.Struct = _U32) -> bytes:
        n = self.take(length)
        if self.pos + n > len(self.buf):
            raise _Malformed(f"a {n}-byte field at byte {self.pos} overruns the record")
        self.pos += n
        return bytes(self.buf[self.pos - n:self.pos])

    def string(self) -> str:
        try:
            return self.blob().decode()
        except UnicodeDecodeError:
            raise _Malformed(f"a string before byte {self.pos} is not UTF-8") from None

    def string_map(self) -> dict[str, str]:
        end = self.take(_U32) + self.pos
        if end > len(self.buf):
            raise _Malformed(f"a map at byte {self.pos} overruns the record")
        out = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


def _blocks(read: Callable[[int], bytes], size: int, partial: bool) -> bytes:
    """Read decompressed blocks until the end; more than ``size`` bytes is malformed."""
    parts, total = [], 0
    block = max(1, min(size + 1, _BLOCK))
    while True:
        try:
            part = read(block)
        except (zstandard.ZstdError, RuntimeError, EOFError) as exc:
            if partial:
                break
            raise _Malformed(f"cannot decompress ({exc})") from None
        if not part:
            break
        total += len(part)
        if total > size:
            raise _Malformed(f"decompresses to more than its stated {size} bytes")
        parts.append(part)
    return b"".join(parts)


def _inflate(kind: str, data: memoryview, size: int, partial: bool) -> bytes:
    """Decompress a chunk's records, in blocks (memory bounded by the real output)."""
    if kind == "":
        return bytes(data)
    if kind == "zstd":
        if not partial and size <= _ONE_SHOT:
            try:   # one call (no block copies); any doubt goes to the checking reader
                out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
                if len(out) == size:
                    return out
            except zstandard.ZstdError:
                pass
        return _blocks(zstandard.ZstdDecompressor().stream_reader(data).read, size, partial)
    if kind == "lz4":
        lz4d = lz4.frame.LZ4FrameDecompressor()
        pending = [data]

        def read(n: int) -> bytes:
            if lz4d.eof:
                return b""
            chunk = pending.pop() if pending else b""
            return lz4d.decompress(chunk, max_length=n)

        return _blocks(read, size, partial)
    raise _Malformed(f"unsupported compression {kind!r}")


def _parse(opcode: int, body: bytes | memoryview) -> Record | None:
    """One schema, channel or message record (others: None)."""
    cur = _Cursor(body)
    if opcode == _OP_MESSAGE:
        if len(body) < _MSG_HEAD.size:
            raise _Malformed(f"a {len(body)}-byte message record is shorter than its header")
        channel, seq, log_time, pub_time = _MSG_HEAD.unpack_from(body, 0)
        return McapMessage(channel, seq, log_time, pub_time, bytes(body[_MSG_HEAD.size:]))
    if opcode == _OP_SCHEMA:
        sid = cur.take(_U16)
        return McapSchema(sid, cur.string(), cur.string(), cur.blob())
    if opcode == _OP_CHANNEL:
        cid, sid = cur.take(_U16), cur.take(_U16)
        return McapChannel(cid, sid, cur.string(), cur.string(), cur.string_map())
    return None


def _chunk_records(raw: bytes, whole: bool) -> list[Record]:
    """The records of a decompressed chunk; a partial one stops at its first broken record."""
    out: list[Record] = []
    pos, view = 0, memoryview(raw)
    while pos < len(raw):
        try:
            if pos + 9 > len(raw):
                raise _Malformed(f"a record header at byte {pos} of the records is cut")
            opcode, length = raw[pos], _U64.unpack_from(raw, pos + 1)[0]
            if length > len(raw) - pos - 9:
                raise _Malformed(f"a record at byte {pos} of the records claims {length} "
                                 f"bytes, {len(raw) - pos - 9} remain")
            record = _parse(opcode, view[pos + 9:pos + 9 + length])
        except _Malformed:
            if whole:
                raise
            break
        if record is not None:
            out.append(record)
        pos += 9 + length
    return out


def _is_data_opcode(opcode: int) -> bool:
    """Defined (0x01 .. 0x0F) or private (0x80 ..) opcodes; others mean a broken framing."""
    return 0x01 <= opcode <= 0x0F or opcode >= 0x80


class McapStream:
    """Iterate the schemas, channels and messages of one ``.mcap`` file in file order.

    Args:
        path: the file.
        strict: raise :class:`BagError` for a truncated (unfinished) file or a bad chunk
            instead of reporting it.

    Attributes:
        truncated: ``None`` while the file was whole, else a sentence saying where it was cut.
        problems: every sentence about what was not read (the cut, each skipped chunk).
    """

    def __init__(self, path: str | Path, strict: bool = False) -> None:
        self.path = Path(path)
        self.strict = strict
        self.truncated: str | None = None
        self.problems: list[str] = []

    def __iter__(self) -> Iterator[Record]:
        try:
            f = self.path.open("rb")
        except OSError as exc:
            raise BagError(self.path, f"cannot open: {exc.strerror}") from None
        with f:
            magic = f.read(8)
            if magic != MAGIC:
                if not MAGIC.startswith(magic):
                    raise BagError(self.path, "not an MCAP file (bad magic)")
                if self.strict:   # empty or cut inside the magic: its writer wrote nothing
                    raise BagError(self.path, "the file was not closed (it is empty)")
                self._cut("before the end of the magic: the file is empty")
                return
            size = os.fstat(f.fileno()).st_size
            finished = _ends_in_magic(f, size)
            if self.strict and not finished:
                raise BagError(self.path, "the file was not closed (no closing magic: "
                                          "truncated); i24-bag reindex recovers it")
            yield from self._records(f, size, finished)

    def _cut(self, where: str) -> None:
        self.truncated = f"{self.path}: file ends early ({where}); read up to the cut"
        self.problems.append(self.truncated)
        if self.strict:
            raise BagError(self.path, f"file ends early ({where})")

    def _bad(self, where: str, why: str, skipped: str = "its messages are skipped") -> None:
        if self.strict:
            raise BagError(self.path, f"{where}: {why}")
        self.problems.append(f"{self.path}: {where}: {why}; {skipped}")

    def _records(self, f: BinaryIO, size: int, finished: bool) -> Iterator[Record]:
        pos = 8
        while True:   # every read stops at `size`: a file still being written is cut there
            head = f.read(max(0, min(9, size - pos)))
            if len(head) < 9:
                self._cut(f"inside a record header at byte {pos}" if head
                          else "before the footer")
                return
            opcode, length = head[0], _U64.unpack_from(head, 1)[0]
            left = size - pos - 9
            if not _is_data_opcode(opcode) or (finished and length > left):
                raise BagError(self.path, f"record at byte {pos}: opcode 0x{opcode:02x} "
                                          f"claims {length} bytes, {left} are left in the "
                                          "file: the file is corrupt from there on")
            body = f.read(min(length, left))
            whole = len(body) == length
            if opcode in (_OP_FOOTER, _OP_DATA_END):
                return
            yield from self._record(opcode, body, whole, pos)
            if not whole:
                self._cut(f"inside a record of opcode 0x{opcode:02x} at byte {pos}")
                return
            pos += 9 + length

    def _record(self, opcode: int, body: bytes, whole: bool, pos: int) -> Iterator[Record]:
        if opcode == _OP_CHUNK:
            yield from self._chunk(body, whole, pos)
            return
        if not whole:
            return
        try:
            record = _parse(opcode, body)
        except _Malformed as exc:
            self._bad(f"record at byte {pos}", str(exc), "it is skipped")
            return
        if record is not None:
            yield record

    def _chunk(self, body: bytes, whole: bool, pos: int) -> Iterator[Record]:
        try:
            records = self._chunk_checked(body, whole)
        except _Malformed as exc:
            if whole:
                self._bad(f"chunk at byte {pos}", str(exc))
            return
        yield from records

    def _chunk_checked(self, body: bytes, whole: bool) -> list[Record]:
        cur = _Cursor(body)
        _, _, size, crc = (cur.take(_U64), cur.take(_U64), cur.take(_U64), cur.take(_U32))
        kind = cur.string()
        n = cur.take(_U64)
        if whole and cur.pos + n != len(body):
            raise _Malformed(f"its records field ({n} bytes) does not fill the record "
                             f"({len(body) - cur.pos} bytes)")
        raw = _inflate(kind, cur.buf[cur.pos:cur.pos + n], size, partial=not whole)
        if whole:
            if len(raw) != size:
                raise _Malformed(f"decompresses to {len(raw)} bytes, not its stated {size}")
            if crc and zlib.crc32(raw) != crc:
                raise _Malformed(f"CRC mismatch (stored 0x{crc:08x}, computed "
                                 f"0x{zlib.crc32(raw):08x})")
        return _chunk_records(raw, whole)


def _ends_in_magic(f: BinaryIO, size: int) -> bool:
    """Whether the file was finished (a closing magic after the header); keeps the offset."""
    if size < 2 * len(MAGIC) + 9:
        return False
    here = f.tell()
    f.seek(size - len(MAGIC))
    tail = f.read(len(MAGIC))
    f.seek(here)
    return tail == MAGIC
