"""Redact a recorded bag's camera images (``i24-redact BAG``).

The output bag holds every message of the input; each ``/i24/<cam>/image/compressed``
image is replaced by its redacted copy (the unredacted images are not written), made with
the boxes of the same camera and stamp (the detector's ``/i24/<cam>/boxes_image`` by
default).  Beside it: ``redactions.json`` (the plan applied, so it travels with the data)
and ``redaction_report.json`` (what was covered, per camera).  An image with no boxes of its
stamp gets the masks and polygons only, and is counted (``images_without_boxes``).
"""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.convert import from_msg
from i24_msgs_py.errors import BagError
from i24_msgs_py.topics import boxes_topic, camera_of_topic, image_topic, truth_boxes_topic
from i24_redact.polygons import write_redactions
from i24_redact.redactor import Redactor

__all__ = ["BOX_SOURCES", "BagRedaction", "redact_bag"]

_IMAGE_TYPE = "sensor_msgs/msg/CompressedImage"
_NS = 1_000_000_000
#: where the plates' boxes come from: the detector's, or (simulated bags) the truth's
BOX_SOURCES = {"detections": boxes_topic, "truth": truth_boxes_topic}


@dataclass
class BagRedaction:
    """What :func:`redact_bag` did: images redacted and the counts, per camera."""

    out: Path
    images: int = 0
    messages: int = 0
    per_camera: dict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))

    def totals(self) -> Counter[str]:
        out: Counter[str] = Counter()
        for counts in self.per_camera.values():
            out.update(counts)
        return out


def _image_cameras(reader: BagReader) -> list[str]:
    cams = sorted(c for t, m in reader.topics().items()
                  if m == _IMAGE_TYPE and (c := camera_of_topic(t)) and t == image_topic(c))
    if not cams:
        raise BagError(reader.path, "has no /i24/<cam>/image/compressed topics to redact")
    return cams


def _boxes_by_stamp(reader: BagReader, cams: list[str], source: str
                    ) -> dict[tuple[str, int], ImageBoxesArray]:
    topics = {BOX_SOURCES[source](c): c for c in cams}
    out = {}
    for raw in reader.messages(topics):
        boxes = from_msg(reader.decode(raw))
        out[(topics[raw.topic], boxes.stamp_ns)] = boxes
    return out


def redact_bag(bag: str | Path, out: str | Path, redactor: Redactor,
               boxes: str = "detections", progress: bool = True) -> BagRedaction:
    """Write ``out``: ``bag`` with its camera images redacted by ``redactor``."""
    out = Path(out)
    if out.exists():
        raise BagError(out, "exists already; not overwriting")
    reader = BagReader(bag)
    cams = _image_cameras(reader)
    by_stamp = _boxes_by_stamp(reader, cams, boxes)
    images = set(map(image_topic, cams))
    result = BagRedaction(out)
    with BagWriter(out) as writer:
        for topic, msgtype in reader.topics().items():
            writer.add_topic(topic, msgtype)
        for raw in tqdm(reader.messages(), desc="redact", unit="msg", disable=not progress):
            if raw.topic in images:
                writer.write_raw(raw.topic, raw.log_time_ns, _redacted(
                    reader, writer, raw, redactor, by_stamp, result))
                result.images += 1
            else:
                writer.write_raw(raw.topic, raw.log_time_ns, raw.data)
            result.messages += 1
    write_redactions(redactor.plan, out / "redactions.json")
    (out / "redaction_report.json").write_text(json.dumps(
        {"input": str(bag), "boxes": boxes, "images": result.images,
         "cameras_not_in_bag": sorted(set(redactor.plan.cameras()) - set(cams)),
         "totals": dict(result.totals()),
         "per_camera": {c: dict(v) for c, v in sorted(result.per_camera.items())}}, indent=1))
    return result


def _redacted(reader: BagReader, writer: BagWriter, raw, redactor: Redactor,
              by_stamp: dict[tuple[str, int], ImageBoxesArray], result: BagRedaction) -> bytes:
    msg = reader.decode(raw)
    cam = camera_of_topic(raw.topic) or ""
    stamp = int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)
    boxes = by_stamp.get((cam, stamp))
    counts = result.per_camera[cam]
    if boxes is None:
        counts["images_without_boxes"] += 1
    data, done = redactor.redact_jpeg(cam, stamp, np.asarray(msg.data, np.uint8),
                                      None if boxes is None else boxes.corners,
                                      None if boxes is None else boxes.classes)
    counts.update(done.counts())
    counts["images"] += 1
    types = writer.store.types
    new = types[_IMAGE_TYPE](header=msg.header, format="jpeg",
                             data=np.frombuffer(data, np.uint8))
    return bytes(writer.store.serialize_cdr(new, _IMAGE_TYPE))
