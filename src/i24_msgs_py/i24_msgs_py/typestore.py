"""A ``rosbags`` type store that knows the ``i24_msgs`` types: bags without a ROS install.

The message definitions are read from the ``.msg`` files of the ``i24_msgs`` package: the
installed copy under ``<prefix>/share/i24_msgs/msg``, else the source tree beside this package,
else the folder named by ``I24_MSGS_DIR``.  (A bag also carries its own schemas; the reader
registers those, so reading needs none of these files.)
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from i24_msgs_py.errors import I24Error

__all__ = ["deserialize_cdr", "find_msg_dir", "i24_typestore", "register_msgdefs"]

_PACKAGE = "i24_msgs"


def find_msg_dir() -> Path:
    """The folder holding the ``i24_msgs`` ``.msg`` files.

    Raises:
        I24Error: when none of the candidate folders exists.
    """
    candidates = []
    if os.environ.get("I24_MSGS_DIR"):
        candidates.append(Path(os.environ["I24_MSGS_DIR"]))
    candidates += [
        Path(sys.prefix) / "share" / _PACKAGE / "msg",
        Path(__file__).resolve().parents[2] / _PACKAGE / "msg",
    ]
    for path in candidates:
        if (path / "ImageBoxes.msg").is_file():
            return path
    tried = ", ".join(str(p) for p in candidates)
    raise I24Error(f"i24_msgs .msg files not found (tried {tried}); set I24_MSGS_DIR")


def register_msgdefs(store: Any, msgdefs: dict[str, str]) -> None:
    """Register ``{"pkg/msg/Name": msg text}`` definitions that the store does not know yet."""
    types: dict[str, Any] = {}
    for typename, text in msgdefs.items():
        if typename not in store.types:
            types.update(get_types_from_msg(text, typename))
    if types:
        store.register(types)


@lru_cache(maxsize=1)
def i24_typestore() -> Any:
    """The Jazzy type store plus the ``i24_msgs`` messages (cached; treat as read-only)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = find_msg_dir()
    register_msgdefs(
        store,
        {f"{_PACKAGE}/msg/{p.stem}": p.read_text() for p in sorted(msg_dir.glob("*.msg"))},
    )
    return store


#: Fast DDS (as shipped in the Jazzy wheels) pads a serialized message to a multiple of 8 with
#: uninitialized bytes; rosbags' own check allows only 3 trailing bytes.
_MAX_TRAILING_PADDING = 7


def deserialize_cdr(store: Any, data: bytes | memoryview, msgtype: str) -> Any:
    """Deserialize little- or big-endian CDR like ``store.deserialize_cdr``, but accept the
    up-to-7 trailing padding bytes that rclpy's serializer leaves (see above).

    Raises:
        SerdeError: on a bad encapsulation header, malformed data or a size mismatch.
    """
    if len(data) < 4 or bytes(data[:2]) not in {b"\x00\x00", b"\x00\x01"}:
        raise SerdeError(f"invalid or unsupported CDR encapsulation for {msgtype!r}")
    msgdef = store.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    try:
        message, pos = func(memoryview(data)[4:], 0, msgdef.cls, store)
    except (ValueError, UnicodeDecodeError) as exc:  # struct.error is a ValueError too
        raise SerdeError(f"could not deserialize {msgtype!r}: {exc}") from exc
    if pos + 4 + _MAX_TRAILING_PADDING < len(data):
        raise SerdeError(f"CDR size mismatch for {msgtype!r}: {len(data) - 4 - pos} bytes "
                         "left over")
    return message
