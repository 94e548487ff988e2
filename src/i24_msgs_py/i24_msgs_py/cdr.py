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
from collections.abc import Mapping, Sequence

import numpy as np

from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray, TracksArray
from i24_msgs_py.errors import FieldError

__all__ = ["decode_image_boxes", "decode_roadway_boxes", "decode_tracks",
           "encode_image_boxes_batch", "encode_image_boxes_columns", "encode_roadway_boxes",
           "encode_roadway_columns", "encode_tracks", "image_boxes_batch_frames",
           "image_boxes_columns"]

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
    head = [_header(stamp_ns, frame_id), struct.pack("<I", n), _cdr_string(camera_id) * n]
    return _with_sequences(head, "RoadwayBoxes", _ROADWAY_ARRAYS, columns, n)


def encode_tracks(tracks: TracksArray, frame_id: str = "roadway") -> bytes:
    """``i24_msgs/msg/Tracks`` as little-endian CDR bytes from the container's columns (the
    bytes rosbags' serializer writes; for a node to publish raw)."""
    columns = {name: getattr(tracks, name) for name, _ in _TRACKS_ARRAYS}
    return _with_sequences([_header(tracks.stamp_ns, frame_id)], "Tracks", _TRACKS_ARRAYS,
                           columns, len(tracks))


def _header(stamp_ns: int, frame_id: str) -> bytes:
    """The encapsulation (little-endian CDR) and a ``std_msgs/Header``."""
    sec, nanosec = divmod(int(stamp_ns), _NS)
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nanosec) + _cdr_string(frame_id)


def _with_sequences(parts: list[bytes], owner: str, arrays: tuple[tuple[str, str], ...],
                    columns: Mapping[str, np.ndarray], n: int | None) -> bytes:
    """``parts`` (the encapsulation, then fields that end 4-aligned) followed by one
    sequence per ``(name, dtype)`` of ``arrays``, each aligned as CDR wants: of ``n`` values
    each, or (``n`` None) of however many each column has."""
    size = sum(len(p) for p in parts) - 4            # offsets count after the encapsulation
    for name, dtype in arrays:
        values = np.ascontiguousarray(columns[name], dtype).reshape(-1)
        if n is not None and len(values) != n:
            raise FieldError(f"{owner}.{name}", f"has {len(values)} entries, expected {n}")
        count = struct.pack("<I", len(values))
        item = values.itemsize
        pad = -size % 4
        parts += [_PAD[pad], count]
        size += pad + 4
        if n and item > 4:
            pad = -size % item
            parts.append(_PAD[pad])
            size += pad
        parts.append(values.tobytes())
        size += len(values) * item
    return b"".join(parts)


def encode_image_boxes_columns(stamp_ns: int, camera_id: str, corners: np.ndarray,
                               classes: np.ndarray, confidences: np.ndarray) -> bytes:
    """``i24_msgs/msg/ImageBoxes`` as little-endian CDR bytes from bare arrays (``corners``
    (N, 8, 2) px, ``classes`` (N,), ``confidences`` (N,); cast to float32 / uint8), the
    header's frame id the camera id (as :func:`~i24_msgs_py.convert.to_msg` writes it): for
    writers that make millions of messages (the corridor-scale simulator)."""
    n = len(classes)
    corners = np.ascontiguousarray(corners, "<f4")
    if corners.shape != (n, 8, 2) or len(confidences) != n:
        raise FieldError("ImageBoxes", f"corners {corners.shape}, classes ({n},) and "
                         f"confidences ({len(confidences)},) disagree")
    sec, nanosec = divmod(int(stamp_ns), _NS)
    name = _cdr_string(camera_id)
    head = b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nanosec) + name + name
    # every part so far is a multiple of 4 long: the counts need no padding before them
    cls = np.ascontiguousarray(classes, "u1").tobytes()
    return b"".join((head, struct.pack("<I", 16 * n), corners.tobytes(), struct.pack("<I", n),
                     cls, _PAD[-n % 4], struct.pack("<I", n),
                     np.ascontiguousarray(confidences, "<f4").tobytes()))


def image_boxes_columns(data: bytes | memoryview
                        ) -> tuple[int, str, np.ndarray, np.ndarray, np.ndarray]:
    """``ImageBoxes`` CDR bytes as bare arrays, for readers of millions of messages (no
    container, no per-field closures): ``(stamp_ns, camera_id, corners (N, 8, 2) float32,
    classes (N,) uint8, confidences (N,) float32)``, read-only views of ``data``.

    Raises:
        FieldError: not a well-formed ImageBoxes (names the field).
    """
    buf = memoryview(data)
    if len(buf) < 16 or bytes(buf[:2]) != b"\x00\x01":
        box = decode_image_boxes(buf)   # big-endian or malformed: the careful decoder
        return box.stamp_ns, box.camera_id, box.corners, box.classes, box.confidences
    try:
        sec, nanosec, n_frame = struct.unpack_from("<iII", buf, 4)
        pos = 16 + n_frame + (-n_frame % 4)
        (n_cam,) = struct.unpack_from("<I", buf, pos)
        camera_id = bytes(buf[pos + 4:pos + 3 + n_cam]).decode() if n_cam else ""
        if not camera_id:
            camera_id = bytes(buf[16:15 + n_frame]).decode() if n_frame else ""
        pos += 4 + n_cam + (-n_cam % 4)
        (n_corner,) = struct.unpack_from("<I", buf, pos)
        corners = np.frombuffer(buf, "<f4", n_corner, pos + 4)
        pos += 4 + 4 * n_corner
        (n,) = struct.unpack_from("<I", buf, pos)
        classes = np.frombuffer(buf, "u1", n, pos + 4)
        pos += 4 + n + (-n % 4)
        (n_conf,) = struct.unpack_from("<I", buf, pos)
        confidences = np.frombuffer(buf, "<f4", n_conf, pos + 4)
    except (struct.error, ValueError, UnicodeDecodeError):
        decode_image_boxes(buf)   # raises the FieldError that names the field
        raise
    if n_corner != 16 * n or n_conf != n:
        raise FieldError("ImageBoxes", f"{n_corner} corner values, {n} classes and {n_conf} "
                         "confidences disagree")
    return sec * _NS + nanosec, camera_id, corners.reshape(n, 8, 2), classes, confidences


_TRACKS_ARRAYS = (("ids", "<u8"), ("x", "<f8"), ("y", "<f4"), ("length", "<f4"),
                  ("width", "<f4"), ("height", "<f4"), ("speed", "<f4"), ("direction", "i1"),
                  ("classes", "u1"), ("confidences", "<f4"), ("status", "u1"))


def decode_tracks(data: bytes | memoryview) -> TracksArray:
    """``i24_msgs/msg/Tracks`` little-endian CDR bytes as a :class:`TracksArray` (one
    read-only ``frombuffer`` view per field, no copy): for readers of hours of frames.

    Raises:
        FieldError: not a well-formed little-endian Tracks (names the field).
    """
    buf = memoryview(data)
    if len(buf) < 16 or bytes(buf[:2]) != b"\x00\x01":
        raise FieldError("Tracks", "not little-endian CDR (bad encapsulation header)")
    try:
        sec, nanosec, n_frame = struct.unpack_from("<iII", buf, 4)
        columns = _read_sequences(buf, 16 + n_frame, "Tracks", _TRACKS_ARRAYS)
    except struct.error:
        raise FieldError("Tracks", "truncated") from None
    sizes = {len(v) for v in columns.values()}
    if len(sizes) > 1:
        raise FieldError("Tracks", f"its arrays differ in length ({sorted(sizes)})")
    # every column is a read-only view of the message in its field's dtype: nothing left
    # for the container's validation to check
    return TracksArray.trusted(stamp_ns=sec * _NS + nanosec, **columns)


def _read_sequences(buf: memoryview, pos: int, owner: str,
                    arrays: tuple[tuple[str, str], ...]) -> dict[str, np.ndarray]:
    """The sequences ``arrays`` (name, little-endian dtype) of a message from offset
    ``pos`` on, each a read-only view of ``buf``: a uint32 count aligned to 4, its values
    aligned to their size.  Raises FieldError (or struct.error when the counts run out)."""
    columns = {}
    for name, dtype in arrays:
        pos += -(pos - 4) % 4
        (n,) = struct.unpack_from("<I", buf, pos)
        pos += 4
        item = np.dtype(dtype).itemsize
        if n and item > 4:
            pos += -(pos - 4) % item
        if pos + n * item > len(buf):
            raise FieldError(f"{owner}.{name}", f"has {n} entries but the data is shorter")
        columns[name] = np.frombuffer(buf, dtype, n, pos)
        pos += n * item
    return columns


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


def decode_roadway_boxes(data: bytes | memoryview) -> RoadwayBoxesArray:
    """``i24_msgs/msg/RoadwayBoxes`` little-endian CDR bytes as a :class:`RoadwayBoxesArray`
    (read-only views of ``data``).  ``camera_ids`` is read as one block when every box names
    the same camera (what the projector writes: one bytes comparison, no loop per box);
    otherwise, and for big-endian data, the message goes through rosbags' deserializer.

    Raises:
        FieldError: not a well-formed RoadwayBoxes (names the field).
    """
    buf = memoryview(data)
    if len(buf) < 16 or bytes(buf[:2]) != b"\x00\x01":
        return _roadway_boxes_slow(buf)
    try:
        sec, nanosec, n_frame = struct.unpack_from("<iII", buf, 4)
        pos = 16 + n_frame + (-n_frame % 4)
        (n,) = struct.unpack_from("<I", buf, pos)
        pos += 4
        camera = ""
        if n:
            (n_cam,) = struct.unpack_from("<I", buf, pos)
            one = bytes(buf[pos:pos + 4 + n_cam + (-n_cam % 4)])
            if bytes(buf[pos:pos + len(one) * n]) != one * n:
                return _roadway_boxes_slow(buf)   # boxes of several cameras
            camera = one[4:3 + n_cam].decode()
            pos += len(one) * n
        columns = _read_sequences(buf, pos, "RoadwayBoxes", _ROADWAY_ARRAYS)
        if any(len(v) != n for v in columns.values()):
            raise FieldError("RoadwayBoxes", f"its arrays differ from its {n} camera ids")
    except (struct.error, UnicodeDecodeError):
        raise FieldError("RoadwayBoxes", "truncated or not UTF-8") from None
    return RoadwayBoxesArray.trusted(stamp_ns=sec * _NS + nanosec,
                                     camera_ids=np.full(n, camera, dtype=object), **columns)


def _roadway_boxes_slow(buf: memoryview) -> RoadwayBoxesArray:
    from i24_msgs_py.convert import from_msg
    from i24_msgs_py.typestore import deserialize_cdr, i24_typestore

    try:
        msg = deserialize_cdr(i24_typestore(), bytes(buf), "i24_msgs/msg/RoadwayBoxes")
    except FieldError:
        raise
    except Exception as exc:  # rosbags raises plain errors on malformed data
        raise FieldError("RoadwayBoxes", f"not well-formed CDR ({exc})") from None
    return from_msg(msg)


_BATCH_ARRAYS = (("counts", "<u4"), ("corners", "<f4"), ("classes", "u1"),
                 ("confidences", "<f4"))
_STAMP = np.dtype([("sec", "<i4"), ("nanosec", "<u4")])


def encode_image_boxes_batch(stamp_ns: int, camera_ids: Sequence[str], stamps_ns: np.ndarray,
                             counts: np.ndarray, corners: np.ndarray, classes: np.ndarray,
                             confidences: np.ndarray) -> bytes:
    """``i24_msgs/msg/ImageBoxesBatch`` as little-endian CDR bytes: F frames (``camera_ids``,
    ``stamps_ns`` (F,) capture times, ``counts`` (F,) boxes each), their N boxes in frame
    order (``corners`` (N, 8, 2) px, ``classes`` (N,), ``confidences`` (N,))."""
    f, n = len(camera_ids), int(np.sum(counts))
    if len(stamps_ns) != f or len(counts) != f or len(corners) != n or \
            len(classes) != n or len(confidences) != n:
        raise FieldError("ImageBoxesBatch", f"{f} camera ids, {len(stamps_ns)} stamps, "
                         f"{len(counts)} counts; {n} boxes counted, {len(corners)} corners, "
                         f"{len(classes)} classes, {len(confidences)} confidences")
    stamps = np.zeros(f, _STAMP)
    stamps["sec"], stamps["nanosec"] = np.divmod(np.asarray(stamps_ns, np.int64), _NS)
    parts = [_header(stamp_ns, ""), struct.pack("<I", f),
             *(_cdr_string(c) for c in camera_ids), struct.pack("<I", f), stamps.tobytes()]
    columns = {"counts": counts, "corners": corners, "classes": classes,
               "confidences": confidences}
    return _with_sequences(parts, "ImageBoxesBatch", _BATCH_ARRAYS, columns, None)


def image_boxes_batch_frames(data: bytes | memoryview
                             ) -> list[tuple[int, str, np.ndarray, np.ndarray, np.ndarray]]:
    """``ImageBoxesBatch`` little-endian CDR bytes as its frames, each as
    :func:`image_boxes_columns` gives one ImageBoxes: ``(stamp_ns, camera_id, corners
    (n, 8, 2), classes (n,), confidences (n,))``, read-only views of ``data`` (a loop per
    frame, none per box).

    Raises:
        FieldError: not a well-formed ImageBoxesBatch (names the field).
    """
    buf = memoryview(data)
    if len(buf) < 16 or bytes(buf[:2]) != b"\x00\x01":
        raise FieldError("ImageBoxesBatch", "not little-endian CDR (bad encapsulation header)")
    try:
        (n_frame,) = struct.unpack_from("<I", buf, 12)
        pos = 16 + n_frame + (-n_frame % 4)
        (f,) = struct.unpack_from("<I", buf, pos)
        pos += 4
        cameras = []
        for _ in range(f):
            (k,) = struct.unpack_from("<I", buf, pos)
            cameras.append(bytes(buf[pos + 4:pos + 3 + k]).decode())
            pos += 4 + k + (-k % 4)
        (f_stamps,) = struct.unpack_from("<I", buf, pos)
        stamps = np.frombuffer(buf, _STAMP, f_stamps, pos + 4)
        cols = _read_sequences(buf, pos + 4 + f_stamps * _STAMP.itemsize, "ImageBoxesBatch",
                               _BATCH_ARRAYS)
    except (struct.error, ValueError, UnicodeDecodeError):
        raise FieldError("ImageBoxesBatch", "truncated or not UTF-8") from None
    counts = cols["counts"].astype(np.int64)
    n = int(counts.sum())
    if f_stamps != f or len(counts) != f or len(cols["corners"]) != 16 * n or \
            len(cols["classes"]) != n or len(cols["confidences"]) != n:
        raise FieldError("ImageBoxesBatch", f"{f} cameras, {f_stamps} stamps, {len(counts)} "
                         f"counts ({n} boxes), {len(cols['corners'])} corner values, "
                         f"{len(cols['classes'])} classes, {len(cols['confidences'])} "
                         "confidences disagree")
    corners = cols["corners"].reshape(n, 8, 2)
    ends = np.cumsum(counts).tolist()
    starts = [0, *ends[:-1]][:len(ends)]
    times = (stamps["sec"].astype(np.int64) * _NS + stamps["nanosec"]).tolist()
    return [(t, cam, corners[a:b], cols["classes"][a:b], cols["confidences"][a:b])
            for t, cam, a, b in zip(times, cameras, starts, ends, strict=True)]
