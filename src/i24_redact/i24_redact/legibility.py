"""How much of a plate's characters a frame still shows: edge energy inside its quad.

A plate's characters are edges: dark strokes on a light plate.  The edge energy of a region
is the mean Sobel gradient magnitude of the grey image over the region's pixels (grey
levels per px).  A plate covered black has none inside (its cover reaches beyond it); one
that is only partly covered keeps the energy of the strokes left.  ``LEGIBLE_EDGE_ENERGY``
separates the two on the simulator's plates: the unredacted ones that are big enough to
carry characters (``MIN_PLATE_PX2``) exceed it, the road and the vehicles' bodies do not.

:func:`score_plates` compares a simulated bag's frames before and after redaction at every
plate the simulator drew (``truth.npz``'s ``plate_*``, ``render.plates``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import camera_of_topic, image_topic
from i24_redact.plates import signed_areas

__all__ = ["LEGIBLE_EDGE_ENERGY", "MIN_PLATE_PX2", "MIN_VISIBLE", "PlateScore", "edge_energy",
           "quad_areas", "quad_pixels", "score_plates"]

#: grey levels per px: above it a region shows strokes (the simulator's plates at >= 16 px^2:
#: 1st percentile 69; the road and bodies under a plate-sized window: 99th percentile 29)
LEGIBLE_EDGE_ENERGY = 40.0
#: px^2: smaller plates are a smudge of a few pixels
MIN_PLATE_PX2 = 16.0
#: a plate counts as visible when no nearer vehicle covers more than this of it
MIN_VISIBLE = 0.9


def quad_areas(quads: np.ndarray) -> np.ndarray:
    """(K,) px^2 of quads (K, 4, 2) px."""
    return np.abs(signed_areas(quads))


def edge_energy(image: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(K,) mean gradient magnitude (grey levels / px) of ``image`` (H, W, 3) uint8 inside
    each quad (K, 4, 2) px; 0 for a quad that covers no pixel centre."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    magnitude = cv2.magnitude(gx, gy) / 4.0          # Sobel's 3x3 weights sum to 4
    out = np.zeros(len(quads))
    for k, quad in enumerate(quads):
        window = quad_pixels(quad, grey.shape)
        if window is not None:
            out[k] = float(magnitude[window[0]][window[1]].mean())
    return out


def quad_pixels(quad: np.ndarray, shape: tuple[int, ...]
                ) -> tuple[tuple[slice, slice], np.ndarray] | None:
    """The pixels of a convex quad (4, 2) px in an image of ``shape`` (H, W, ...): its
    bounding window (row and column slices) and the (h, w) bool of the window's pixels
    inside it; None where it covers no pixel of the image."""
    h, w = shape[:2]
    x0, y0 = np.maximum(np.floor(quad.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(quad.max(axis=0)).astype(int) + 1, (w, h))
    if x1 <= x0 or y1 <= y0:
        return None
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillConvexPoly(mask, np.round((quad - (x0, y0)) * 4).astype(np.int32), 1,
                       cv2.LINE_8, 2)
    inside = mask > 0
    return ((slice(y0, y1), slice(x0, x1)), inside) if inside.any() else None


@dataclass(frozen=True)
class PlateScore:
    """Plates of a simulated bag before and after redaction.

    Attributes:
        visible: plates drawn >= ``MIN_PLATE_PX2`` and >= ``MIN_VISIBLE`` uncovered.
        legible: of those, the ones whose raw edge energy exceeds ``LEGIBLE_EDGE_ENERGY``.
        still_legible: of those, the ones that still exceed it after redaction.
    """

    visible: int
    legible: int
    still_legible: int

    @property
    def redacted_fraction(self) -> float:
        """Share of the legible plates that redaction made illegible."""
        return 1.0 - self.still_legible / max(self.legible, 1)


def _frames(bag: Path, cameras: list[str], topic: Callable[[str], str] = image_topic
            ) -> Iterator[tuple[tuple[int, int], np.ndarray]]:
    """((camera index, frame number of that camera), BGR image), in the bag's order."""
    seen = dict.fromkeys(range(len(cameras)), 0)
    for raw, msg in BagReader(bag).read([topic(c) for c in cameras]):
        cam = cameras.index(camera_of_topic(raw.topic) or "")
        image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise I24Error(f"{bag}: {raw.topic}: an image that is not a readable JPEG")
        yield (cam, seen[cam]), image
        seen[cam] += 1


def _pairs(before: Iterator[tuple[tuple[int, int], np.ndarray]],
           after: Iterator[tuple[tuple[int, int], np.ndarray]], where: str
           ) -> Iterator[tuple[tuple[int, int], np.ndarray, np.ndarray]]:
    """The frames of two bags paired by key as they stream (only the frames one bag is
    ahead by are held: none where both keep one order, a few for a recorded graph)."""
    waiting: tuple[dict, dict] = ({}, {})
    for a, b in itertools.zip_longest(before, after):
        for side, item in enumerate((a, b)):
            if item is not None:
                waiting[side][item[0]] = item[1]
        for key in {item[0] for item in (a, b) if item is not None}:
            if key in waiting[0] and key in waiting[1]:
                yield key, waiting[0].pop(key), waiting[1].pop(key)
    if waiting[0] or waiting[1]:
        raise I24Error(f"{where}: {len(waiting[0])} frames of the raw bag and "
                       f"{len(waiting[1])} of the redacted one have no counterpart")


def score_plates(raw_bag: str | Path, redacted_bag: str | Path,
                 topic: Callable[[str], str] = image_topic) -> PlateScore:
    """Score ``redacted_bag`` (its images on ``topic(camera)``: the redactor node records
    ``redacted_image_topic``) against the simulated ``raw_bag`` (with ``render.plates`` and
    every frame rendered) it was redacted from."""
    raw_bag = Path(raw_bag)
    with np.load(raw_bag / "truth.npz") as truth:
        if "plate_quads" not in truth:
            raise I24Error(f"{raw_bag}: truth.npz has no plates (simulate with render.plates)")
        quads, cam, frame = truth["plate_quads"], truth["plate_camera"], truth["plate_frame"]
        shown = (truth["plate_visible"] >= MIN_VISIBLE) & (quad_areas(quads) >= MIN_PLATE_PX2)
        cameras = [str(c) for c in truth["camera_ids"]]
    e0, e1 = np.zeros(len(quads)), np.zeros(len(quads))
    for key, image, redacted in _pairs(_frames(raw_bag, cameras),
                                       _frames(Path(redacted_bag), cameras, topic),
                                       str(redacted_bag)):
        rows = np.flatnonzero((cam == key[0]) & (frame == key[1]) & shown)
        if len(rows):
            e0[rows] = edge_energy(image, quads[rows])
            e1[rows] = edge_energy(redacted, quads[rows])
    legible = shown & (e0 > LEGIBLE_EDGE_ENERGY)
    return PlateScore(int(shown.sum()), int(legible.sum()),
                      int((legible & (e1 > LEGIBLE_EDGE_ENERGY)).sum()))
