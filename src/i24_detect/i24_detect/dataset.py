"""Training samples: 6-channel inputs with their truth boxes, from i24_sim bags or from
I24-3D-style annotation files.

From a bag: each camera's ``image/compressed`` frames (the rolling average updated with every
frame) and ``truth/boxes_image`` boxes (confidence = visible fraction; boxes less visible
than ``min_visible`` are left out), every ``every``-th frame kept.  The calibration's P gives
the camera's vanishing points for the loss.

I24-3D style: a CSV with columns ``image,camera,class,fbr_x,fbr_y,...,btl_y`` (one row per
box, images relative to the CSV, listed in time order per camera).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from i24_calib.calibration import Calibration
from i24_calib.reestimate.background import decode_jpeg
from i24_detect.frames import RollingAverage, network_input, vanishing_points
from i24_msgs_py.arrays import CORNER_NAMES, ImageBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.convert import from_msg
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import camera_of_topic, image_topic, truth_boxes_topic

__all__ = ["Sample", "camera_vps", "flip", "load_i24_3d", "samples_from_bag"]

_NS = 1_000_000_000
CORNER_COLUMNS = [f"{c}_{a}" for c in CORNER_NAMES for a in ("x", "y")]
#: corner order after a left-right mirror: fbr <-> fbl, bbr <-> bbl, ...
_MIRROR = [CORNER_NAMES.index(n[:2] + ("l" if n[2] == "r" else "r")) for n in CORNER_NAMES]


@dataclass(frozen=True, eq=False)
class Sample:
    """One training image.  image: (h, w, 6) uint8 at the model's scale; corners: (M, 8, 2)
    px at that scale; classes: (M,); vps: (3, 3) homogeneous or None; stamp_ns, camera_id;
    scale: model px per original px."""

    camera_id: str
    stamp_ns: int
    image: np.ndarray
    corners: np.ndarray
    classes: np.ndarray
    vps: np.ndarray | None
    scale: float = 1.0


def camera_vps(cal: Calibration, camera_id: str, scale: float) -> np.ndarray | None:
    """Vanishing points of a camera from its first valid side (road tangent at mid-view)."""
    for side in cal.sides.values():
        if side.camera_id == camera_id and side.valid and side.extent is not None:
            x = 0.5 * (side.extent[0] + side.extent[1])
            pts, _ = cal.roadway.roadway_to_state(np.array([x, x + 10.0]),
                                                  np.full(2, 12.0 * side.direction))
            return vanishing_points(side.p, pts[1] - pts[0], scale)
    return None


def samples_from_bag(bag: str | Path, size: tuple[int, int] = (480, 270), every: int = 1,
                     min_visible: float = 0.3, cameras: Iterable[str] | None = None,
                     average_frames: float = 50.0, progress: bool = True) -> list[Sample]:
    """Samples of a simulated bag (see the module docstring); ``size`` = (w, h)."""
    reader = BagReader(bag)
    cal = Calibration.load(Path(bag) / "calibration")
    cams = sorted(cameras) if cameras is not None else cal.camera_ids
    topics = [t for c in cams for t in (image_topic(c), truth_boxes_topic(c))]
    present = reader.topics()
    missing = [t for t in topics if t not in present]
    if missing:
        raise I24Error(f"{bag}: no topic {missing[0]} (render the frames: render.enabled)")
    avg = {c: RollingAverage(average_frames) for c in cams}
    truth: dict[str, ImageBoxesArray] = {}
    seen = dict.fromkeys(cams, 0)
    out: list[Sample] = []
    vps = {}
    for raw in tqdm(reader.messages(topics), desc="frames", unit="msg", disable=not progress):
        cam = camera_of_topic(raw.topic)
        if cam is None:
            raise I24Error(f"{raw.topic}: not a per-camera topic")
        if raw.topic.endswith("boxes_image"):
            truth[cam] = from_msg(reader.decode(raw))
            continue
        msg = reader.decode(raw)
        frame = decode_jpeg(msg.data)
        if frame is None:
            continue
        mean = avg[cam].update(frame)
        seen[cam] += 1
        boxes = truth.get(cam)
        stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
        if (seen[cam] - 1) % every or boxes is None or boxes.stamp_ns != stamp:
            continue
        s = size[0] / frame.shape[1]
        keep = boxes.confidences >= min_visible
        if cam not in vps:
            vps[cam] = camera_vps(cal, cam, s)
        out.append(Sample(cam, stamp, network_input(frame, mean, size),
                          (boxes.corners[keep] * s).astype(np.float32),
                          boxes.classes[keep].astype(np.int64), vps[cam], s))
    return out


def flip(sample: Sample) -> Sample:
    """The left-right mirror image (corners re-labeled: right becomes left)."""
    w = sample.image.shape[1]
    corners = sample.corners[:, _MIRROR].copy()
    corners[..., 0] = w - 1 - corners[..., 0]
    vps = None
    if sample.vps is not None:
        vps = sample.vps.copy()
        vps[:, 0] = (w - 1) * vps[:, 2] - vps[:, 0]
    return Sample(sample.camera_id, sample.stamp_ns, sample.image[:, ::-1].copy(), corners,
                  sample.classes, vps, sample.scale)


def load_i24_3d(csv_path: str | Path, size: tuple[int, int] = (480, 270),
                average_frames: float = 50.0) -> list[Sample]:
    """Samples from an I24-3D-style CSV (see the module docstring); no vanishing points."""
    path = Path(csv_path)
    try:
        rows = list(csv.DictReader(path.open()))
    except OSError as exc:
        raise I24Error(f"{path}: {exc}") from None
    need = {"image", "camera", "class", *CORNER_COLUMNS}
    if rows and not need <= set(rows[0]):
        raise I24Error(f"{path}: missing columns {sorted(need - set(rows[0]))[:3]} ...")
    by_image: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        by_image.setdefault(r["image"], []).append(r)
    avg: dict[str, RollingAverage] = {}
    out = []
    for k, (name, boxes) in enumerate(by_image.items()):
        frame = cv2.imread(str(path.parent / name), cv2.IMREAD_COLOR)
        if frame is None:
            raise I24Error(f"{path}: image {name} does not load")
        cam = boxes[0]["camera"]
        mean = avg.setdefault(cam, RollingAverage(average_frames)).update(frame)
        s = size[0] / frame.shape[1]
        corners = np.array([[float(b[c]) for c in CORNER_COLUMNS] for b in boxes]).reshape(
            -1, 8, 2) * s
        out.append(Sample(cam, k, network_input(frame, mean, size), corners.astype(np.float32),
                          np.array([int(b["class"]) for b in boxes]), None, s))
    return out
