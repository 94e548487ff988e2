"""Replay of a fixed detection set: a camera's boxes looked up by frame stamp.

The detector node's ``replay`` mode stands in for the neural detector: for each image it
receives it publishes the boxes the detection set holds for that camera and stamp (read from
a bag's detection topic), never the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import boxes_topic

__all__ = ["DetectionSet"]


@dataclass(frozen=True)
class DetectionSet:
    """``{stamp_ns: ImageBoxesArray}`` of one camera."""

    camera_id: str
    by_stamp: dict[int, ImageBoxesArray]

    @classmethod
    def from_bag(cls, path: str | Path, camera_id: str, topic: str | None = None
                 ) -> DetectionSet:
        """The boxes of ``topic`` (default ``/i24/<cam>/boxes_image``) in a bag."""
        topic = topic or boxes_topic(camera_id)
        if "truth" in topic.split("/"):
            raise I24Error(f"{topic}: the replay detector never reads truth topics")
        reader = BagReader(path)
        if topic not in reader.topics():
            raise I24Error(f"{path}: no topic {topic} to replay")
        return cls(camera_id, {b.stamp_ns: b for _, b in reader.arrays([topic])})

    def boxes_at(self, stamp_ns: int) -> ImageBoxesArray:
        """The frame's boxes; an empty set where the detection set has none."""
        return self.by_stamp.get(stamp_ns) or ImageBoxesArray(stamp_ns=stamp_ns,
                                                               camera_id=self.camera_id)
