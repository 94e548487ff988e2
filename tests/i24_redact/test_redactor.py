"""One frame redacted: masks black, polygons at their times, plates whole, input untouched."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from i24_msgs_py.classes import VehicleClass
from i24_redact.plates import PlateConfig
from i24_redact.polygons import CameraRedactions, RedactionPlan, TimedPolygon
from i24_redact.redactor import RedactionError, Redactor, RedactorConfig

from .test_plates import box_seen_from_behind

NS = 1_000_000_000
HOUSE = np.array([[200, 20], [300, 20], [300, 90], [200, 90]], float)
PERSON = np.array([[20, 100], [60, 100], [60, 180], [20, 180]], float)


def frame(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(60, 250, (240, 320, 3), dtype=np.uint8)


def redactor(**config: object) -> Redactor:
    plan = RedactionPlan({"P03C01": CameraRedactions(
        masks=(HOUSE,), polygons=(TimedPolygon(PERSON, 2.0, 3.0, "blur"),
                                  TimedPolygon(PERSON + [200, 0], 2.0, 3.0, "fill")))})
    return Redactor(RedactorConfig(**config), plan)  # type: ignore[arg-type]


def _inside(points: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """(H, W) bool: the pixels of the polygon (N, 2) px in an image of ``shape``."""
    mask = np.zeros(shape[:2], np.uint8)
    cv2.fillPoly(mask, [np.round(points).astype(np.int32)], 1)
    return mask.astype(bool)


def test_virtual_masks_are_black_always_and_the_input_is_untouched() -> None:
    image = frame()
    before = image.copy()
    out, done = redactor().redact("P03C01", 0, image)
    house = _inside(HOUSE, image.shape[:2])
    assert (out[house] == 0).all() and done.masks == 1
    blocks = np.zeros(image.shape[:2], bool)              # grown to the 16 px blocks it
    blocks[16:96, 192:304] = True                         # touches (2 px margin first)
    assert (out[blocks] == 0).all() and (out[~blocks] == image[~blocks]).all()
    exact, _ = redactor(mask_block_px=1).redact("P03C01", 0, image)
    assert (exact[house] == 0).all() and (exact[~house] == image[~house]).all()
    np.testing.assert_array_equal(image, before)           # the caller's array
    other, _ = redactor().redact("P01C01", 0, image)        # a camera without any
    np.testing.assert_array_equal(other, image)


@pytest.mark.parametrize(("t", "active"), [(1.999, False), (2.0, True), (3.0, True),
                                           (3.001, False)])
def test_polygons_apply_exactly_within_their_span(t: float, active: bool) -> None:
    image = frame()
    out, done = redactor().redact("P03C01", int(round(t * NS)), image)
    person, filled = _inside(PERSON, image.shape[:2]), _inside(PERSON + [200, 0],
                                                               image.shape[:2])
    assert (done.blurred, done.filled) == ((1, 1) if active else (0, 0))
    assert (out[filled] == 0).all() == active
    changed = (out[person] != image[person]).any(axis=-1).mean()
    assert (changed > 0.9) == active                          # blurred: almost all change
    if active:
        blurred = cv2.blur(image, (41, 41))
        np.testing.assert_array_equal(out[person], blurred[person])   # inside: the blur
    house = np.zeros(image.shape[:2], bool)
    house[16:96, 192:304] = True
    rest = ~(person | filled | house)
    np.testing.assert_array_equal(out[rest], image[rest])             # outside: untouched


def test_overlapping_plates_are_both_covered_whole() -> None:
    """A duplicate detection's plate overlaps the first: one even-odd fill of both would
    leave the overlap open (a regression of the first version)."""
    image = np.full((240, 320, 3), 200, np.uint8)
    box = box_seen_from_behind()
    boxes = np.concatenate([box, box + [3.0, 1.0]])
    out, done = redactor().redact("P01C01", 0, image, boxes, np.zeros(2, np.uint8))
    assert done.plates == 2
    exact = Redactor(RedactorConfig(plate=PlateConfig(margin_ft=0.0, margin_px=0.0)))
    for b in boxes:
        _, one = exact.redact("P01C01", 0, image, b[None], np.zeros(1, np.uint8))
        assert one.plates == 1
    from i24_redact.plates import plate_regions

    for quad in plate_regions(boxes, np.zeros(2)).quads:
        assert (out[_inside(quad, image.shape[:2])] == 0).all()


def test_no_plates_when_switched_off_and_jpeg_in_and_out() -> None:
    image = frame()
    box, cls = box_seen_from_behind(), np.array([VehicleClass.SEDAN])
    off, done = redactor(plates=False).redact("P01C01", 0, image, box, cls)
    assert done.plates == 0 and (off == image).all()
    ok, jpeg = cv2.imencode(".jpg", image)
    data, done = redactor().redact_jpeg("P03C01", 0, jpeg.tobytes(), box, cls)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == image.shape and done.plates == 1 and done.masks == 1
    assert decoded[_inside(HOUSE, image.shape[:2])].max() == 0    # whole blocks: exactly 0
    with pytest.raises(RedactionError, match=r"camera P03C01: the image at stamp 7 ns is not "
                                             r"a readable JPEG"):
        redactor().redact_jpeg("P03C01", 7, b"not a jpeg")
    with pytest.raises(RedactionError, match="camera P03C01: expected an"):
        redactor().redact("P03C01", 0, image[..., 0])


def test_polygons_in_other_pixels_are_scaled_to_the_frame() -> None:
    plan = RedactionPlan({"P03C01": CameraRedactions(masks=(HOUSE * 2,),
                                                     image_size=(640, 480))})
    image = frame()
    out, _ = Redactor(plan=plan).redact("P03C01", 0, image)
    assert (out[_inside(HOUSE, image.shape[:2])] == 0).all()


def test_surround_fill_covers_a_plate_with_the_paint_around_it() -> None:
    from i24_redact.legibility import edge_energy
    from i24_redact.plates import plate_regions

    image = np.full((240, 320, 3), (30, 60, 170), np.uint8)        # a red vehicle face
    box, cls = box_seen_from_behind(), np.array([VehicleClass.SEDAN])
    quad = plate_regions(box, cls, PlateConfig(margin_ft=0.0, margin_px=0.0)).quads
    plate = _inside(quad[0], image.shape[:2])
    image[plate] = 235
    image[plate & (np.arange(320)[None, :] % 3 == 0)] = 10          # characters: strokes
    assert edge_energy(image, quad)[0] > 40
    out, _ = redactor(plate_fill="surround").redact("P01C01", 0, image, box, cls)
    assert (out[plate] == (30, 60, 170)).all() and edge_energy(out, quad)[0] == 0
    black, _ = redactor().redact("P01C01", 0, image, box, cls)
    assert (black[plate] == 0).all()
