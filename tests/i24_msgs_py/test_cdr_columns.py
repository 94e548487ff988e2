"""The column fast paths of cdr: ImageBoxes encoded from bare arrays equals rosbags' bytes and
reads back as bare arrays; Tracks and RoadwayBoxes decoded without a message object equal
from_msg."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray, TracksArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.cdr import (
    decode_image_boxes,
    decode_roadway_boxes,
    decode_tracks,
    encode_image_boxes_batch,
    encode_image_boxes_columns,
    encode_roadway_columns,
    encode_tracks,
    image_boxes_batch_frames,
    image_boxes_columns,
)
from i24_msgs_py.convert import TypestoreBackend, from_msg, to_msg
from i24_msgs_py.errors import FieldError
from i24_msgs_py.typestore import i24_typestore

STAMP = 1_623_877_200_123_456_789
IMAGE_BOXES = "i24_msgs/msg/ImageBoxes"
TRACKS = "i24_msgs/msg/Tracks"


@pytest.fixture(scope="module")
def store():
    return i24_typestore()


def _columns(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (rng.uniform(-50, 1000, (n, 8, 2)), rng.integers(0, 8, n), rng.random(n))


def _reference(store, stamp: int, camera: str, corners, classes, conf,
               little_endian: bool = True) -> bytes:
    boxes = ImageBoxesArray(stamp_ns=stamp, camera_id=camera, corners=corners,
                            classes=classes, confidences=conf)
    return bytes(store.serialize_cdr(to_msg(boxes, TypestoreBackend(store)), IMAGE_BOXES,
                                     little_endian=little_endian))


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4, 5, 7, 130])
@pytest.mark.parametrize("camera", ["", "P", "P01", "P01C", "P01C01", "P01C01x"])
def test_image_boxes_bytes_equal_the_reference_serializer(store, n: int, camera: str) -> None:
    corners, classes, conf = _columns(n, seed=n)
    got = encode_image_boxes_columns(STAMP + n, camera, corners, classes, conf)
    assert got == _reference(store, STAMP + n, camera, corners, classes, conf)


def test_image_boxes_encoder_casts_like_the_container(store) -> None:
    corners, classes, conf = _columns(6, seed=3)
    got = encode_image_boxes_columns(STAMP, "P10C01", corners.tolist(), classes.astype(np.int64),
                                     conf.astype(np.float64))
    assert got == _reference(store, STAMP, "P10C01", corners.astype(np.float32),
                             classes.astype(np.uint8), conf.astype(np.float32))
    assert decode_image_boxes(got) == ImageBoxesArray(STAMP, "P10C01", corners, classes, conf)


@pytest.mark.parametrize(("corners", "classes", "conf"), [
    (np.zeros((2, 8, 2)), np.zeros(3), np.zeros(3)),
    (np.zeros((3, 4, 2)), np.zeros(3), np.zeros(3)),
    (np.zeros((3, 8, 2)), np.zeros(3), np.zeros(2)),
])
def test_image_boxes_encoder_refuses_disagreeing_columns(corners, classes, conf) -> None:
    with pytest.raises(FieldError, match="ImageBoxes: corners"):
        encode_image_boxes_columns(STAMP, "P01C01", corners, classes, conf)


@pytest.mark.parametrize("n", [0, 1, 3, 4, 9])
def test_image_boxes_columns_round_trip(n: int) -> None:
    corners, classes, conf = _columns(n, seed=10 + n)
    raw = encode_image_boxes_columns(STAMP, "P03C05", corners, classes, conf)
    stamp, camera, c, k, f = image_boxes_columns(raw)
    assert stamp == STAMP and camera == "P03C05"
    assert c.shape == (n, 8, 2) and c.dtype == np.float32 and k.dtype == np.uint8
    assert f.dtype == np.float32
    np.testing.assert_array_equal(c, corners.astype(np.float32))
    np.testing.assert_array_equal(k, classes.astype(np.uint8))
    np.testing.assert_array_equal(f, conf.astype(np.float32))
    assert not (c.flags.writeable or k.flags.writeable or f.flags.writeable)
    ref = decode_image_boxes(raw)
    assert (stamp, camera) == (ref.stamp_ns, ref.camera_id)
    np.testing.assert_array_equal(c, ref.corners)


def test_image_boxes_columns_camera_id_and_frame_id(store) -> None:
    corners, classes, conf = _columns(2, seed=4)
    backend = TypestoreBackend(store)
    boxes = ImageBoxesArray(STAMP, "P07C02", corners, classes, conf)
    other = bytes(store.serialize_cdr(to_msg(boxes, backend, frame_id="somewhere_else"),
                                      IMAGE_BOXES))
    assert image_boxes_columns(other)[1] == "P07C02"          # camera_id wins
    msg = to_msg(boxes, backend)
    msg.camera_id = ""                                          # falls back to frame_id
    raw = bytes(store.serialize_cdr(msg, IMAGE_BOXES))
    assert image_boxes_columns(raw)[1] == "P07C02" == decode_image_boxes(raw).camera_id


def test_image_boxes_columns_big_endian_falls_back(store) -> None:
    corners, classes, conf = _columns(5, seed=5)
    raw = _reference(store, STAMP, "P01C01", corners, classes, conf, little_endian=False)
    assert raw[:2] == b"\x00\x00"
    stamp, camera, c, k, f = image_boxes_columns(raw)
    assert (stamp, camera) == (STAMP, "P01C01")
    np.testing.assert_array_equal(c, corners.astype(np.float32))
    np.testing.assert_array_equal(k, classes.astype(np.uint8))
    np.testing.assert_array_equal(f, conf.astype(np.float32))


@pytest.mark.parametrize("n", [0, 1, 3])
def test_image_boxes_columns_truncated_raises_field_error(n: int) -> None:
    raw = encode_image_boxes_columns(STAMP, "P01C01", *_columns(n, seed=n))
    for cut in range(len(raw)):
        with pytest.raises(FieldError, match="ImageBoxes"):
            image_boxes_columns(raw[:cut])


def test_image_boxes_columns_disagreeing_lengths(store) -> None:
    msg = to_msg(ImageBoxesArray(STAMP, "P01C01", *_columns(2, seed=6)), TypestoreBackend(store))
    msg.confidences = np.zeros(3, np.float32)
    with pytest.raises(FieldError, match="disagree"):
        image_boxes_columns(bytes(store.serialize_cdr(msg, IMAGE_BOXES)))


def _tracks(n: int, seed: int) -> TracksArray:
    rng = np.random.default_rng(seed)
    return TracksArray(
        stamp_ns=STAMP + seed, ids=rng.integers(0, 2**63, n, dtype=np.uint64) * 2 + 1,
        x=rng.uniform(0, 2e4, n), y=rng.uniform(-60, 60, n), length=rng.uniform(10, 60, n),
        width=rng.uniform(5, 9, n), height=rng.uniform(4, 13, n), speed=rng.normal(0, 80, n),
        direction=rng.choice([-1, 1], n), classes=rng.integers(0, 8, n),
        confidences=rng.random(n), status=rng.integers(0, 3, n))


def _assert_same(got: TracksArray, want: TracksArray) -> None:
    assert got.stamp_ns == want.stamp_ns
    for spec in TracksArray.COLUMNS:
        a, b = getattr(got, spec.name), getattr(want, spec.name)
        assert a.dtype == b.dtype == spec.dtype, spec.name
        assert a.shape == b.shape, spec.name
        np.testing.assert_array_equal(a, b, err_msg=spec.name)
    assert got == want


def test_decode_tracks_equals_from_msg_of_the_bag(tmp_path: Path) -> None:
    written = [_tracks(n, seed) for seed, n in enumerate([0, 1, 2, 3, 5, 8, 17, 400])]
    with BagWriter(tmp_path / "t") as writer:
        for t in written:
            writer.write("/i24/tracks", t.stamp_ns, t)
    reader = BagReader(tmp_path / "t")
    raws = list(reader.messages())
    assert len(raws) == len(written)
    for raw, want in zip(raws, written, strict=True):
        got = decode_tracks(raw.data)
        _assert_same(got, from_msg(reader.decode(raw)))
        _assert_same(got, want)
        assert not got.x.flags.writeable and not got.ids.flags.writeable


@pytest.mark.parametrize("frame_id", ["", "r", "ro", "roa", "road", "roadway", "roadway_12"])
@pytest.mark.parametrize("n", [0, 1, 3])
def test_decode_tracks_alignment_for_every_frame_id_length(store, frame_id: str, n: int) -> None:
    tracks = _tracks(n, seed=20 + n)
    raw = bytes(store.serialize_cdr(to_msg(tracks, TypestoreBackend(store), frame_id=frame_id),
                                    TRACKS))
    _assert_same(decode_tracks(raw), tracks)


def test_decode_tracks_refuses_bad_bytes(store) -> None:
    tracks = _tracks(4, seed=30)
    backend = TypestoreBackend(store)
    raw = bytes(store.serialize_cdr(to_msg(tracks, backend), TRACKS))
    for cut in range(len(raw)):
        with pytest.raises(FieldError, match="Tracks"):
            decode_tracks(raw[:cut])
    big = bytes(store.serialize_cdr(to_msg(tracks, backend), TRACKS, little_endian=False))
    with pytest.raises(FieldError, match="not little-endian"):
        decode_tracks(big)
    msg = to_msg(tracks, backend)
    msg.status = np.zeros(5, np.uint8)
    with pytest.raises(FieldError, match="differ in length"):
        decode_tracks(bytes(store.serialize_cdr(msg, TRACKS)))


ROADWAY_BOXES = "i24_msgs/msg/RoadwayBoxes"


def _roadway(n: int, cameras: list[str], seed: int = 0) -> RoadwayBoxesArray:
    rng = np.random.default_rng(seed)
    return RoadwayBoxesArray(
        stamp_ns=STAMP + n, x=rng.uniform(0, 2e4, n), y=rng.uniform(-60, 60, n),
        length=rng.uniform(10, 60, n), width=rng.uniform(5, 9, n),
        height=rng.uniform(4, 13, n), direction=rng.choice([1, -1], n),
        classes=rng.integers(0, 8, n), confidences=rng.random(n),
        camera_ids=np.array([cameras[k % len(cameras)] for k in range(n)], dtype=object))


@pytest.mark.parametrize("n", [0, 1, 3, 130])
@pytest.mark.parametrize("cameras", [["P01C01"], ["P1"], [""], ["P01C01", "P02C03x"]])
@pytest.mark.parametrize("little_endian", [True, False])
def test_roadway_boxes_decode_as_from_msg(store, n: int, cameras: list[str],
                                          little_endian: bool) -> None:
    boxes = _roadway(n, cameras, seed=n)
    data = bytes(store.serialize_cdr(to_msg(boxes, TypestoreBackend(store)), ROADWAY_BOXES,
                                     little_endian=little_endian))
    got = decode_roadway_boxes(data)
    want = from_msg(store.deserialize_cdr(data, ROADWAY_BOXES))
    assert got.stamp_ns == want.stamp_ns == boxes.stamp_ns
    for name in ("x", "y", "length", "width", "height", "direction", "classes",
                 "confidences"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert getattr(got, name).dtype == getattr(want, name).dtype
    assert got.camera_ids.tolist() == want.camera_ids.tolist() == boxes.camera_ids.tolist()
    if len(cameras) == 1 and little_endian:   # the one-camera bytes of the projector
        columns = {name: getattr(boxes, name) for name in ("x", "y", "length", "width",
                   "height", "direction", "classes", "confidences")}
        assert encode_roadway_columns(boxes.stamp_ns, columns, cameras[0]) == data


@pytest.mark.parametrize("cut", [3, 17, 40, -5])
def test_truncated_roadway_boxes_are_a_field_error(store, cut: int) -> None:
    boxes = _roadway(6, ["P01C01"])
    data = bytes(store.serialize_cdr(to_msg(boxes, TypestoreBackend(store)), ROADWAY_BOXES))
    with pytest.raises(FieldError, match="RoadwayBoxes"):
        decode_roadway_boxes(data[:cut])


@pytest.mark.parametrize("n", [0, 1, 3, 9])
def test_tracks_bytes_equal_the_reference_serializer(store, n: int) -> None:
    rng = np.random.default_rng(n)
    tracks = TracksArray(
        stamp_ns=STAMP + n, ids=rng.integers(0, 2**40, n), x=rng.uniform(0, 2e4, n),
        y=rng.uniform(-60, 60, n), length=rng.uniform(10, 60, n), width=rng.uniform(5, 9, n),
        height=rng.uniform(4, 13, n), speed=rng.uniform(-90, 90, n),
        direction=rng.choice([1, -1], n), classes=rng.integers(0, 8, n),
        confidences=rng.random(n), status=rng.integers(0, 3, n))
    want = bytes(store.serialize_cdr(to_msg(tracks, TypestoreBackend(store)), TRACKS))
    assert encode_tracks(tracks) == want
    np.testing.assert_array_equal(decode_tracks(want).ids, tracks.ids)


IMAGE_BOXES_BATCH = "i24_msgs/msg/ImageBoxesBatch"


@pytest.mark.parametrize("counts", [[], [0], [3], [2, 0, 5], [1, 1, 1, 4]])
def test_image_boxes_batch_equals_the_reference_and_reads_back(store, counts: list[int]) -> None:
    n, f = sum(counts), len(counts)
    corners, classes, conf = _columns(n, seed=n + f)
    cams = [f"P{k:02d}C0{k % 3 + 1}" + "x" * (k % 3) for k in range(f)]
    stamps = STAMP + 33_333_333 * np.arange(f)
    got = encode_image_boxes_batch(STAMP, cams, stamps, np.array(counts, np.uint32), corners,
                                   classes, conf)
    t = store.types
    msg = t[IMAGE_BOXES_BATCH](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=STAMP // 10**9, nanosec=STAMP % 10**9), frame_id=""),
        camera_ids=cams, stamps=[t["builtin_interfaces/msg/Time"](
            sec=int(s) // 10**9, nanosec=int(s) % 10**9) for s in stamps],
        counts=np.array(counts, np.uint32), corners=corners.astype(np.float32).reshape(-1),
        classes=classes.astype(np.uint8), confidences=conf.astype(np.float32))
    assert got == bytes(store.serialize_cdr(msg, IMAGE_BOXES_BATCH))
    frames = image_boxes_batch_frames(got)
    assert [(fr[0], fr[1], len(fr[3])) for fr in frames] == list(zip(
        stamps.tolist(), cams, counts, strict=True))
    if n:
        np.testing.assert_array_equal(np.concatenate([fr[2] for fr in frames]),
                                      corners.astype(np.float32))
        np.testing.assert_array_equal(np.concatenate([fr[4] for fr in frames]),
                                      conf.astype(np.float32))


def test_a_batch_whose_counts_disagree_is_a_field_error() -> None:
    corners, classes, conf = _columns(4)
    data = encode_image_boxes_batch(STAMP, ["P01C01"], np.array([STAMP]), np.array([4]),
                                    corners, classes, conf)
    bad = bytearray(data)
    at = data.index(struct.pack("<I", 4) + struct.pack("<I", 64))   # counts[0], then corners
    bad[at:at + 4] = struct.pack("<I", 5)
    with pytest.raises(FieldError, match="ImageBoxesBatch"):
        image_boxes_batch_frames(bytes(bad))
    with pytest.raises(FieldError, match="ImageBoxesBatch"):
        image_boxes_batch_frames(data[:30])
