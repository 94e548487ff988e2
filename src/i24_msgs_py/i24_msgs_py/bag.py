"""rosbag2 folders (``metadata.yaml`` version 8 + one ``.mcap`` with zstd chunks), no ROS needed.

* :class:`BagWriter` writes through ``rosbags`` (ros2msg schemas, RIHS01 type hashes equal to
  rosidl's), from raw CDR bytes (what an rclpy raw subscription hands over) or from containers
  and ``rosbags`` messages, serialized with the i24 type store.  Every chunk carries its CRC-32
  and is flushed to the file when it is closed; ``flush_s`` also closes one at least that often
  (:mod:`~i24_msgs_py.mcap_writer`).
* :class:`BagReader` reads a bag folder or a bare ``.mcap`` file with the forgiving
  :class:`~i24_msgs_py.mcap_stream.McapStream` (a truncated file yields every complete message
  before the cut; a chunk that fails its CRC is skipped; both are named in
  :attr:`BagReader.problems`, or raise :class:`BagError` with ``strict``) and decodes with the
  schemas stored in the bag itself.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.errors import WriterError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.cdr import encode_roadway_boxes
from i24_msgs_py.convert import MSG_TYPES, TypestoreBackend, from_msg, to_msg
from i24_msgs_py.errors import BagError, I24Error, UnknownTypeError
from i24_msgs_py.mcap_stream import McapChannel, McapMessage, McapSchema, McapStream
from i24_msgs_py.mcap_writer import CrcMcapWriter, CrcWriter
from i24_msgs_py.settings import yaml_problem
from i24_msgs_py.typestore import deserialize_cdr, i24_typestore, register_msgdefs

__all__ = ["BagReader", "BagWriter", "RawMessage"]


@dataclass(frozen=True)
class RawMessage:
    """One serialized message of a bag: topic, type, log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


class BagWriter:
    """Write a new rosbag2 folder.  Use as a context manager, or call :meth:`close`.

    Args:
        path: folder to create (must not exist).
        compress: zstd-compress the MCAP chunks (the folder's metadata then still reads as an
            uncompressed bag: chunk compression is inside the storage format).
        typestore: type store for message definitions and serialization
            (default: Jazzy + ``i24_msgs``).
        flush_s: close the open chunk (into the file) once its oldest message is
            ``0.8 * flush_s`` old, checked on every write and by :meth:`flush_if_due` (a
            recorder calls it while idle), so a killed writer loses at most ``flush_s``.
            None: chunks close at 1 MiB only (offline writers).
    """

    def __init__(self, path: str | Path, *, compress: bool = True,
                 typestore: Typestore | None = None, flush_s: float | None = None) -> None:
        self.path = Path(path)
        self.store = typestore or i24_typestore()
        self._backend = TypestoreBackend(self.store)
        self._flush_after = None if flush_s is None else 0.8 * flush_s
        self._chunk_since: float | None = None  # monotonic time of the open chunk's 1st message
        try:
            self._writer = CrcWriter(self.path, version=8, storage_plugin=StoragePlugin.MCAP)
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(self.path, f"cannot create bag: {exc}") from None
        self._connections: dict[str, Any] = {}
        self.count = 0

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` of ``msgtype`` (e.g. ``i24_msgs/msg/ImageBoxes``); idempotent."""
        existing = self._connections.get(topic)
        if existing is not None:
            if existing.msgtype != msgtype:
                raise BagError(self.path, f"topic {topic} already has type {existing.msgtype}, "
                                          f"not {msgtype}")
            return
        if msgtype not in self.store.types:
            raise UnknownTypeError(msgtype, topic)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.store)

    def write_raw(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Append one CDR-serialized message to a declared topic."""
        try:
            connection = self._connections[topic]
        except KeyError:
            raise BagError(self.path, f"topic {topic} was not declared (add_topic)") from None
        self._writer.write(connection, int(log_time_ns), data)
        self.count += 1
        if self._flush_after is not None:
            if not self._storage().pending_messages:   # rosbags closed it at 1 MiB
                self._chunk_since = None
            elif self._chunk_since is None:
                self._chunk_since = time.monotonic()
            self.flush_if_due()

    def _storage(self) -> CrcMcapWriter:
        return self._writer.storage  # type: ignore[return-value]

    def flush(self) -> None:
        """Close the open chunk (if it holds messages): everything written is in the file."""
        if self._writer.storage is not None:
            self._storage().flush()
        self._chunk_since = None

    def flush_if_due(self) -> None:
        """:meth:`flush` if the open chunk's oldest message is due (see ``flush_s``)."""
        if (self._chunk_since is not None and self._flush_after is not None
                and time.monotonic() - self._chunk_since >= self._flush_after):
            self.flush()

    def write(self, topic: str, log_time_ns: int, message: Any, msgtype: str | None = None
              ) -> None:
        """Serialize and append a container (:mod:`~i24_msgs_py.arrays`) or rosbags message.

        The topic is declared on first use, with the container's message type or ``msgtype``.
        """
        if type(message) is RoadwayBoxesArray:
            data = encode_roadway_boxes(message)      # the vectorized path
            if data is not None:
                self.add_topic(topic, MSG_TYPES[RoadwayBoxesArray])
                self.write_raw(topic, log_time_ns, data)
                return
        if type(message) in MSG_TYPES:
            msgtype = MSG_TYPES[type(message)]
            message = to_msg(message, self._backend)
        msgtype = msgtype or getattr(message, "__msgtype__", None)
        if msgtype is None:
            raise I24Error(f"cannot tell the message type of {type(message).__name__} "
                           f"for topic {topic}; pass msgtype")
        self.add_topic(topic, msgtype)
        self.write_raw(topic, log_time_ns, self.store.serialize_cdr(message, msgtype))

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``."""
        if self._writer.storage is not None:
            self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: libyaml's loader where PyYAML has it (a 300-topic metadata.yaml: 0.3 s in pure Python)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


_INFO = "rosbag2_bagfile_information"


def _load_metadata(meta: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a ``metadata.yaml``; an unreadable or
    invalid file is a :class:`BagError` naming it (and the key)."""
    try:
        doc = yaml.load(meta.read_text(), Loader=_YAML_LOADER)
    except UnicodeDecodeError:
        raise BagError(meta, "not a text (UTF-8) file") from None
    except OSError as exc:
        raise BagError(meta, f"cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise BagError(meta, f"not valid YAML ({yaml_problem(exc)})") from None
    info = doc.get(_INFO) if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(meta, f"{_INFO}: missing (not a rosbag2 metadata file)")
    return info


def _metadata_entry(meta: Path, info: dict[str, Any], *keys: str) -> Any:
    """``info[keys[0]][keys[1]]...``; a missing key names its dotted path in ``meta``."""
    value: Any = info
    for k, key in enumerate(keys):
        if not isinstance(value, dict) or key not in value:
            raise BagError(meta, f"{'.'.join([_INFO, *keys[:k + 1]])}: missing")
        value = value[key]
    return value


def _mcap_files(path: Path) -> list[Path]:
    if not path.exists():
        raise BagError(path, "no such file or folder")
    if path.is_file():
        return [path]
    meta = path / "metadata.yaml"
    if meta.is_file():
        info = _load_metadata(meta)
        names = _metadata_entry(meta, info, "relative_file_paths")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise BagError(meta, f"{_INFO}.relative_file_paths: expected a list of file names, "
                                 f"got {names!r}")
        if info.get("storage_identifier", "mcap") != "mcap":
            raise BagError(path, f"storage {info['storage_identifier']!r} is not supported "
                                 "(only mcap)")
        files = [path / n for n in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(path, f"metadata.yaml names missing files: {', '.join(missing)}")
        return files
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(path, "not a rosbag2 folder (no metadata.yaml and no .mcap file)")
    return files


class BagReader:
    """Read a rosbag2 folder (or a bare ``.mcap`` file) without ROS.

    Args:
        path: the bag folder or ``.mcap`` file.
        strict: a truncated file or a chunk that fails its CRC (or does not decompress) raises
            :class:`BagError` instead of being reported in :attr:`problems` (a file whose
            record framing is broken always raises).

    Attributes:
        files: the ``.mcap`` files, in order.
        problems: what was not read (a truncated file, a skipped chunk, messages of a channel
            whose definition was lost), one sentence each naming the file; a tool that reads
            a bag prints them.
    """

    def __init__(self, path: str | Path, *, strict: bool = False) -> None:
        self.path = Path(path)
        self.strict = strict
        self.files = _mcap_files(self.path)
        self.problems: list[str] = []
        self.store = get_reader_store()
        self._schemas: dict[int, McapSchema] = {}
        self._channels: dict[int, tuple[McapChannel, str]] = {}

    def _report(self, problems: Iterable[str]) -> None:
        for problem in problems:
            if problem not in self.problems:   # a second pass finds the same ones
                self.problems.append(problem)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Yield the messages (of ``topics`` if given) in file order."""
        wanted = None if topics is None else set(topics)
        for file in self.files:
            stream = McapStream(file, strict=self.strict)
            self._schemas, self._channels = {}, {}
            orphans = 0
            for record in stream:
                if isinstance(record, McapMessage):
                    channel = self._channels.get(record.channel_id)
                    if channel is None:
                        orphans += 1
                        continue
                    topic = channel[0].topic
                    if wanted is None or topic in wanted:
                        yield RawMessage(topic, channel[1], record.log_time, record.data)
                elif isinstance(record, McapChannel):
                    self._add_channel(record)
                else:
                    self._schemas[record.id] = record
            self._report(stream.problems)
            if orphans:
                self._report([f"{file}: {orphans} messages on channels without a definition "
                              "(lost with a skipped chunk) were skipped"])

    def _add_channel(self, channel: McapChannel) -> None:
        schema = self._schemas.get(channel.schema_id)
        msgtype = schema.name if schema else ""
        if schema is not None and schema.encoding == "ros2msg" and msgtype not in self.store.types:
            register_msgdefs(self.store, {msgtype: schema.data.decode()})
        self._channels[channel.id] = (channel, msgtype)

    def _metadata_topics(self) -> list[dict[str, Any]]:
        meta = self.path / "metadata.yaml"
        if not meta.is_file():
            return []
        entries = _load_metadata(meta).get("topics_with_message_count") or []
        for k, e in enumerate(entries if isinstance(entries, list) else [None]):
            topic = e.get("topic_metadata") if isinstance(e, dict) else None
            if not (isinstance(topic, dict) and isinstance(topic.get("name"), str)
                    and isinstance(topic.get("type"), str)):
                raise BagError(meta, f"{_INFO}.topics_with_message_count[{k}].topic_metadata: "
                                     "expected a name and a type")
        return entries

    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time ns from ``metadata.yaml`` (None where there is none)."""
        meta = self.path / "metadata.yaml"
        if not meta.is_file():
            return None
        info = _load_metadata(meta)
        start = _metadata_entry(meta, info, "starting_time", "nanoseconds_since_epoch")
        duration = _metadata_entry(meta, info, "duration", "nanoseconds")
        try:
            return int(start), int(start) + int(duration)
        except (TypeError, ValueError):
            raise BagError(meta, f"{_INFO}.starting_time / duration: not integer nanoseconds "
                                 f"({start!r}, {duration!r})") from None

    def message_counts(self) -> dict[str, int]:
        """``{topic: messages}`` from ``metadata.yaml`` (empty where there is none)."""
        return {e["topic_metadata"]["name"]: int(e.get("message_count", 0))
                for e in self._metadata_topics()}

    def topics(self) -> dict[str, str]:
        """``{topic: msgtype}``: from ``metadata.yaml`` where there is one, else a file pass."""
        entries = self._metadata_topics()
        if entries:
            return {e["topic_metadata"]["name"]: e["topic_metadata"]["type"] for e in entries}
        out: dict[str, str] = {}
        for file in self.files:
            schemas: dict[int, str] = {}
            stream = McapStream(file, strict=self.strict)
            for record in stream:
                if isinstance(record, McapSchema):
                    schemas[record.id] = record.name
                elif isinstance(record, McapChannel):
                    out[record.topic] = schemas.get(record.schema_id, "")
            self._report(stream.problems)
        return out

    def decode(self, message: RawMessage) -> Any:
        """Deserialize one message into a ``rosbags`` message object.

        Raises:
            UnknownTypeError: the bag holds no usable schema for the message's type.
        """
        store = self.store
        if message.msgtype not in store.types:
            store = i24_typestore()  # a bag without schemas: fall back to our definitions
            if message.msgtype not in store.types:
                raise UnknownTypeError(message.msgtype, message.topic)
        try:
            return deserialize_cdr(store, message.data, message.msgtype)
        except Exception as exc:  # rosbags raises assorted errors on malformed CDR
            raise I24Error(f"{self.path}: topic {message.topic}: cannot decode "
                           f"{message.msgtype} ({exc})") from None

    def read(self, topics: Iterable[str] | None = None) -> Iterator[tuple[RawMessage, Any]]:
        """Yield ``(raw, decoded)`` pairs in file order."""
        for raw in self.messages(topics):
            yield raw, self.decode(raw)

    def arrays(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, Any]]:
        """Yield ``(topic, container)`` for every ``i24_msgs`` message (others skipped)."""
        known = set(MSG_TYPES.values())
        for raw in self.messages(topics):
            if raw.msgtype in known:
                yield raw.topic, from_msg(self.decode(raw))


def get_reader_store() -> Typestore:
    """A fresh Jazzy type store; each reader adds the schemas stored in its bag."""
    return get_typestore(Stores.ROS2_JAZZY)
