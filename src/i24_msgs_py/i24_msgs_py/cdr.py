"""Numpy fast paths between raw CDR bytes and containers (no message objects): decoding
ImageBoxes, encoding RoadwayBoxes.

Raw subscriptions (``raw=True``) hand over the serialized bytes; decoding them here skips
rclpy's construction of a Python message (one ``array.array`` per field), which is most of
a subscriber's per-message cost.  Layout (XCDR1, little- or big-endian): ``header`` (stamp
sec int32, nanosec uint32, frame_id string), ``camera_id`` string, then the sequences
``float32[] corners``, ``uint8[] classes``, ``float32[] confidences``; each sequence is a
uint32 count aligned to 4, then its elements.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping

import numpy as np

from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray
from i24_msgs_py.errors import FieldError

__all__ = ["decode_image_boxes", "encode_roadway_boxes", "encode_roadway_columns"]

_NS = 1_000_000_000
_PAD = tuple(b"\x00" * k for k in range(8))
_ROADWAY_ARRAYS = (("x", "<f8"), ("y", "<f4"), ("length", "<f4"), ("width", "<f4"),
                   ("height", "<f4"), ("direction", "i1"), ("classes", "u1"),
                   ("confidences", "<f4"))


@functools.lru_cache(maxsize=64)
def _cdr_string(text: str) -> bytes:
    """A CDR string (uint32 length with the NUL, bytes, NUL), padded to 4 bytes."""
    raw = text.encode() + b"\x00"
    return struct.pack("<I", len(raw)) + raw + b"\x00" * (-len(raw) % 4)


def encode_roadway_boxes(boxes: RoadwayBoxesArray, frame_id: str = "roadway") -> bytes | None:
    """``i24_msgs/msg/RoadwayBoxes`` as little-endian CDR bytes, built from the arrays at
    once (rosbags' serializer spends most of its time on ``string[] camera_ids``).

    Returns None where the camera ids are not all the same (the caller then serializes the
    usual way)."""
    ids = set(boxes.camera_ids.tolist())
    if len(ids) > 1:
        return None
    columns = {name: getattr(boxes, name) for name, _ in _ROADWAY_ARRAYS}
    return encode_roadway_columns(boxes.stamp_ns, columns, ids.pop() if ids else "", frame_id)


def encode_roadway_columns(stamp_ns: int, columns: Mapping[str, np.ndarray],
                           camera_id: str = "", frame_id: str = "roadway") -> bytes:
    """The same from bare columns (``x``, ``y``, ``length``, ``width``, ``height``,
    ``direction``, ``classes``, ``confidences``, each (N,), cast to the message's dtypes as
    :class:`RoadwayBoxesArray` does), every box from ``camera_id``: for writers that hold
    their rows as arrays already."""
    n = len(columns["x"])
    sec, nanosec = divmod(int(stamp_ns), _NS)
    count = struct.pack("<I", n)
    parts = [b"\x00\x01\x00\x00", struct.pack("<iI", sec, nanosec), _cdr_string(frame_id),
             count, _cdr_string(camera_id) * n]
    size = sum(len(p) for p in parts) - 4            # offsets count after the encapsulation
    for name, dtype in _ROADWAY_ARRAYS:
        values = np.ascontiguousarray(columns[name], dtype)
        if len(values) != n:
            raise FieldError(f"RoadwayBoxes.{name}", f"has {len(values)} entries, expected {n}")
        item = values.itemsize
        pad = -size % 4
        parts += [_PAD[pad], count]
        size += pad + 4
        if n and item > 4:
            pad = -size % item
            parts.append(_PAD[pad])
            size += pad
        parts.append(values.tobytes())
        size += n * item
    return b"".join(parts)


def decode_image_boxes(data: bytes | memoryview) -> ImageBoxesArray:
    """Decode ``i24_msgs/msg/ImageBoxes`` CDR bytes.

    Raises:
        FieldError: the bytes are not a well-formed ImageBoxes (names the field).
    """
    buf = memoryview(data)
    if len(buf) < 4 or bytes(buf[:2]) not in (b"\x00\x00", b"\x00\x01"):
        raise FieldError("ImageBoxes", "not CDR (bad encapsulation header)")
    little = buf[1] == 1
    u4 = np.dtype("<u4" if little else ">u4")
    pos = 4

    def align4() -> None:
        nonlocal pos
        pos += (-(pos - 4)) % 4

    def uint32(name: str) -> int:
        nonlocal pos
        align4()
        if pos + 4 > len(buf):
            raise FieldError(f"ImageBoxes.{name}", "truncated")
        value = int(np.frombuffer(buf, u4, 1, pos)[0])
        pos += 4
        return value

    def string(name: str) -> str:
        nonlocal pos
        n = uint32(name)
        if pos + n > len(buf):
            raise FieldError(f"ImageBoxes.{name}", "truncated")
        text = bytes(buf[pos:pos + n]).rstrip(b"\x00").decode()
        pos += n
        return text

    def sequence(name: str, dtype: str) -> np.ndarray:
        nonlocal pos
        n = uint32(name)
        dt = np.dtype(dtype).newbyteorder("<" if little else ">")
        if pos + n * dt.itemsize > len(buf):
            raise FieldError(f"ImageBoxes.{name}", f"has {n} entries but the data is shorter")
        out = np.frombuffer(buf, dt, n, pos)
        pos += n * dt.itemsize
        return out

    sec, nanosec = uint32("header.stamp.sec"), uint32("header.stamp.nanosec")
    frame_id = string("header.frame_id")
    camera_id = string("camera_id")
    corners = sequence("corners", "f4")
    if corners.size % 16:
        raise FieldError("ImageBoxes.corners", f"has {corners.size} values, not a multiple of 16")
    classes = sequence("classes", "u1")
    confidences = sequence("confidences", "f4")
    return ImageBoxesArray(stamp_ns=sec * 1_000_000_000 + nanosec,
                           camera_id=camera_id or frame_id,
                           corners=corners.reshape(-1, 8, 2), classes=classes,
                           confidences=confidences)
