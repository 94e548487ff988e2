"""Nothing lost, nothing silent (ROS-free): chunk CRCs are written and checked, crafted lengths
are refused before allocation, a writer flushes on time, and i24-bag reindex reopens a bag
whose writer died."""

from __future__ import annotations

import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.bag_cli import main as bag_main
from i24_msgs_py.errors import BagError
from i24_msgs_py.mcap_stream import McapStream
from i24_msgs_py.reindex import reindex

TOPIC = "/i24/P01C01/boxes_image"
PER_CHUNK = 40
CHUNKS = 6


def _frames() -> list[ImageBoxesArray]:
    rng = np.random.default_rng(11)
    out = []
    for i in range(PER_CHUNK * CHUNKS):
        n = int(rng.integers(1, 12))
        out.append(ImageBoxesArray(stamp_ns=1_700_000_000_000_000_000 + i * 100_000_000,
                                   camera_id="P01C01", corners=rng.random((n, 8, 2)) * 960,
                                   classes=rng.integers(0, 8, n), confidences=rng.random(n)))
    return out


def _write(path: Path, frames: list[ImageBoxesArray], compress: bool = True) -> Path:
    """A bag of CHUNKS chunks of PER_CHUNK messages (explicit flushes); its .mcap file."""
    with BagWriter(path, compress=compress) as writer:
        for i, frame in enumerate(frames):
            writer.write(TOPIC, frame.stamp_ns, frame)
            if (i + 1) % PER_CHUNK == 0:
                writer.flush()
    return path / f"{path.name}.mcap"


def _chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of the chunk records (opcode 0x06) in the data section."""
    pos, out = 8, []
    while pos + 9 <= len(data) and data[pos] not in (0x0F, 0x02):
        if data[pos] == 0x06:
            out.append(pos)
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    return out


def _arrays(reader: BagReader) -> list[ImageBoxesArray]:
    return [a for _, a in reader.arrays()]


@pytest.fixture(scope="module")
def frames() -> list[ImageBoxesArray]:
    return _frames()


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory, frames: list[ImageBoxesArray]) -> Path:
    path = tmp_path_factory.mktemp("integrity") / "good"
    _write(path, frames)
    return path


def test_every_chunk_has_a_crc_that_the_mcap_library_checks(bag: Path,
                                                            frames: list) -> None:
    file = bag / "good.mcap"
    with file.open("rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True, validate_crcs=True).records
                  if isinstance(r, Chunk)]
    assert len(chunks) == CHUNKS and all(c.uncompressed_crc != 0 for c in chunks)
    with file.open("rb") as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == len(frames)
    with AnyReader([bag]) as reader:  # rosbags checks a non-zero CRC too
        assert sum(1 for _ in reader.messages()) == len(frames)
    assert _arrays(BagReader(bag, strict=True)) == frames


@pytest.mark.parametrize("compress", [True, False])
def test_a_flipped_byte_in_a_chunk_is_named_never_read(tmp_path: Path, frames: list,
                                                       compress: bool) -> None:
    file = _write(tmp_path / "bag", frames, compress)
    data = bytearray(file.read_bytes())
    bad = _chunk_offsets(data)[2]
    data[bad + 200] ^= 0x40              # inside the chunk's (compressed) records
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=rf"bag\.mcap: chunk at byte {bad}: ") as err:
        list(BagReader(tmp_path / "bag", strict=True).messages())
    if not compress:
        assert "CRC mismatch" in str(err.value)
    reader = BagReader(tmp_path / "bag")
    got = _arrays(reader)
    assert got == frames[:2 * PER_CHUNK] + frames[3 * PER_CHUNK:]  # the good chunks, exact
    assert len(reader.problems) == 1
    assert f"bag.mcap: chunk at byte {bad}" in reader.problems[0]
    assert "skipped" in reader.problems[0]


@pytest.mark.parametrize(("field", "offset", "value"), [
    ("record length", 1, 2**62),
    ("record length", 1, 2**64 - 1),
    ("uncompressed size", 9 + 16, 2**62),
    ("compression name length", 9 + 28, 2**31),
    ("compressed size", 9 + 32 + 4, 2**63),      # after the 4-byte name "zstd"
])
def test_a_crafted_length_is_a_bag_error_not_a_memory_error(tmp_path: Path, frames: list,
                                                            field: str, offset: int,
                                                            value: int) -> None:
    file = _write(tmp_path / "bag", frames)
    data = bytearray(file.read_bytes())
    chunk = _chunk_offsets(data)[1]
    width = 4 if field == "compression name length" else 8
    data[chunk + offset:chunk + offset + width] = value.to_bytes(width, "little")
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r"bag\.mcap: "):
        list(BagReader(tmp_path / "bag", strict=True).messages())
    if field == "record length":     # the framing is broken: an error in either mode
        with pytest.raises(BagError, match=rf"record at byte {chunk}: .* claims {value}"):
            list(BagReader(tmp_path / "bag").messages())
    else:                            # one chunk is bad: reported, the others read
        reader = BagReader(tmp_path / "bag")
        assert _arrays(reader) == frames[:PER_CHUNK] + frames[2 * PER_CHUNK:]
        assert f"chunk at byte {chunk}" in reader.problems[0]


def test_strict_refuses_a_truncated_file_and_lenient_reports_it(bag: Path, tmp_path: Path,
                                                                frames: list) -> None:
    cut = tmp_path / "cut.mcap"
    data = (bag / "good.mcap").read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match=r"cut\.mcap: the file was not closed"):
        list(BagReader(cut, strict=True).messages())
    reader = BagReader(cut)
    got = _arrays(reader)
    assert 0 < len(got) < len(frames) and got == frames[:len(got)]
    assert len(reader.problems) == 1
    assert re.fullmatch(rf"{re.escape(str(cut))}: file ends early \(inside a record of opcode "
                        r"0x0[67] at byte \d+\); read up to the cut", reader.problems[0])
    list(reader.messages())
    assert len(reader.problems) == 1   # a second pass does not repeat it


def test_flush_s_puts_messages_in_the_file_while_writing(tmp_path: Path,
                                                         frames: list) -> None:
    with BagWriter(tmp_path / "live", flush_s=0.2) as writer:
        file = tmp_path / "live" / "live.mcap"
        writer.write(TOPIC, frames[0].stamp_ns, frames[0])
        assert len(list(McapStream(file))) == 0           # still in memory
        time.sleep(0.2)                                   # at least the flush interval
        writer.flush_if_due()
        assert [m.log_time for m in McapStream(file) if hasattr(m, "log_time")] == [
            frames[0].stamp_ns]
        writer.write(TOPIC, frames[1].stamp_ns, frames[1])
        writer.flush_if_due()                             # not due: the chunk is new
        assert len(_arrays(BagReader(file))) == 1
    assert _arrays(BagReader(tmp_path / "live", strict=True)) == frames[:2]


def _dead_writer_bag(path: Path, frames: list, fraction: float) -> Path:
    """A bag as a SIGKILLed recorder leaves it: a cut .mcap, no metadata.yaml."""
    file = _write(path, frames)
    data = file.read_bytes()
    file.write_bytes(data[:int(len(data) * fraction)])
    (path / "metadata.yaml").unlink()
    return file


def test_reindex_reopens_a_dead_writers_bag_everywhere(bag: Path, tmp_path: Path,
                                                       frames: list) -> None:
    dead = tmp_path / "dead"
    file = _dead_writer_bag(dead, frames, 0.7)
    expected = _arrays(BagReader(file))
    assert PER_CHUNK < len(expected) < len(frames)
    result = reindex(dead)
    assert result.messages == len(expected) and result.counts == {TOPIC: len(expected)}
    assert len(result.problems) == 1 and "file ends early" in result.problems[0]
    assert _arrays(BagReader(dead, strict=True)) == expected
    with AnyReader([dead]) as reader:
        assert sum(1 for _ in reader.messages()) == len(expected)
    with file.open("rb") as f:
        mcap = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in mcap.iter_messages()) == len(expected)
        assert mcap.get_summary().statistics.message_count == len(expected)
    meta = yaml.safe_load((dead / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    good = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(expected) and meta["relative_file_paths"] == [
        "dead.mcap"]
    assert meta["topics_with_message_count"][0]["topic_metadata"] == (
        good["topics_with_message_count"][0]["topic_metadata"])  # type, hash, QoS as written
    assert sorted(p.name for p in dead.iterdir()) == ["dead.mcap", "metadata.yaml"]


def test_reindex_of_a_whole_bag_changes_nothing_read(tmp_path: Path, frames: list) -> None:
    path = tmp_path / "whole"
    _write(path, frames)
    before = yaml.safe_load((path / "metadata.yaml").read_text())
    assert reindex(path).problems == ()
    after = yaml.safe_load((path / "metadata.yaml").read_text())
    assert after == before
    assert _arrays(BagReader(path, strict=True)) == frames


def test_reindex_leaves_out_a_bad_chunk_and_says_so(tmp_path: Path, frames: list) -> None:
    path = tmp_path / "bad"
    file = _write(path, frames, compress=False)
    data = bytearray(file.read_bytes())
    bad = _chunk_offsets(data)[3]
    data[bad + 300] ^= 0x01
    file.write_bytes(bytes(data))
    result = reindex(path)
    assert result.messages == len(frames) - PER_CHUNK
    assert any(f"chunk at byte {bad}: CRC mismatch" in p for p in result.problems)
    assert _arrays(BagReader(path, strict=True)) == (frames[:3 * PER_CHUNK]
                                                     + frames[4 * PER_CHUNK:])


def test_i24_bag_reindex_cli(tmp_path: Path, frames: list,
                             capsys: pytest.CaptureFixture[str]) -> None:
    dead = tmp_path / "dead"
    _dead_writer_bag(dead, frames, 0.5)
    assert bag_main(["reindex", str(dead)]) == 0
    out, err = capsys.readouterr()
    assert f"reindexed {dead}:" in out and "messages on 1 topics in dead.mcap" in out
    assert "i24-bag: warning: " in err and "file ends early" in err
    assert bag_main(["reindex", str(tmp_path / "nope")]) == 2
    out, err = capsys.readouterr()
    assert err.strip() == f"i24-bag: error: {tmp_path / 'nope'}: no such bag folder"
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "x.mcap").write_bytes(b"garbage")
    assert bag_main(["reindex", str(empty)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert [p.name for p in empty.iterdir()] == ["x.mcap"]   # left as it was


def test_a_file_that_grows_while_read_is_read_up_to_its_size_at_open(bag: Path,
                                                                     tmp_path: Path,
                                                                     frames: list) -> None:
    """A recorder appends while a reader reads (i24-bag info on a live bag): what it writes
    after the open is not read, whole records included, and is not an error."""
    data = (bag / "good.mcap").read_bytes()
    offsets = _chunk_offsets(data)
    live = tmp_path / "live.mcap"
    live.write_bytes(data[:offsets[2]])                 # two whole chunks so far
    stream = McapStream(live)
    records = iter(stream)
    first = next(records)                               # the size is taken at the open
    with live.open("ab") as f:
        f.write(data[offsets[2]:offsets[3]])            # the third chunk, after the open
    rest = list(records)
    logged = [r.log_time for r in [first, *rest] if hasattr(r, "log_time")]
    assert logged == [a.stamp_ns for a in frames[:2 * PER_CHUNK]]
    assert stream.truncated is not None and "before the footer" in stream.truncated
