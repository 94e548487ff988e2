"""Bags written by BagWriter read back equal through our reader, rosbags' AnyReader and
mcap_ros2; bad input gives errors naming the file; a truncated file keeps what precedes the cut."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader

from i24_msgs_py.arrays import HomographyRecord, ImageBoxesArray, TracksArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.convert import from_msg
from i24_msgs_py.errors import BagError, UnknownTypeError

N_FRAMES = 300


def _frames(rng: np.random.Generator) -> list[tuple[str, ImageBoxesArray | TracksArray]]:
    out: list[tuple[str, ImageBoxesArray | TracksArray]] = []
    for i in range(N_FRAMES):
        n = int(rng.integers(0, 30))
        stamp = 1_700_000_000_000_000_000 + i * 100_000_000
        out.append(("/i24/P01C01/boxes_image", ImageBoxesArray(
            stamp_ns=stamp, camera_id="P01C01", corners=rng.random((n, 8, 2)) * 960,
            classes=rng.integers(0, 8, n), confidences=rng.random(n))))
        m = int(rng.integers(0, 10))
        out.append(("/i24/tracks", TracksArray(
            stamp_ns=stamp, ids=rng.integers(0, 2**63, m, dtype=np.uint64),
            x=rng.random(m) * 1e4, y=rng.random(m), length=rng.random(m),
            width=rng.random(m), height=rng.random(m), speed=rng.random(m),
            direction=rng.choice([-1, 1], m), classes=rng.integers(0, 8, m),
            confidences=rng.random(m), status=rng.integers(0, 3, m))))
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:
    path = tmp_path_factory.mktemp("bags") / "sample"
    frames = _frames(np.random.default_rng(7))
    with BagWriter(path) as writer:
        writer.write("/i24/homography", 1, HomographyRecord("P01C01", 1, np.eye(3), np.ones(12)))
        for topic, data in frames:
            writer.write(topic, data.stamp_ns, data)
    return path, frames


def test_layout_is_rosbag2_v8_mcap_with_zstd_chunks(written: tuple[Path, list]) -> None:
    import yaml

    path, _ = written
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == 2 * N_FRAMES + 1
    types = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in
             meta["topics_with_message_count"]}
    assert types["/i24/tracks"]["type"] == "i24_msgs/msg/Tracks"
    hashes = {t["topic_metadata"]["type"]: t["topic_metadata"]["type_description_hash"]
              for t in meta["topics_with_message_count"]}
    assert all(h.startswith("RIHS01_") for h in hashes.values())
    from mcap.reader import make_reader

    with (path / "sample.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}


def test_type_hashes_equal_rosidl(written: tuple[Path, list]) -> None:
    import json
    import sys

    import yaml

    share = Path(sys.prefix) / "share" / "i24_msgs" / "msg"
    if not share.is_dir():
        pytest.skip("i24_msgs is not built into this environment")
    meta = yaml.safe_load((written[0] / "metadata.yaml").read_text())
    for entry in meta["rosbag2_bagfile_information"]["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        name = tm["type"].rsplit("/", 1)[-1]
        rosidl = json.loads((share / f"{name}.json").read_text())["type_hashes"][0]
        assert tm["type_description_hash"] == rosidl["hash_string"]


def test_own_reader_reads_back_equal(written: tuple[Path, list]) -> None:
    path, frames = written
    got = [(t, a) for t, a in BagReader(path).arrays() if t != "/i24/homography"]
    assert got == frames
    homography = next(BagReader(path).arrays(["/i24/homography"]))[1]
    assert homography.p.tolist() == np.ones((3, 4)).tolist()


def test_rosbags_anyreader_reads_back_equal(written: tuple[Path, list]) -> None:
    path, frames = written
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic != "/i24/homography"]
        got = [(c.topic, from_msg(reader.deserialize(raw, c.msgtype)))
               for c, _, raw in reader.messages(connections=conns)]
    assert got == frames


def test_mcap_ros2_reader_reads_back_equal(written: tuple[Path, list]) -> None:
    path, frames = written
    got = [m for m in read_ros2_messages(str(path / "sample.mcap"))
           if m.channel.topic != "/i24/homography"]
    assert len(got) == len(frames)
    for m, (topic, data) in zip(got, frames, strict=True):
        assert m.channel.topic == topic and m.log_time_ns == data.stamp_ns
        if isinstance(data, ImageBoxesArray):
            np.testing.assert_array_equal(np.asarray(m.ros_msg.corners, np.float32),
                                          data.corners.reshape(-1))
            assert m.ros_msg.camera_id == data.camera_id
        else:
            np.testing.assert_array_equal(np.asarray(m.ros_msg.ids, np.uint64), data.ids)


def test_truncated_mcap_keeps_every_complete_message(written: tuple[Path, list],
                                                     tmp_path: Path) -> None:
    path, frames = written
    data = (path / "sample.mcap").read_bytes()
    complete = [(t, a) for t, a in BagReader(path).arrays()]
    previous = -1
    for fraction in (0.25, 0.5, 0.75):
        target = tmp_path / f"cut{fraction}.mcap"
        target.write_bytes(data[:int(len(data) * fraction)])
        reader = BagReader(target)
        got = list(reader.arrays())
        assert got == complete[:len(got)]  # a prefix, nothing garbled
        assert len(got) > previous  # later cuts keep more
        previous = len(got)
        assert reader.problems and str(target) in reader.problems[0]
    assert previous > 0.5 * len(complete)


def test_missing_path_names_it(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"nope: no such file or folder"):
        BagReader(tmp_path / "nope")


def test_folder_that_is_not_a_bag(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("hi")
    with pytest.raises(BagError, match="not a rosbag2 folder"):
        BagReader(tmp_path)


def test_file_that_is_not_mcap(tmp_path: Path) -> None:
    bogus = tmp_path / "bogus.mcap"
    bogus.write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match=r"bogus.mcap: not an MCAP file"):
        list(BagReader(bogus).messages())


def test_unknown_message_type_is_named(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as writer, pytest.raises(UnknownTypeError,
                                                            match=r"'foo_msgs/msg/Bar'"):
        writer.add_topic("/x", "foo_msgs/msg/Bar")


def test_existing_output_is_not_overwritten(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="exists"):
        BagWriter(tmp_path)
