"""Readable licence plates on the simulated vehicles, and their truth, for testing redaction.

Each vehicle carries one plate text (six characters) and one plate position: its class's
(:data:`i24_redact.plates.PLATE_SPECS`) moved by up to ``PLATE_JITTER_FT`` across and up,
the same on its rear and front face and for its whole life.  A plate is drawn on each end
face the camera sees: a white rectangle with black characters, warped onto the face.  The
truth is every drawn plate's quad and the fraction of its pixels that no nearer vehicle
covers (:func:`plate_visibility`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_redact.legibility import quad_areas, quad_pixels
from i24_redact.plates import PlateConfig, PlateRegions, plate_regions

__all__ = ["PLATE_JITTER_FT", "PlateLog", "VehiclePlates", "draw_plates", "plate_truth",
           "plate_visibility", "vehicle_plates"]

PLATE_JITTER_FT = 0.25
_GLYPHS = np.array(list("ABCDEFGHJKLMNPRSTUVWXYZ0123456789"))
_TEXTURE = (96, 48)          # px of the plate texture the characters are drawn on
_EXACT = PlateConfig(margin_ft=0.0, margin_px=0.0, edge_on_px2=0.0)
_MIN_PLATE_PX2 = 2.0         # smaller plates are not drawn (below a pixel's worth)


@dataclass(frozen=True, eq=False)
class VehiclePlates:
    """Per vehicle of a frame: ``offsets_ft`` (M, 2) across / up, ``texts`` (M,) str."""

    offsets_ft: np.ndarray
    texts: np.ndarray

    def take(self, vids: np.ndarray, of: np.ndarray) -> VehiclePlates:
        """The plates of ``vids`` (M,), out of these, which are the plates of ``of``
        (sorted vehicle ids, one per row of this)."""
        at = np.searchsorted(of, vids)
        return VehiclePlates(self.offsets_ft[at], self.texts[at])


def vehicle_plates(vids: np.ndarray, seed: int) -> VehiclePlates:
    """The plates of vehicles ``vids`` (M,): the same for a vehicle in every frame."""
    offsets = np.empty((len(vids), 2))
    texts = np.empty(len(vids), dtype="<U6")
    for k, vid in enumerate(np.asarray(vids, np.int64)):
        rng = np.random.default_rng([seed, 29, int(vid)])
        offsets[k] = rng.uniform(-PLATE_JITTER_FT, PLATE_JITTER_FT, 2)
        texts[k] = "".join(rng.choice(_GLYPHS, 6))
    return VehiclePlates(offsets, texts)



class PlateLog:
    """The truth of every drawn plate, gathered frame by frame for ``truth.npz``:
    ``plate_camera`` / ``plate_frame`` / ``plate_vid`` / ``plate_face`` (K,),
    ``plate_quads`` (K, 4, 2) px (exact, no margin) and ``plate_visible`` (K,), the fraction
    of its pixels no nearer vehicle covers."""

    def __init__(self, vids: np.ndarray, seed: int) -> None:
        self.vids = np.unique(vids)
        self.plates = vehicle_plates(self.vids, seed)
        self._rows: list[tuple[np.ndarray, ...]] = []

    def frame_plates(self, vids: np.ndarray) -> VehiclePlates:
        return self.plates.take(vids, self.vids)

    def add(self, camera: int, frame: int, vids: np.ndarray, regions: PlateRegions,
            visible: np.ndarray) -> None:
        k = len(regions.box)
        self._rows.append((np.full(k, camera), np.full(k, frame), vids[regions.box],
                           regions.face, regions.quads, visible))

    def arrays(self) -> dict[str, np.ndarray]:
        names = ("plate_camera", "plate_frame", "plate_vid", "plate_face", "plate_quads",
                 "plate_visible")
        if not self._rows:
            return {n: np.zeros((0, 4, 2) if n == "plate_quads" else 0) for n in names}
        return {n: np.concatenate(cols) for n, cols in zip(names, zip(*self._rows,
                                                                       strict=True),
                                                            strict=True)}


def plate_truth(corners: np.ndarray, classes: np.ndarray, plates: VehiclePlates
                ) -> PlateRegions:
    """The exact quads of the plates on the visible end faces of boxes (M, 8, 2) px."""
    regions = plate_regions(corners, classes, _EXACT, offsets_ft=plates.offsets_ft)
    keep = quad_areas(regions.quads) >= _MIN_PLATE_PX2
    return PlateRegions(regions.quads[keep], regions.box[keep], regions.face[keep])


def _texture(text: str) -> np.ndarray:
    w, h = _TEXTURE
    tex = np.full((h, w, 3), 235, np.uint8)
    cv2.rectangle(tex, (1, 1), (w - 2, h - 2), (40, 40, 40), 2)
    cv2.putText(tex, text, (6, 34), cv2.FONT_HERSHEY_SIMPLEX, 0.75, (15, 15, 15), 2,
                cv2.LINE_AA)
    return tex


def draw_plates(frame: np.ndarray, quads: np.ndarray, texts: list[str]) -> None:
    """Warp each plate texture into ``frame`` (in place, the renderer's own frame)."""
    w, h = _TEXTURE
    # texture corners matching the quad order: bottom-left, bottom-right, top-right, top-left
    src = np.array([[0, h], [w, h], [w, 0], [0, 0]], np.float32)
    fh, fw = frame.shape[:2]
    for quad, text in zip(quads, texts, strict=True):
        x0, y0 = np.maximum(np.floor(quad.min(axis=0)).astype(int) - 1, 0)
        x1, y1 = np.minimum(np.ceil(quad.max(axis=0)).astype(int) + 2, [fw, fh])
        if x1 <= x0 or y1 <= y0:
            continue
        m = cv2.getPerspectiveTransform(src, (quad - (x0, y0)).astype(np.float32))
        size = (int(x1 - x0), int(y1 - y0))
        warped = cv2.warpPerspective(_texture(text), m, size, flags=cv2.INTER_AREA)
        alpha = cv2.warpPerspective(np.full((h, w), 255, np.uint8), m, size,
                                    flags=cv2.INTER_AREA)[..., None] / 255.0
        roi = frame[y0:y1, x0:x1]
        roi[...] = (roi * (1 - alpha) + warped * alpha).astype(np.uint8)


def plate_visibility(corners: np.ndarray, regions: PlateRegions, shape: tuple[int, int]
                     ) -> np.ndarray:
    """(K,) fraction of each plate's pixels that its own vehicle owns once every box
    (M, 8, 2) px, drawn far to near, has covered the ones behind it."""
    label = np.zeros(shape, np.int32)
    pts = np.round(corners * 4).astype(np.int32)
    for k, box in enumerate(pts):
        cv2.fillConvexPoly(label, cv2.convexHull(box), k + 1, cv2.LINE_8, 2)
    out = np.zeros(len(regions.box))
    for j, (quad, box) in enumerate(zip(regions.quads, regions.box, strict=True)):
        window = quad_pixels(quad, shape)
        if window is not None:
            out[j] = float(np.mean(label[window[0]][window[1]] == box + 1))
    return out
