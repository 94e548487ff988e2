"""Reindex a bag (``i24-bag reindex``, as ``ros2 bag reindex``): a bag whose writer died
(no MCAP summary / footer, no ``metadata.yaml``) opens again everywhere.

The bag's one ``.mcap`` file is read with the forgiving, checking
:class:`~i24_msgs_py.mcap_stream.McapStream` (every complete message up to a cut; a chunk
that fails its CRC is left out) and written anew through :class:`~i24_msgs_py.bag.BagWriter`
beside it: chunks with CRCs, the summary, the footer and ``metadata.yaml``, with the schemas
stored in the file (so the type hashes are the original ones).  The new file then replaces
the old one in one rename, so an interrupted reindex leaves the bag as it was.  Messages keep
their order, topics, log times and bytes; chunks are zstd-compressed.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rosbags.typesys.store import Typestore

from i24_msgs_py.bag import BagWriter, get_reader_store
from i24_msgs_py.errors import BagError
from i24_msgs_py.mcap_stream import McapChannel, McapMessage, McapSchema, McapStream, Record
from i24_msgs_py.typestore import register_msgdefs

__all__ = ["ReindexResult", "reindex"]


@dataclass(frozen=True)
class ReindexResult:
    """What a reindex kept: messages per topic, and what it could not keep (one sentence each)."""

    path: Path
    file: Path
    counts: dict[str, int]
    problems: tuple[str, ...]

    @property
    def messages(self) -> int:
        return sum(self.counts.values())


def _the_mcap(folder: Path) -> Path:
    if not folder.is_dir():
        raise BagError(folder, "no such bag folder" if not folder.exists()
                       else "not a folder (give the bag folder)")
    files = sorted(folder.glob("*.mcap"))
    if len(files) != 1:
        found = ", ".join(f.name for f in files) or "none"
        raise BagError(folder, f"reindex needs exactly one .mcap file in the bag (found {found})")
    return files[0]


def reindex(path: str | Path) -> ReindexResult:
    """Rewrite the bag folder's ``.mcap`` (summary, footer, CRCs) and its ``metadata.yaml``.

    Raises:
        BagError: no such folder, not exactly one ``.mcap``, not an MCAP file, or a type
            without a usable schema (the bag is then left unchanged).
    """
    folder = Path(path)
    file = _the_mcap(folder)
    work = Path(tempfile.mkdtemp(prefix=".reindex-", dir=folder))
    try:
        target = work / file.stem          # BagWriter names its file <folder name>.mcap
        counts, problems = _rewrite(file, target)
        os.replace(target / f"{file.stem}.mcap", file)
        os.replace(target / "metadata.yaml", folder / "metadata.yaml")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return ReindexResult(folder, file, counts, tuple(problems))


def _salvaged(stream: McapStream, problems: list[str]) -> Iterator[Record]:
    """The stream's records up to a broken framing after the first record (which becomes a
    problem, not an error: what precedes it is kept)."""
    records, started = iter(stream), False
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except BagError as exc:
            if not started:
                raise
            problems.append(f"{exc}; the rest is left out")
            return
        started = True
        yield record


def _rewrite(file: Path, target: Path) -> tuple[dict[str, int], list[str]]:
    """Copy every readable message of ``file`` into a new bag at ``target``."""
    store = get_reader_store()
    stream = McapStream(file)
    schemas: dict[int, McapSchema] = {}
    topics: dict[int, str] = {}
    counts: dict[str, int] = {}
    orphans = 0
    broken: list[str] = []
    with BagWriter(target, typestore=store) as writer:
        for record in _salvaged(stream, broken):
            if isinstance(record, McapMessage):
                topic = topics.get(record.channel_id)
                if topic is None:
                    orphans += 1
                    continue
                writer.write_raw(topic, record.log_time, record.data)
                counts[topic] += 1
            elif isinstance(record, McapChannel):
                topic = _declare(writer, store, schemas.get(record.schema_id), record, file)
                topics[record.id] = topic
                counts.setdefault(topic, 0)
            else:
                schemas[record.id] = record
    problems = stream.problems + broken
    if orphans:
        problems.append(f"{file}: {orphans} messages on channels without a definition (lost "
                        "with a skipped chunk) were left out")
    return counts, problems


def _declare(writer: BagWriter, store: Typestore, schema: McapSchema | None,
             channel: McapChannel, file: Path) -> str:
    """Declare the channel's topic in ``writer`` with the file's own message definition."""
    if schema is None or schema.encoding != "ros2msg":
        what = "no schema" if schema is None else f"a {schema.encoding!r} schema"
        raise BagError(file, f"topic {channel.topic}: {what}; cannot reindex it "
                             "(only ros2msg schemas are supported)")
    try:
        register_msgdefs(store, {schema.name: schema.data.decode()})
    except Exception as exc:  # rosbags raises assorted errors on a bad definition
        raise BagError(file, f"topic {channel.topic}: the schema of {schema.name} does not "
                             f"parse ({exc})") from None
    writer.add_topic(channel.topic, schema.name)
    return channel.topic
