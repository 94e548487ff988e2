"""SplitBagWriter: one rosbag2 folder of several ``<name>_<k>.mcap`` files (by size or by
duration) that BagReader and rosbags read back whole, in order, byte for byte."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.bag_split import SplitBagWriter
from i24_msgs_py.cdr import encode_image_boxes_columns
from i24_msgs_py.errors import BagError

IMAGE_BOXES = "i24_msgs/msg/ImageBoxes"
T0 = 1_700_000_000_000_000_000
STEP_NS = 100_000_000


def _payloads(n: int, seed: int = 0) -> list[bytes]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        k = int(rng.integers(0, 4))
        out.append(encode_image_boxes_columns(T0 + i * STEP_NS, "P01C01",
                                              rng.random((k, 8, 2)) * 960,
                                              rng.integers(0, 8, k), rng.random(k)))
    return out


def _meta(path: Path) -> dict:
    return yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


@pytest.fixture(scope="module")
def by_size(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[tuple[str, int, bytes]]]:
    """3,000 messages on two topics (plus one declared early, written last), 60 kB files."""
    path = tmp_path_factory.mktemp("split") / "sized"
    data = _payloads(3000)
    written = []
    with SplitBagWriter(path, max_bytes=60_000) as bag:
        bag.add_topic("/a", IMAGE_BOXES)
        bag.add_topic("/b", IMAGE_BOXES)
        bag.add_topic("/late", IMAGE_BOXES)
        for i, raw in enumerate(data):
            topic = "/a" if i % 3 else "/b"
            bag.write_raw(topic, T0 + i * STEP_NS, raw)
            written.append((topic, T0 + i * STEP_NS, raw))
        last = T0 + len(data) * STEP_NS
        bag.write_raw("/late", last, data[0])
        written.append(("/late", last, data[0]))
    return path, written


def test_split_by_size_names_files_in_order(by_size) -> None:
    path, _ = by_size
    meta = _meta(path)
    names = meta["relative_file_paths"]
    assert len(names) >= 3
    assert names == [f"sized_{k}.mcap" for k in range(len(names))]
    assert sorted(p.name for p in path.iterdir()) == sorted([*names, "metadata.yaml"])
    assert [f["path"] for f in meta["files"]] == names
    assert BagReader(path).files == [path / n for n in names]


def test_split_by_size_reads_back_every_message_in_order(by_size) -> None:
    path, written = by_size
    got = [(m.topic, m.log_time_ns, m.data) for m in BagReader(path, strict=True).messages()]
    assert got == written
    assert {m.msgtype for m in BagReader(path).messages()} == {IMAGE_BOXES}


def test_split_by_size_metadata_counts_and_times(by_size) -> None:
    path, written = by_size
    meta = _meta(path)
    assert meta["message_count"] == len(written) == 3001
    reader = BagReader(path)
    assert reader.message_counts() == {"/a": 2000, "/b": 1000, "/late": 1}
    assert sum(f["message_count"] for f in meta["files"]) == 3001
    per_file = [sum(1 for _ in BagReader(f).messages()) for f in reader.files]
    assert per_file == [f["message_count"] for f in meta["files"]]
    assert reader.time_range() == (T0, T0 + 3000 * STEP_NS)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    assert meta["duration"]["nanoseconds"] == 3000 * STEP_NS
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]]
    assert starts == sorted(starts) and starts[0] == T0


def test_topic_declared_before_a_split_is_in_every_file(by_size) -> None:
    path, _ = by_size
    files = BagReader(path).files
    for f in files:   # bare files: a pass over their channel records
        assert BagReader(f).topics() == {"/a": IMAGE_BOXES, "/b": IMAGE_BOXES,
                                         "/late": IMAGE_BOXES}
    assert [m.topic for m in BagReader(files[-1]).messages()][-1] == "/late"
    assert all("/late" not in {m.topic for m in BagReader(f).messages()} for f in files[:-1])


def test_rosbags_reads_the_split_bag(by_size) -> None:
    path, written = by_size
    with AnyReader([path]) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert got == written


def test_split_by_duration_known_boundaries(tmp_path: Path) -> None:
    path = tmp_path / "timed"
    data = _payloads(35, seed=1)
    with SplitBagWriter(path, max_duration_ns=1_000_000_000, compress=False) as bag:
        bag.add_topic("/a", IMAGE_BOXES)
        for i, raw in enumerate(data):       # every 0.1 s: 10 messages per second-long file
            bag.write_raw("/a", T0 + i * STEP_NS, raw)
    meta = _meta(path)
    assert meta["relative_file_paths"] == [f"timed_{k}.mcap" for k in range(4)]
    assert [f["message_count"] for f in meta["files"]] == [10, 10, 10, 5]
    assert [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]] == \
        [T0 + k * 1_000_000_000 for k in range(4)]
    assert [f["duration"]["nanoseconds"] for f in meta["files"]] == [900_000_000] * 3 + \
        [400_000_000]
    reader = BagReader(path)
    assert [m.data for m in reader.messages()] == data
    assert reader.time_range() == (T0, T0 + 34 * STEP_NS)
    assert reader.message_counts() == {"/a": 35}


def test_duration_split_waits_for_a_new_stamp_and_write_decodes(tmp_path: Path) -> None:
    """Messages of one stamp stay in one file; write() (containers) works across files."""
    path = tmp_path / "frames"
    boxes = [ImageBoxesArray(stamp_ns=T0 + (i // 3) * 500_000_000, camera_id=f"P01C0{i % 3 + 1}",
                             corners=np.full((1, 8, 2), float(i)), classes=[i % 8],
                             confidences=[0.5]) for i in range(12)]
    with SplitBagWriter(path, max_duration_ns=1_000_000_000) as bag:
        for b in boxes:
            bag.write(f"/i24/{b.camera_id}/boxes_image", b.stamp_ns, b)
    meta = _meta(path)
    assert [f["message_count"] for f in meta["files"]] == [6, 6]
    assert [b for _, b in BagReader(path).arrays()] == boxes
    assert BagReader(path).message_counts() == {f"/i24/P01C0{c}/boxes_image": 4 for c in (1, 2, 3)}


def test_no_limits_one_file_and_empty_bag(tmp_path: Path) -> None:
    data = _payloads(20, seed=2)
    with SplitBagWriter(tmp_path / "one") as bag:
        bag.add_topic("/a", IMAGE_BOXES)
        for i, raw in enumerate(data):
            bag.write_raw("/a", T0 + i, raw)
    assert _meta(tmp_path / "one")["relative_file_paths"] == ["one_0.mcap"]
    assert [m.data for m in BagReader(tmp_path / "one").messages()] == data
    with SplitBagWriter(tmp_path / "empty") as bag:
        bag.add_topic("/a", IMAGE_BOXES)
    meta = _meta(tmp_path / "empty")
    assert meta["message_count"] == 0 and meta["relative_file_paths"] == ["empty_0.mcap"]
    assert list(BagReader(tmp_path / "empty").messages()) == []
    assert BagReader(tmp_path / "empty").message_counts() == {"/a": 0}


def test_existing_folder_is_refused(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    with pytest.raises(BagError, match="exists already") as err:
        SplitBagWriter(tmp_path / "taken", max_bytes=1000)
    assert err.value.path == tmp_path / "taken" and str(tmp_path / "taken") in str(err.value)
    assert list((tmp_path / "taken").iterdir()) == []


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"max_bytes": 0}, "max_bytes"), ({"max_bytes": -5}, "max_bytes"),
    ({"max_duration_ns": 0}, "max_duration_ns"), ({"max_duration_ns": -1}, "max_duration_ns"),
])
def test_non_positive_limits_name_the_path(tmp_path: Path, kwargs: dict, name: str) -> None:
    with pytest.raises(BagError, match=f"{name}: must be > 0") as err:
        SplitBagWriter(tmp_path / "bad", **kwargs)
    assert err.value.path == tmp_path / "bad" and str(tmp_path / "bad") in str(err.value)
    assert not (tmp_path / "bad").exists()
