"""numpy -> message -> CDR -> message -> numpy is exact, through rclpy and through rosbags."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray, TracksArray
from i24_msgs_py.convert import MSG_TYPES, TypestoreBackend, from_msg, to_msg
from i24_msgs_py.errors import FieldError
from i24_msgs_py.typestore import deserialize_cdr, i24_typestore

from .strategies import any_message, image_boxes

rclpy_serialization = pytest.importorskip("rclpy.serialization")


def _rclpy_class(data: object) -> type:
    from i24_msgs import msg

    return getattr(msg, MSG_TYPES[type(data)].rsplit("/", 1)[-1])


@settings(max_examples=150, deadline=None)
@given(any_message)
def test_round_trip_through_rclpy_cdr(data: object) -> None:
    raw = rclpy_serialization.serialize_message(to_msg(data))
    back = from_msg(rclpy_serialization.deserialize_message(raw, _rclpy_class(data)))
    assert back == data


@settings(max_examples=150, deadline=None)
@given(any_message)
def test_rosbags_and_rclpy_read_each_others_cdr(data: object) -> None:
    # Bytes differ in padding only: rclpy leaves alignment (and trailing) padding as it finds it.
    store = i24_typestore()
    msgtype = MSG_TYPES[type(data)]
    ours = bytes(store.serialize_cdr(to_msg(data, TypestoreBackend(store)), msgtype))
    theirs = rclpy_serialization.serialize_message(to_msg(data))
    assert from_msg(deserialize_cdr(store, theirs, msgtype)) == data
    assert from_msg(rclpy_serialization.deserialize_message(ours, _rclpy_class(data))) == data


def test_empty_messages_round_trip() -> None:
    for data in (ImageBoxesArray(stamp_ns=0, camera_id="C"), RoadwayBoxesArray(stamp_ns=1),
                 TracksArray(stamp_ns=2)):
        raw = rclpy_serialization.serialize_message(to_msg(data))
        back = from_msg(rclpy_serialization.deserialize_message(raw, _rclpy_class(data)))
        assert back == data and len(back) == 0


def test_corners_not_a_multiple_of_16_names_the_field() -> None:
    msg = to_msg(ImageBoxesArray(stamp_ns=0, camera_id="C", corners=np.zeros((2, 8, 2)),
                                 classes=[0, 1], confidences=[0.5, 0.5]))
    msg.corners.append(1.0)
    with pytest.raises(FieldError, match=r"ImageBoxes\.corners: has 33 values"):
        from_msg(msg)


def test_inconsistent_lengths_name_the_field() -> None:
    msg = to_msg(TracksArray(stamp_ns=0, ids=[1, 2], x=[0, 1], y=[0, 0], length=[1, 1],
                             width=[1, 1], height=[1, 1], speed=[0, 0], direction=[1, 1],
                             classes=[0, 0], confidences=[1, 1], status=[1, 1]))
    msg.speed.append(3.0)
    with pytest.raises(FieldError, match=r"Tracks\.speed: has 3 entries, expected 2"):
        from_msg(msg)


def test_stamp_outside_ros_time_is_refused() -> None:
    with pytest.raises(FieldError, match="header.stamp"):
        to_msg(TracksArray(stamp_ns=2**31 * 10**9))


@settings(max_examples=150, deadline=None)
@given(image_boxes())
def test_raw_cdr_fast_path_equals_the_message_path(data: ImageBoxesArray) -> None:
    from i24_msgs_py.cdr import decode_image_boxes

    raw = rclpy_serialization.serialize_message(to_msg(data))
    assert decode_image_boxes(raw) == data


def test_raw_cdr_fast_path_rejects_bad_bytes() -> None:
    from i24_msgs_py.cdr import decode_image_boxes

    raw = rclpy_serialization.serialize_message(to_msg(ImageBoxesArray(
        stamp_ns=5, camera_id="C", corners=np.zeros((3, 8, 2)), classes=[0, 1, 2],
        confidences=[1, 1, 1])))
    with pytest.raises(FieldError, match="ImageBoxes"):
        decode_image_boxes(raw[:60])
    with pytest.raises(FieldError, match="encapsulation"):
        decode_image_boxes(b"\x07\x07\x00\x00")
