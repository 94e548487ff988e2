"""Vectorized conversion between the array containers and ``i24_msgs`` message objects.

Two message back ends share one code path:

* :data:`RCLPY` builds the rosidl-generated classes of ``i24_msgs.msg`` (what rclpy publishes);
  array fields are filled from ``ndarray.tobytes()`` as ``array.array`` (the fast path of the
  generated setters: no per-element Python work).
* :class:`TypestoreBackend` builds the ``rosbags`` dataclasses of a type store (what the bag
  layer serializes without any ROS install); array fields are numpy arrays.

:func:`from_msg` reads either kind (and any object with the same field names).
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol, cast

import numpy as np

from i24_msgs_py.arrays import (
    ColumnSpec,
    Direction,
    HomographyRecord,
    HomographySource,
    ImageBoxesArray,
    RoadwayBoxesArray,
    TracksArray,
)
from i24_msgs_py.errors import FieldError

__all__ = [
    "MSG_TYPES",
    "RCLPY",
    "MessageBackend",
    "RclpyBackend",
    "TypestoreBackend",
    "from_msg",
    "stamp_to_ns",
    "to_msg",
]

#: Container class -> fully qualified ROS message type.
MSG_TYPES: dict[type, str] = {
    ImageBoxesArray: "i24_msgs/msg/ImageBoxes",
    RoadwayBoxesArray: "i24_msgs/msg/RoadwayBoxes",
    TracksArray: "i24_msgs/msg/Tracks",
    HomographyRecord: "i24_msgs/msg/Homography",
}
_BY_NAME: dict[str, Any] = {name.rsplit("/", 1)[-1]: cls for cls, name in MSG_TYPES.items()}
#: numpy dtype -> ``array.array`` typecode the rosidl setters accept as-is.
_TYPECODES = {"float32": "f", "float64": "d", "uint8": "B", "int8": "b", "uint64": "Q"}
_NS = 1_000_000_000


class MessageBackend(Protocol):
    """Builds message objects of one flavour (rclpy or rosbags)."""

    def new(self, msgtype: str, **fields: Any) -> Any: ...

    def column(self, spec: ColumnSpec, values: np.ndarray) -> Any: ...


class RclpyBackend:
    """Message objects of the rosidl-generated Python classes (needs the built ``i24_msgs``)."""

    @cached_property
    def _classes(self) -> dict[str, type]:
        from builtin_interfaces.msg import Time
        from std_msgs.msg import Header

        from i24_msgs import msg

        classes: dict[str, type] = {
            "builtin_interfaces/msg/Time": Time,
            "std_msgs/msg/Header": Header,
        }
        for name in _BY_NAME:
            classes[f"i24_msgs/msg/{name}"] = getattr(msg, name)
        return classes

    def new(self, msgtype: str, **fields: Any) -> Any:
        return self._classes[msgtype](**fields)

    def column(self, spec: ColumnSpec, values: np.ndarray) -> Any:
        if spec.dtype.kind == "O":
            return [str(v) for v in values]
        return array.array(_TYPECODES[spec.dtype.name], np.ascontiguousarray(values).tobytes())


@dataclass(frozen=True)
class TypestoreBackend:
    """Message objects of a ``rosbags`` type store (see :mod:`i24_msgs_py.typestore`)."""

    store: Any

    def new(self, msgtype: str, **fields: Any) -> Any:
        return self.store.types[msgtype](**fields)

    def column(self, spec: ColumnSpec, values: np.ndarray) -> Any:
        if spec.dtype.kind == "O":
            return [str(v) for v in values]
        return np.ascontiguousarray(values).reshape(-1)


RCLPY = RclpyBackend()


def _time(backend: MessageBackend, stamp_ns: int, what: str) -> Any:
    if stamp_ns < 0 or stamp_ns >= (2**31) * _NS:
        raise FieldError(what, f"stamp {stamp_ns} ns is outside the ROS time range")
    sec, nanosec = divmod(int(stamp_ns), _NS)
    return backend.new("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def stamp_to_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` (either back end) as integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def to_msg(data: Any, backend: MessageBackend = RCLPY, frame_id: str | None = None) -> Any:
    """Convert a container (:mod:`i24_msgs_py.arrays`) into a message object of ``backend``.

    Args:
        data: an ``ImageBoxesArray``, ``RoadwayBoxesArray``, ``TracksArray`` or
            ``HomographyRecord``.
        backend: :data:`RCLPY` (default) or a :class:`TypestoreBackend`.
        frame_id: ``header.frame_id``; default the camera id for image boxes, else ``roadway``.
    """
    msgtype = MSG_TYPES.get(type(data))
    if msgtype is None:
        raise TypeError(f"no i24_msgs message for {type(data).__name__}")
    short = msgtype.rsplit("/", 1)[-1]
    if isinstance(data, HomographyRecord):
        return backend.new(
            msgtype,
            camera_id=data.camera_id,
            direction=int(data.direction),
            h=data.h.reshape(9).copy(),
            p=data.p.reshape(12).copy(),
            valid_from=_time(backend, data.valid_from_ns, f"{short}.valid_from"),
            valid_until=_time(backend, data.valid_until_ns, f"{short}.valid_until"),
            source=int(data.source),
            valid=bool(data.valid),
        )
    fields = {spec.name: backend.column(spec, getattr(data, spec.name)) for spec in data.COLUMNS}
    if frame_id is None:
        frame_id = data.camera_id if isinstance(data, ImageBoxesArray) else "roadway"
    header = backend.new(
        "std_msgs/msg/Header",
        stamp=_time(backend, data.stamp_ns, f"{short}.header.stamp"),
        frame_id=frame_id,
    )
    if isinstance(data, ImageBoxesArray):
        fields["camera_id"] = data.camera_id
    return backend.new(msgtype, header=header, **fields)


def _flat(owner: str, spec: ColumnSpec, value: Any) -> np.ndarray:
    if spec.dtype.kind == "O":
        return np.array(list(value), dtype=object)
    flat = np.asarray(value, dtype=spec.dtype).reshape(-1)
    size = spec.item_size
    if flat.size % size:
        raise FieldError(f"{owner}.{spec.name}",
                         f"has {flat.size} values, not a multiple of {size}")
    return flat.reshape((-1, *spec.item_shape))


def _msg_name(msg: Any) -> str:
    name = type(msg).__name__
    if name in _BY_NAME:
        return name
    typename = getattr(msg, "__msgtype__", "")  # rosbags dataclasses
    return typename.rsplit("/", 1)[-1]


def from_msg(msg: Any) -> Any:
    """Convert an ``i24_msgs`` message object (rclpy or rosbags) into its container.

    Raises:
        FieldError: an array field has a length that does not fit the others, or corners are
            not a multiple of 16 values; the error names the field.
    """
    name = _msg_name(msg)
    cls = _BY_NAME.get(name)
    if cls is None:
        raise TypeError(f"not an i24_msgs message: {type(msg).__name__}")
    if cls is HomographyRecord:
        return HomographyRecord(
            camera_id=msg.camera_id,
            # the container checks both (a FieldError names a bad value)
            direction=cast(Direction, int(msg.direction)),
            h=np.asarray(msg.h, dtype=np.float64),
            p=np.asarray(msg.p, dtype=np.float64),
            valid_from_ns=stamp_to_ns(msg.valid_from),
            valid_until_ns=stamp_to_ns(msg.valid_until),
            source=cast(HomographySource, int(msg.source)),
            valid=bool(msg.valid),
        )
    kwargs: dict[str, Any] = {spec.name: _flat(name, spec, getattr(msg, spec.name))
                              for spec in cls.COLUMNS}
    kwargs["stamp_ns"] = stamp_to_ns(msg.header.stamp)
    if cls is ImageBoxesArray:
        kwargs["camera_id"] = msg.camera_id or msg.header.frame_id
    return cls(**kwargs)
