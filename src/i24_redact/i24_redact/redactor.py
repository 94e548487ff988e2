"""Redact one camera frame: virtual masks, time-ranged polygons and licence plates.

Per frame (seed App. 7-8): the polygons active at the frame's stamp in ``blur`` mode are
box-blurred (one blur of their bounding rectangle); then the ``fill`` polygons and every
plate region of the frame's boxes (:mod:`i24_redact.plates`) are filled black, each whole
(overlaps included), and the virtual masks (made once per camera and frame size, grown to
whole JPEG blocks so that they decode to exactly 0) are set to 0.  The caller's image is
never changed.  On JPEG bytes, :meth:`Redactor.redact_jpeg` decodes once and encodes once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

from i24_msgs_py.classes import VehicleClass
from i24_msgs_py.errors import FieldError, I24Error
from i24_msgs_py.settings import check_settings, setting
from i24_redact.plates import PlateConfig, grow_quads, plate_regions
from i24_redact.polygons import RedactionPlan

__all__ = ["PLATE_FILLS", "FrameRedaction", "RedactionError", "Redactor", "RedactorConfig"]

PLATE_FILLS = ("black", "surround")
_SURROUND_PX = 2.0  # how far outside a plate's cover its surround colour is sampled
_SHIFT = 2        # fractional bits of the polygons' vertices for cv2.fillPoly
_MASK_GROW_PX = 2  # a virtual mask's margin before it is snapped to blocks (JPEG chroma)


class RedactionError(I24Error, ValueError):
    """A frame cannot be redacted (unreadable JPEG, wrong shape); names the camera."""


@dataclass(frozen=True)
class RedactorConfig:
    """What the redactor covers, and how."""

    plates: bool = setting(True, doc="black out the plate on each box's visible end face")
    plate: PlateConfig = field(default_factory=PlateConfig)
    #: side of the box blur of ``blur`` polygons (px at the frame's size)
    blur_px: int = setting(41, ge=3, le=301)
    #: virtual masks are grown by ``_MASK_GROW_PX`` and to whole blocks of this size (px;
    #: JPEG's 16 px 4:2:0 units), so that once encoded every pixel of them decodes to
    #: exactly 0; 1: the polygon exactly (JPEG's ringing then leaves small values inside)
    mask_block_px: int = setting(16, ge=1, le=64)
    jpeg_quality: int = setting(90, ge=1, le=100)
    #: what covers a plate: ``black`` (the seed's rectangle), or ``surround``: the median
    #: colour of four points just outside the cover (the vehicle's own paint; no pixel of
    #: the plate), which a detector trained on unredacted frames notices less
    plate_fill: str = setting("black", choices=PLATE_FILLS)

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class FrameRedaction:
    """What one frame got: plates covered, virtual masks, blurred and filled polygons."""

    plates: int = 0
    masks: int = 0
    blurred: int = 0
    filled: int = 0

    def counts(self) -> dict[str, int]:
        return {"plates": self.plates, "masks": self.masks, "polygons_blurred": self.blurred,
                "polygons_filled": self.filled}


def _fixed(polys: list[np.ndarray] | np.ndarray) -> list[np.ndarray]:
    return [np.round(p * (1 << _SHIFT)).astype(np.int32) for p in polys]


def _block_mask(polys: list[np.ndarray], height: int, width: int, block: int) -> np.ndarray:
    """(H, W) bool: the polygons, grown by ``_MASK_GROW_PX`` and to whole ``block`` px
    blocks of the image grid (a block touched is a block covered)."""
    mask = np.zeros((height, width), np.uint8)
    for poly in _fixed(polys):
        cv2.fillPoly(mask, [poly], 1, cv2.LINE_8, _SHIFT)
    if block <= 1:
        return mask.astype(bool)
    grown = cv2.dilate(mask, np.ones((2 * _MASK_GROW_PX + 1,) * 2, np.uint8))
    hb, wb = -(-height // block), -(-width // block)
    padded = np.zeros((hb * block, wb * block), np.uint8)
    padded[:height, :width] = grown
    blocks = padded.reshape(hb, block, wb, block).max(axis=(1, 3))
    return np.repeat(np.repeat(blocks, block, 0), block, 1)[:height, :width].astype(bool)


def _surround_colours(image: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(K, 3) the median colour of the four points ``_SURROUND_PX`` outside each quad."""
    h, w = image.shape[:2]
    pts = np.round(grow_quads(quads, _SURROUND_PX)).astype(int)
    x, y = np.clip(pts[..., 0], 0, w - 1), np.clip(pts[..., 1], 0, h - 1)
    return np.median(image[y, x], axis=1)


@dataclass(frozen=True, eq=False)
class _StaticMask:
    """A camera's virtual masks at one frame size, ready to apply fast: an (H, W) bool mask
    as row runs ``(y, x0, x1)`` (one ``memset`` each; a block-aligned mask is a few
    hundred)."""

    runs: tuple[tuple[int, int, int], ...]

    @classmethod
    def of(cls, mask: np.ndarray) -> _StaticMask:
        edges = np.diff(np.pad(mask.astype(np.int8), ((0, 0), (1, 1))), axis=1)
        ys, starts = np.nonzero(edges == 1)
        _, ends = np.nonzero(edges == -1)      # row-major: the same order as the starts
        return cls(tuple(zip(ys.tolist(), starts.tolist(), ends.tolist(), strict=True)))

    def apply(self, out: np.ndarray) -> None:
        for y, x0, x1 in self.runs:
            out[y, x0:x1] = 0


def _cover(out: np.ndarray, polygons: list[np.ndarray], quads: np.ndarray,
                colours: np.ndarray | None = None) -> None:
    """Cover every polygon black and every convex quad (K, 4, 2) black or with its colour
    (K, 3), each one whole.

    One ``cv2.fillPoly`` call over several polygons fills with the even-odd rule: where two
    overlap (a duplicate detection's plate, a plate inside a mask) the overlap stays open.
    So each is filled on its own: a C call per polygon (tens per frame).
    """
    for poly in _fixed(polygons):
        cv2.fillPoly(out, [poly], (0, 0, 0), cv2.LINE_8, _SHIFT)
    fills = np.zeros((len(quads), 3)) if colours is None else colours
    for quad, colour in zip(_fixed(quads), fills.tolist(), strict=True):
        cv2.fillConvexPoly(out, quad, colour, cv2.LINE_8, _SHIFT)


class Redactor:
    """Redacts the frames of every camera of a :class:`RedactionPlan`.

    Args:
        config: what to cover.  plan: the masks and polygons per camera (default none).
        class_sizes: per-class mean (l, w, h) ft (default the seed's), for the plates.
    """

    def __init__(self, config: RedactorConfig = RedactorConfig(),
                 plan: RedactionPlan | None = None,
                 class_sizes: Mapping[VehicleClass, tuple[float, float, float]] | None = None
                 ) -> None:
        self.config, self.class_sizes = config, class_sizes
        self.plan = plan if plan is not None else RedactionPlan()
        self._masks: dict[tuple[str, int, int], _StaticMask | None] = {}   # made once

    def _virtual_mask(self, camera_id: str, height: int, width: int) -> _StaticMask | None:
        """The camera's virtual masks at this frame size (None: none); made once."""
        key = (camera_id, height, width)
        if key not in self._masks:
            mine = self.plan.for_camera(camera_id)
            scale = mine.scale_to(width, height)
            self._masks[key] = (_StaticMask.of(_block_mask(
                [m * scale for m in mine.masks], height, width, self.config.mask_block_px))
                if mine.masks else None)
        return self._masks[key]

    def redact(self, camera_id: str, stamp_ns: int, image: np.ndarray,
               corners: np.ndarray | None = None, classes: np.ndarray | None = None
               ) -> tuple[np.ndarray, FrameRedaction]:
        """A redacted copy of ``image`` (H, W, 3) uint8 and what was covered.

        ``corners`` (M, 8, 2) px and ``classes`` (M,): the frame's 3D boxes, for the plates.
        """
        if image.ndim != 3 or image.dtype != np.uint8:
            raise RedactionError(f"camera {camera_id}: expected an (H, W, 3) uint8 frame, got "
                                 f"{image.shape} {image.dtype}")
        h, w = image.shape[:2]
        mine = self.plan.for_camera(camera_id)
        scale = mine.scale_to(w, h)
        active = mine.active(stamp_ns)
        blur = [p.points * scale for p in active if p.mode == "blur"]
        fill = [p.points * scale for p in active if p.mode == "fill"]
        plates = self._plates(camera_id, corners, classes)
        out = image.copy()
        if blur:
            self._blur(out, blur)
        colours = (_surround_colours(image, plates)
                   if self.config.plate_fill == "surround" and len(plates) else None)
        _cover(out, fill, plates, colours)
        virtual = self._virtual_mask(camera_id, h, w)
        if virtual is not None:
            virtual.apply(out)
        return out, FrameRedaction(len(plates), len(mine.masks), len(blur), len(fill))

    def mask(self, camera_id: str, stamp_ns: int, image: np.ndarray) -> np.ndarray:
        """``image`` with the camera's virtual masks filled black, and nothing else (at the
        source: a copy; ``stamp_ns`` unused, the signature of a source's frame hook)."""
        virtual = self._virtual_mask(camera_id, *image.shape[:2])
        if virtual is None:
            return image
        out = image.copy()
        virtual.apply(out)
        return out

    def _plates(self, camera_id: str, corners: np.ndarray | None,
                classes: np.ndarray | None) -> np.ndarray:
        if not self.config.plates or corners is None or len(corners) == 0:
            return np.zeros((0, 4, 2))
        if classes is None:
            raise RedactionError(f"camera {camera_id}: boxes without classes")
        try:
            return plate_regions(corners, classes, self.config.plate, self.class_sizes).quads
        except FieldError as exc:
            raise RedactionError(f"camera {camera_id}: boxes: {exc}") from None

    def _blur(self, out: np.ndarray, polys: list[np.ndarray]) -> None:
        """Box-blur ``out`` inside ``polys`` (in place on the redactor's own copy)."""
        h, w = out.shape[:2]
        pts = np.concatenate(polys)
        pad = self.config.blur_px
        x0, y0 = np.clip(np.floor(pts.min(axis=0)).astype(int) - pad, 0, [w, h])
        x1, y1 = np.clip(np.ceil(pts.max(axis=0)).astype(int) + pad + 1, 0, [w, h])
        if x1 <= x0 or y1 <= y0:
            return
        roi = out[y0:y1, x0:x1]
        mask = np.zeros(roi.shape[:2], np.uint8)
        for poly in _fixed([p - (x0, y0) for p in polys]):   # each whole: see _cover
            cv2.fillPoly(mask, [poly], 255, cv2.LINE_8, _SHIFT)
        k = self.config.blur_px
        blurred = cv2.blur(roi, (k, k))
        np.copyto(roi, blurred, where=mask[..., None] > 0)

    def redact_jpeg(self, camera_id: str, stamp_ns: int, jpeg: bytes | np.ndarray,
                    corners: np.ndarray | None = None, classes: np.ndarray | None = None
                    ) -> tuple[bytes, FrameRedaction]:
        """:meth:`redact` on JPEG bytes: one decode, one encode."""
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise RedactionError(f"camera {camera_id}: the image at stamp {stamp_ns} ns is "
                                 "not a readable JPEG")
        out, done = self.redact(camera_id, stamp_ns, image, corners, classes)
        ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY,
                                              self.config.jpeg_quality])
        if not ok:
            raise RedactionError(f"camera {camera_id}: JPEG encoding failed")
        return data.tobytes(), done
