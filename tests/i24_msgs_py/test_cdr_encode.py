"""The vectorized RoadwayBoxes encoder writes exactly the bytes rosbags' serializer writes."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.cdr import encode_roadway_boxes
from i24_msgs_py.convert import TypestoreBackend, to_msg
from i24_msgs_py.typestore import i24_typestore


def _boxes(n: int, camera: str | list[str], seed: int = 0) -> RoadwayBoxesArray:
    rng = np.random.default_rng(seed)
    ids = np.array(camera if isinstance(camera, list) else [camera] * n, dtype=object)
    return RoadwayBoxesArray(
        stamp_ns=1_623_877_200_123_456_789 + n, x=rng.uniform(0, 2e4, n),
        y=rng.uniform(-60, 60, n), length=rng.uniform(10, 60, n), width=np.full(n, 6.5),
        height=np.full(n, 5.0), direction=np.where(rng.random(n) < 0.5, 1, -1),
        classes=rng.integers(0, 8, n), confidences=rng.random(n), camera_ids=ids)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 555])
@pytest.mark.parametrize("camera", ["", "P01C01", "abc", "abcd"])
def test_bytes_equal_the_reference_serializer(n: int, camera: str) -> None:
    store = i24_typestore()
    boxes = _boxes(n, camera)
    ref = bytes(store.serialize_cdr(to_msg(boxes, TypestoreBackend(store)),
                                    "i24_msgs/msg/RoadwayBoxes"))
    assert encode_roadway_boxes(boxes) == ref


def test_mixed_cameras_fall_back_and_bags_read_back(tmp_path) -> None:
    mixed = _boxes(2, ["P01C01", "P01C02"])
    assert encode_roadway_boxes(mixed) is None
    same = _boxes(5, "P02C01", seed=3)
    with BagWriter(tmp_path / "b") as writer:
        writer.write("/i24/roadway/boxes", same.stamp_ns, same)
        writer.write("/i24/roadway/boxes", mixed.stamp_ns, mixed)
    got = [b for _, b in BagReader(tmp_path / "b").arrays()]
    assert got == [same, mixed]
