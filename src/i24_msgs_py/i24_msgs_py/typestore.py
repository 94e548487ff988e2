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

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from i24_msgs_py.errors import I24Error

__all__ = ["find_msg_dir", "i24_typestore", "register_msgdefs"]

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
