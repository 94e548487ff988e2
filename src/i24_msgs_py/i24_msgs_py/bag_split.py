"""A rosbag2 folder split into several ``.mcap`` files, as ``ros2 bag record
--max-bag-size / --max-bag-duration`` makes them (``<name>_0.mcap``, ``<name>_1.mcap``, ...,
one ``metadata.yaml`` naming them all in order).

Each file is a complete MCAP (its own schemas, channels, summary and footer), written by a
:class:`~i24_msgs_py.bag.BagWriter` in a hidden folder and moved into place when it is
full, so a reader sees only finished files.  :class:`~i24_msgs_py.bag.BagReader` reads the
files in the metadata's order.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import yaml

from i24_msgs_py.bag import BagWriter
from i24_msgs_py.errors import BagError

__all__ = ["SplitBagWriter"]

#: How many writes pass between two checks of the open file's size.
_SIZE_CHECK_EVERY = 512


class SplitBagWriter:
    """Write a new rosbag2 folder whose messages go to a new file whenever the current one
    exceeds ``max_bytes`` or spans more than ``max_duration_ns`` of log time (either may be
    None).  The interface of :class:`~i24_msgs_py.bag.BagWriter`; use as a context manager.
    """

    def __init__(self, path: str | Path, *, max_bytes: int | None = None,
                 max_duration_ns: int | None = None, compress: bool = True) -> None:
        self.path = Path(path)
        for name, value in (("max_bytes", max_bytes), ("max_duration_ns", max_duration_ns)):
            if value is not None and value <= 0:
                raise BagError(self.path, f"{name}: must be > 0, got {value}")
        if self.path.exists():
            raise BagError(self.path, "exists already; not overwriting (remove it or choose "
                                      "another)")
        self.path.mkdir(parents=True)
        self.max_bytes, self.max_duration_ns = max_bytes, max_duration_ns
        self.compress = compress
        self.files: list[Path] = []
        self._metas: list[dict[str, Any]] = []   # each finished file's own metadata
        self._topics: dict[str, str] = {}
        self._part: BagWriter | None = None
        self._part_start_ns: int | None = None
        self._since_check = 0
        self.count = 0
        self.store = self._open().store

    def _open(self) -> BagWriter:
        part = BagWriter(self.path / f".part_{len(self.files)}", compress=self.compress)
        for topic, msgtype in self._topics.items():
            part.add_topic(topic, msgtype)
        self._part, self._part_start_ns = part, None
        return part

    def _finish_part(self) -> None:
        part, self._part = self._part, None
        if part is None:
            return
        part.close()
        (src,) = part.path.glob("*.mcap")
        dst = self.path / f"{self.path.name}_{len(self.files)}.mcap"
        src.replace(dst)
        self.files.append(dst)
        self._metas.append(yaml.safe_load((part.path / "metadata.yaml").read_text())
                           ["rosbag2_bagfile_information"])
        shutil.rmtree(part.path)

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` of ``msgtype`` (in this file and every later one)."""
        assert self._part is not None
        self._part.add_topic(topic, msgtype)
        self._topics[topic] = msgtype

    def _roll_if_due(self, log_time_ns: int) -> None:
        part = self._part
        assert part is not None
        if self._part_start_ns is None:
            self._part_start_ns = log_time_ns
            return
        due = (self.max_duration_ns is not None
               and log_time_ns - self._part_start_ns >= self.max_duration_ns)
        self._since_check += 1
        if not due and self.max_bytes is not None and self._since_check >= _SIZE_CHECK_EVERY:
            self._since_check = 0
            storage = part._storage()   # the file so far + the open chunk (uncompressed)
            due = storage.bio.tell() + storage.chunk.bio.tell() >= self.max_bytes
        if due:
            self._finish_part()
            self._open()
            self._part_start_ns = log_time_ns

    def write_raw(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Append one CDR-serialized message to a declared topic."""
        self._roll_if_due(log_time_ns)
        assert self._part is not None
        self._part.write_raw(topic, log_time_ns, data)
        self.count += 1

    def write(self, topic: str, log_time_ns: int, message: Any, msgtype: str | None = None
              ) -> None:
        """Serialize and append (as :meth:`BagWriter.write`)."""
        self._roll_if_due(log_time_ns)
        assert self._part is not None
        self._part.write(topic, log_time_ns, message, msgtype)
        for topic_name, conn in self._part._connections.items():
            self._topics.setdefault(topic_name, conn.msgtype)
        self.count += 1

    def close(self) -> None:
        """Finish the last file and write the folder's ``metadata.yaml``."""
        if self._part is None:
            return
        self._finish_part()
        (self.path / "metadata.yaml").write_text(yaml.safe_dump(
            {"rosbag2_bagfile_information": _merge(self._metas, [f.name for f in self.files])},
            sort_keys=False))

    def __enter__(self) -> SplitBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _merge(metas: list[dict[str, Any]], names: list[str]) -> dict[str, Any]:
    """One metadata document for the files of ``metas`` (per-file documents, in order)."""
    counted = [m for m in metas if m["message_count"]]
    start = min((m["starting_time"]["nanoseconds_since_epoch"] for m in counted), default=0)
    end = max((m["starting_time"]["nanoseconds_since_epoch"] + m["duration"]["nanoseconds"]
               for m in counted), default=0)
    topics: dict[str, dict[str, Any]] = {}
    for m in metas:
        for entry in m["topics_with_message_count"]:
            name = entry["topic_metadata"]["name"]
            if name in topics:
                topics[name]["message_count"] += entry["message_count"]
            else:
                topics[name] = {**entry}
    files = [{**m["files"][0], "path": name} for m, name in zip(metas, names, strict=True)]
    return {**metas[0], "relative_file_paths": names,
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(m["message_count"] for m in metas),
            "topics_with_message_count": list(topics.values()), "files": files}
