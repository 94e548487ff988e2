"""Container validation: shapes, lengths and dtypes are checked; inputs are never aliased."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import (
    CORNER_NAMES,
    Direction,
    HomographyRecord,
    ImageBoxesArray,
    RoadwayBoxesArray,
)
from i24_msgs_py.classes import CLASS_NAMES, VehicleClass, class_from_name
from i24_msgs_py.errors import FieldError


def test_corner_order_uses_the_seeds_names() -> None:
    assert CORNER_NAMES == ("fbr", "fbl", "bbr", "bbl", "ftr", "ftl", "btr", "btl")


def test_class_table_matches_the_fitted_kalman_parameters() -> None:
    assert [c.label for c in VehicleClass] == [
        "sedan", "midsize", "van", "pickup", "semi", "truck (other)", "motorcycle", "trailer"]
    assert class_from_name("Truck") is VehicleClass.TRUCK
    assert len(CLASS_NAMES) == 8
    with pytest.raises(KeyError, match="unknown vehicle class 'bus'"):
        class_from_name("bus")


def test_inputs_are_copied_and_read_only() -> None:
    corners = np.ones((1, 8, 2))
    boxes = ImageBoxesArray(stamp_ns=0, camera_id="C", corners=corners, classes=[1],
                            confidences=[0.9])
    corners[0, 0, 0] = 5.0
    assert boxes.corners[0, 0, 0] == 1.0
    assert boxes.corners.dtype == np.float32
    with pytest.raises(ValueError, match="read-only"):
        boxes.corners[0, 0, 0] = 2.0


def test_wrong_corner_shape_is_named() -> None:
    with pytest.raises(FieldError, match=r"ImageBoxes\.corners: shape \(2, 16\) is not"):
        ImageBoxesArray(stamp_ns=0, camera_id="C", corners=np.zeros((2, 16)),
                        classes=[0, 0], confidences=[1, 1])


def test_length_mismatch_is_named() -> None:
    with pytest.raises(FieldError, match=r"RoadwayBoxes\.width: has 1 entries, expected 2"):
        RoadwayBoxesArray(stamp_ns=0, x=[0, 1], y=[0, 0], length=[1, 1], width=[1],
                          height=[1, 1], direction=[1, 1], classes=[0, 0],
                          confidences=[1, 1], camera_ids=np.array(["a", "b"], dtype=object))


def test_select_keeps_columns_aligned() -> None:
    boxes = RoadwayBoxesArray(stamp_ns=7, x=[0, 1, 2], y=[0, 1, 2], length=[1, 2, 3],
                              width=[1, 1, 1], height=[1, 1, 1], direction=[1, -1, 1],
                              classes=[0, 1, 2], confidences=[0.1, 0.2, 0.3],
                              camera_ids=np.array(["a", "b", "c"], dtype=object))
    sub = boxes.select(boxes.direction == 1)
    assert sub.x.tolist() == [0, 2] and sub.camera_ids.tolist() == ["a", "c"]
    assert sub.stamp_ns == 7


def test_homography_record_checks_sizes_and_interval() -> None:
    rec = HomographyRecord("P01C01", Direction.EB, np.eye(3), np.zeros(12), 10, 20)
    assert rec.p.shape == (3, 4) and rec.covers(10) and not rec.covers(20)
    with pytest.raises(FieldError, match=r"Homography\.h: must hold 9 numbers"):
        HomographyRecord("P01C01", Direction.EB, np.eye(2), np.zeros(12))
    with pytest.raises(FieldError, match="valid_until"):
        HomographyRecord("P01C01", Direction.EB, np.eye(3), np.zeros(12), 20, 10)
