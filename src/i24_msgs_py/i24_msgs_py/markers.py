"""Tracks as a ``visualization_msgs/MarkerArray`` (RViz, Foxglove), encoded from columns.

One message holds a ``DELETEALL`` of the ``tracks`` namespace, then one ``CUBE`` per track
in the ``roadway`` frame: centred half a length ahead of the back-bottom-centre reference
point, the track's length, width and height, blue eastbound and orange westbound, its id
the track's (mod 2^31).  Building thousands of rclpy ``Marker`` objects a second costs more
than all the tracking, so the CDR bytes are written at once: with these fixed strings and
empty sequences every marker has the same 229-byte layout and starts 4 bytes past an
8-byte boundary (232 bytes apart), so the array is one numpy record per marker.  The
offsets below are checked against rosbags' serializer in the tests.
"""

from __future__ import annotations

import struct

import numpy as np

from i24_msgs_py.arrays import TracksArray

__all__ = ["EB_RGBA", "MARKER_NAMESPACE", "WB_RGBA", "encode_track_markers"]

MARKER_NAMESPACE = "tracks"
EB_RGBA = (0.2, 0.6, 1.0, 0.8)
WB_RGBA = (1.0, 0.4, 0.2, 0.8)
_CUBE, _ADD, _DELETEALL = 1, 0, 3
_FRAME = "roadway"
_SIZE, _STRIDE = 229, 232

# one marker, starting at an offset = 4 (mod 8) of the CDR stream; strings: "roadway",
# "tracks", then six empty ones; every sequence empty
_RECORD = np.dtype({
    "names": ["sec", "nanosec", "frame_len", "frame", "ns_len", "ns", "id", "type",
              "action", "position", "orientation", "scale", "color", "empty"],
    "formats": ["<i4", "<u4", "<u4", "S8", "<u4", "S7", "<i4", "<i4", "<i4", ("<f8", 3),
                ("<f8", 4), ("<f8", 3), ("<f4", 4), ("u1", 89)],
    "offsets": [0, 4, 8, 12, 20, 24, 32, 36, 40, 44, 68, 100, 124, 140],
    "itemsize": _STRIDE})
_ONE = struct.pack("<I", 1)
# lifetime (0, 0), frame_locked, pad, points / colors counts, texture_resource "",
# texture (stamp 0, frame_id "", format "", data []), uv_coordinates [], text "",
# mesh_resource "", mesh_file (filename "", data []), mesh_use_embedded_materials
_TAIL = (b"\x00" * 8 + b"\x00" + b"\x00" * 3 + b"\x00" * 8 + _ONE + b"\x00" * 4
         + b"\x00" * 8 + _ONE + b"\x00" * 4 + _ONE + b"\x00" * 4 + b"\x00" * 8
         + _ONE + b"\x00" * 4 + _ONE + b"\x00" * 4 + _ONE + b"\x00" * 4 + b"\x00" * 4
         + b"\x00")


def encode_track_markers(tracks: TracksArray) -> bytes:
    """The MarkerArray of ``tracks`` as little-endian CDR bytes (see the module doc)."""
    n = len(tracks)
    rec = np.zeros(n + 1, _RECORD)
    sec, nanosec = divmod(int(tracks.stamp_ns), 1_000_000_000)
    rec["sec"], rec["nanosec"] = sec, nanosec
    rec["frame_len"], rec["frame"] = len(_FRAME) + 1, _FRAME.encode()
    rec["ns_len"], rec["ns"] = len(MARKER_NAMESPACE) + 1, MARKER_NAMESPACE.encode()
    rec["action"][0] = _DELETEALL
    body = rec[1:]
    body["id"] = (np.asarray(tracks.ids, np.uint64) % np.uint64(2**31)).astype(np.int32)
    body["type"], body["action"] = _CUBE, _ADD
    length, width, height = (np.asarray(v, np.float64) for v in (
        tracks.length, tracks.width, tracks.height))
    body["position"] = np.column_stack([
        tracks.x + 0.5 * np.asarray(tracks.direction, np.float64) * length,
        np.asarray(tracks.y, np.float64), height / 2])
    body["orientation"][:, 3] = 1.0
    body["scale"] = np.column_stack([length, width, height])
    body["color"] = np.where((np.asarray(tracks.direction) > 0)[:, None], EB_RGBA, WB_RGBA)
    raw = rec.view(np.uint8).reshape(n + 1, _STRIDE)
    raw[:, 140:_SIZE] = np.frombuffer(_TAIL, np.uint8)
    return b"\x00\x01\x00\x00" + struct.pack("<I", n + 1) + raw.tobytes()[:-(_STRIDE - _SIZE)]
