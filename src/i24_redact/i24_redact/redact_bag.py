"""Redact a recorded bag's camera images (``i24-redact BAG``).

The output bag holds every message of the input; each ``/i24/<cam>/image/compressed``
image is replaced by its redacted copy (the unredacted images are not written), made with
the boxes of the same camera and stamp (the detector's ``/i24/<cam>/boxes_image`` by
default).  Beside it: ``redactions.json`` (the plan applied, so it travels with the data)
and ``redaction_report.json`` (what was covered, per camera), and a copy of what else the
input folder holds (an i24-sim scenario's ``calibration/``, ``truth.npz``,
``manifest.json``): the redacted folder stands in for the input everywhere.  An image with
no boxes of its stamp gets the masks and polygons only, and is counted
(``images_without_boxes``).  A vehicle the detector missed for a frame or two but found in
the frames before and after is covered from the interpolation of those boxes
(:mod:`i24_redact.bridging`, ``boxes_bridged``).
"""

from __future__ import annotations

import json
import shutil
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
from i24_redact.bridging import Boxes, BridgeConfig, with_bridged
from i24_redact.polygons import write_redactions
from i24_redact.redactor import FrameRedaction, Redactor

__all__ = ["BOX_SOURCES", "DEFAULT_BRIDGE", "BagRedaction", "BoxIndex", "redact_bag",
           "write_report"]

_IMAGE_TYPE = "sensor_msgs/msg/CompressedImage"
DEFAULT_BRIDGE = BridgeConfig()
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

    def count(self, camera: str, done: FrameRedaction, boxes: Boxes | None,
              bridged: int) -> None:
        """Count one redacted image of ``camera``: what was covered, from which boxes."""
        counts = self.per_camera[camera]
        counts.update(done.counts())
        counts["images"] += 1
        counts["boxes_bridged"] += bridged
        counts["images_without_boxes"] += boxes is None


def _image_cameras(reader: BagReader) -> list[str]:
    cams = sorted(c for t, m in reader.topics().items()
                  if m == _IMAGE_TYPE and (c := camera_of_topic(t)) and t == image_topic(c))
    if not cams:
        raise BagError(reader.path, "has no /i24/<cam>/image/compressed topics to redact")
    return cams


class BoxIndex:
    """Every camera's boxes in a bag by stamp, and each stamp's neighbours (for bridging)."""

    def __init__(self, reader: BagReader, cams: list[str], source: str = "detections"
                 ) -> None:
        topics = {BOX_SOURCES[source](c): c for c in cams}
        self.boxes: dict[tuple[str, int], Boxes] = {}
        stamps: dict[str, list[int]] = defaultdict(list)
        for raw in reader.messages(topics):
            a: ImageBoxesArray = from_msg(reader.decode(raw))
            self.boxes[(topics[raw.topic], a.stamp_ns)] = (a.corners, a.classes)
            stamps[topics[raw.topic]].append(a.stamp_ns)
        self.stamps = {c: np.unique(s) for c, s in stamps.items()}

    def frame(self, cam: str, stamp: int, bridge: BridgeConfig | None
              ) -> tuple[Boxes | None, int]:
        """The frame's boxes (bridged ones added) and the number bridged."""
        now = self.boxes.get((cam, stamp))
        if bridge is None:
            return now, 0
        s = self.stamps.get(cam, np.zeros(0, np.int64))
        i = int(np.searchsorted(s, stamp))
        j = i + 1 if i < len(s) and s[i] == stamp else i
        n = bridge.max_missed
        before = [self.boxes[(cam, int(t))] for t in s[max(i - n, 0):i][::-1]]
        after = [self.boxes[(cam, int(t))] for t in s[j:j + n]]
        return with_bridged(before, now, after, bridge)


def redact_bag(bag: str | Path, out: str | Path, redactor: Redactor,
               boxes: str = "detections", progress: bool = True,
               bridge: BridgeConfig | None = DEFAULT_BRIDGE,
               boxes_bag: str | Path | None = None) -> BagRedaction:
    """Write ``out``: ``bag`` with its camera images redacted by ``redactor`` (``bridge``:
    also cover the vehicles missed for a frame or two, :mod:`i24_redact.bridging`; None:
    not), the plates from the boxes of ``boxes_bag`` (default ``bag`` itself)."""
    out = Path(out)
    if out.exists():
        raise BagError(out, "exists already; not overwriting")
    reader = BagReader(bag)
    cams = _image_cameras(reader)
    index = BoxIndex(BagReader(boxes_bag) if boxes_bag else reader, cams, boxes)
    images = set(map(image_topic, cams))
    result = BagRedaction(out)
    with BagWriter(out) as writer:
        for topic, msgtype in reader.topics().items():
            writer.add_topic(topic, msgtype)
        for raw in tqdm(reader.messages(), desc="redact", unit="msg", disable=not progress):
            if raw.topic in images:
                writer.write_raw(raw.topic, raw.log_time_ns, _redacted(
                    reader, writer, raw, redactor, index, bridge, result))
                result.images += 1
            else:
                writer.write_raw(raw.topic, raw.log_time_ns, raw.data)
            result.messages += 1
    _copy_sidecars(Path(bag), out)
    write_report(result, redactor, bag, boxes, cams)
    return result


def write_report(result: BagRedaction, redactor: Redactor, source: str | Path, boxes: str,
                 cams: list[str]) -> None:
    """``redactions.json`` (the plan applied) and ``redaction_report.json`` into the
    output folder."""
    write_redactions(redactor.plan, result.out / "redactions.json")
    (result.out / "redaction_report.json").write_text(json.dumps(
        {"input": str(source), "boxes": boxes, "images": result.images,
         "cameras_not_in_input": sorted(set(redactor.plan.cameras()) - set(cams)),
         "totals": dict(result.totals()),
         "per_camera": {c: dict(v) for c, v in sorted(result.per_camera.items())}}, indent=1))


def _copy_sidecars(bag: Path, out: Path) -> None:
    """Copy what a bag folder holds beside the bag (an i24-sim scenario's calibration/,
    truth.npz, manifest.json), so the redacted folder stands in for the input."""
    if not bag.is_dir():
        return
    for entry in bag.iterdir():
        if entry.suffix == ".mcap" or entry.name == "metadata.yaml" or (out / entry.name).exists():
            continue
        if entry.is_dir():
            shutil.copytree(entry, out / entry.name)
        else:
            shutil.copy2(entry, out / entry.name)


def _redacted(reader: BagReader, writer: BagWriter, raw, redactor: Redactor,
              index: BoxIndex, bridge: BridgeConfig | None, result: BagRedaction) -> bytes:
    msg = reader.decode(raw)
    cam = camera_of_topic(raw.topic) or ""
    stamp = int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)
    boxes, bridged = index.frame(cam, stamp, bridge)
    corners, classes = boxes if boxes is not None else (None, None)
    data, done = redactor.redact_jpeg(cam, stamp, np.asarray(msg.data, np.uint8), corners,
                                      classes)
    result.count(cam, done, boxes, bridged)
    types = writer.store.types
    new = types[_IMAGE_TYPE](header=msg.header, format="jpeg",
                             data=np.frombuffer(data, np.uint8))
    return bytes(writer.store.serialize_cdr(new, _IMAGE_TYPE))
