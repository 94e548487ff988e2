"""Plate regions from 3D boxes: known answers on an upright face, culling, the face map."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
from i24_msgs_py.errors import FieldError
from i24_redact.plates import PlateConfig, facing_camera, plate_regions, square_to_quad

EXACT = PlateConfig(margin_ft=0.0, margin_px=0.0, edge_on_px2=0.0)


def box_seen_from_behind() -> np.ndarray:
    """(1, 8, 2): the rear face a 60 x 60 px upright square at x 100..160, y 140..200; the
    front face smaller behind it.  Order fbr fbl bbr bbl ftr ftl btr btl."""
    return np.array([[[150, 190], [110, 190], [160, 200], [100, 200],
                      [150, 150], [110, 150], [160, 140], [100, 140]]], np.float64)


def test_plate_on_an_upright_rear_face_is_at_the_class_position() -> None:
    got = plate_regions(box_seen_from_behind(), np.array([VehicleClass.SEDAN]), EXACT)
    _, w, h = MEAN_SIZE_FT[VehicleClass.SEDAN]
    u0, u1 = 0.5 - 0.5 / w, 0.5 + 0.5 / w            # a 1 ft plate centred across
    v0, v1 = 1.75 / h, 2.25 / h                       # 0.5 ft tall, centred 2 ft up
    want = [[100 + 60 * u0, 200 - 60 * v0], [100 + 60 * u1, 200 - 60 * v0],
            [100 + 60 * u1, 200 - 60 * v1], [100 + 60 * u0, 200 - 60 * v1]]
    assert got.box.tolist() == [0] and got.face.tolist() == [0]       # the rear only
    np.testing.assert_allclose(got.quads[0], want, atol=1e-9)


def test_margins_grow_the_plate_in_feet_then_pixels() -> None:
    cls = np.array([VehicleClass.SEDAN])
    exact = plate_regions(box_seen_from_behind(), cls, EXACT).quads[0]
    feet = plate_regions(box_seen_from_behind(), cls,
                         PlateConfig(margin_ft=0.5, margin_px=0.0)).quads[0]
    _, w, h = MEAN_SIZE_FT[VehicleClass.SEDAN]
    assert feet[1, 0] - feet[0, 0] == pytest.approx(60 * 2.0 / w)     # 1 ft + 2 x 0.5 ft
    assert feet[1, 1] - feet[2, 1] == pytest.approx(60 * 1.5 / h)
    px = plate_regions(box_seen_from_behind(), cls,
                       PlateConfig(margin_ft=0.0, margin_px=3.0)).quads[0]
    np.testing.assert_allclose(np.abs(px - exact.mean(axis=0)) - np.abs(exact - exact.mean(0)),
                               3.0, atol=1e-9)         # every edge 3 px out (a rectangle)


def test_grow_quads_moves_every_edge_by_the_margin() -> None:
    from i24_redact.plates import grow_quads

    quad = np.array([[[0, 0], [40, 5], [35, 20], [-3, 12]]], float)   # a skewed convex quad
    grown = grow_quads(quad, 2.0)[0]
    for i in range(4):
        a, b = quad[0, i], quad[0, (i + 1) % 4]
        n = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        n = n if np.dot((a + b) / 2 - quad[0].mean(0), n) > 0 else -n
        assert np.dot(grown[i] - a, n) == pytest.approx(2.0)           # both ends of edge i
        assert np.dot(grown[(i + 1) % 4] - b, n) == pytest.approx(2.0)


def test_a_box_seen_from_the_front_gets_its_front_plate() -> None:
    mirrored = box_seen_from_behind()[:, [2, 3, 0, 1, 6, 7, 4, 5]].copy()
    mirrored[..., 0] = 260 - mirrored[..., 0]          # swap roles: the front is now near
    got = plate_regions(mirrored, np.array([VehicleClass.VAN]), EXACT)
    assert got.face.tolist() == [1]


def test_faces_turned_away_are_not_plates() -> None:
    faces = np.array([[[0, 10], [10, 10], [10, 0], [0, 0]],      # counter-clockwise: seen
                      [[0, 0], [10, 0], [10, 10], [0, 10]]], float)  # clockwise: turned away
    assert facing_camera(faces).tolist() == [True, False]
    assert facing_camera(faces, edge_on_px2=200.0).tolist() == [True, True]


def test_square_to_quad_is_opencvs_perspective_transform() -> None:
    rng = np.random.default_rng(3)
    quads = np.array([[[0, 50], [60, 55], [70, 0], [5, -5]]], float) + rng.normal(0, 3, (5, 4, 2))
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    got = square_to_quad(quads)
    for k, quad in enumerate(quads):
        want = cv2.getPerspectiveTransform(square, quad.astype(np.float32))
        np.testing.assert_allclose(got[k] / got[k, 2, 2], want, rtol=1e-4, atol=1e-3)


def test_offsets_move_the_plate_along_the_face() -> None:
    cls = np.array([VehicleClass.SEDAN])
    base = plate_regions(box_seen_from_behind(), cls, EXACT).quads[0]
    moved = plate_regions(box_seen_from_behind(), cls, EXACT,
                          offsets_ft=np.array([[0.25, -0.25]])).quads[0]
    _, w, h = MEAN_SIZE_FT[VehicleClass.SEDAN]
    np.testing.assert_allclose(moved - base, [[60 * 0.25 / w, 60 * 0.25 / h]] * 4, atol=1e-9)


def test_bad_boxes_are_named() -> None:
    with pytest.raises(FieldError, match=r"corners: expected \(M, 8, 2\)"):
        plate_regions(np.zeros((2, 4, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="class ids must be 0..7"):
        plate_regions(box_seen_from_behind(), np.array([9]))
