"""A numpy fast path from raw CDR bytes to an ImageBoxesArray (no message objects).

Raw subscriptions (``raw=True``) hand over the serialized bytes; decoding them here skips
rclpy's construction of a Python message (one ``array.array`` per field), which is most of
a subscriber's per-message cost.  Layout (XCDR1, little- or big-endian): ``header`` (stamp
sec int32, nanosec uint32, frame_id string), ``camera_id`` string, then the sequences
``float32[] corners``, ``uint8[] classes``, ``float32[] confidences``; each sequence is a
uint32 count aligned to 4, then its elements.
"""

from __future__ import annotations

import numpy as np

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.errors import FieldError

__all__ = ["decode_image_boxes"]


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
