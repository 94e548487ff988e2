"""Hypothesis strategies for the message containers (empty arrays included)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from i24_msgs_py.arrays import (
    HomographyRecord,
    ImageBoxesArray,
    RoadwayBoxesArray,
    TracksArray,
)

MAX_ITEMS = 40
stamps = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)
names = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_", min_size=0, max_size=12)


def _column(dtype: str, n: int, tail: tuple[int, ...] = ()) -> st.SearchStrategy[np.ndarray]:
    return arrays(np.dtype(dtype), (n, *tail))


@st.composite
def image_boxes(draw: st.DrawFn) -> ImageBoxesArray:
    n = draw(st.integers(0, MAX_ITEMS))
    return ImageBoxesArray(
        stamp_ns=draw(stamps), camera_id=draw(names),
        corners=draw(_column("float32", n, (8, 2))), classes=draw(_column("uint8", n)),
        confidences=draw(_column("float32", n)))


@st.composite
def roadway_boxes(draw: st.DrawFn) -> RoadwayBoxesArray:
    n = draw(st.integers(0, MAX_ITEMS))
    cols = {spec.name: draw(_column(spec.dtype.name, n)) for spec in RoadwayBoxesArray.COLUMNS
            if spec.name != "camera_ids"}
    cams = np.array(draw(st.lists(names, min_size=n, max_size=n)), dtype=object)
    return RoadwayBoxesArray(stamp_ns=draw(stamps), camera_ids=cams, **cols)


@st.composite
def tracks(draw: st.DrawFn) -> TracksArray:
    n = draw(st.integers(0, MAX_ITEMS))
    cols = {spec.name: draw(_column(spec.dtype.name, n)) for spec in TracksArray.COLUMNS}
    return TracksArray(stamp_ns=draw(stamps), **cols)


@st.composite
def homographies(draw: st.DrawFn) -> HomographyRecord:
    start = draw(stamps)
    until = draw(st.one_of(st.just(0), st.integers(start, 2**31 * 10**9 - 1)))
    return HomographyRecord(
        camera_id=draw(names), direction=draw(st.sampled_from([1, -1])),
        h=draw(_column("float64", 3, (3,))), p=draw(_column("float64", 3, (4,))),
        valid_from_ns=start, valid_until_ns=until, source=draw(st.integers(0, 4)),
        valid=draw(st.booleans()))


any_message = st.one_of(image_boxes(), roadway_boxes(), tracks(), homographies())
