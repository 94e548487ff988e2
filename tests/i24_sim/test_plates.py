"""Simulated licence plates: one per vehicle for life, drawn on the seen face, their truth."""

from __future__ import annotations

import numpy as np

from i24_msgs_py.classes import VehicleClass
from i24_redact.legibility import LEGIBLE_EDGE_ENERGY, edge_energy
from i24_sim.plates import (
    PLATE_JITTER_FT,
    draw_plates,
    plate_truth,
    plate_visibility,
    vehicle_plates,
)
from i24_sim.views import _visible_fraction


def _box(x0: float, size: float = 120.0) -> np.ndarray:
    """(8, 2): seen from behind, the rear face a size x size square at (x0, 300)."""
    s = size
    return np.array([[x0 + 0.8 * s, 300 - 0.1 * s], [x0 + 0.2 * s, 300 - 0.1 * s],
                     [x0 + s, 300], [x0, 300], [x0 + 0.8 * s, 300 - 0.9 * s],
                     [x0 + 0.2 * s, 300 - 0.9 * s], [x0 + s, 300 - s], [x0, 300 - s]])


def test_a_vehicle_keeps_its_plate_and_plates_differ() -> None:
    a = vehicle_plates(np.array([7, 8, 9]), seed=3)
    b = vehicle_plates(np.array([9, 7]), seed=3)
    assert b.texts.tolist() == [a.texts[2], a.texts[0]]
    np.testing.assert_array_equal(b.offsets_ft, a.offsets_ft[[2, 0]])
    assert len(set(a.texts)) == 3 and (np.abs(a.offsets_ft) <= PLATE_JITTER_FT).all()


def test_drawn_plates_are_legible_and_their_visibility_is_measured() -> None:
    corners = np.stack([_box(100), _box(130)])     # the second, nearer, covers the first's
    classes = np.array([VehicleClass.SEDAN, VehicleClass.SEDAN])
    plates = vehicle_plates(np.array([1, 2]), seed=0)
    truth = plate_truth(corners, classes, plates)
    assert truth.box.tolist() == [0, 1] and truth.face.tolist() == [0, 0]
    frame = np.full((480, 640, 3), 120, np.uint8)
    draw_plates(frame, truth.quads[1:], [plates.texts[1]])
    assert edge_energy(frame, truth.quads[1:])[0] > LEGIBLE_EDGE_ENERGY
    visible = plate_visibility(corners, truth, (480, 640))
    assert visible[1] == 1.0 and visible[0] < 0.5   # the first plate sits behind the second


def test_a_box_cut_by_the_image_border_is_not_hidden_by_it() -> None:
    corners = np.stack([_box(-60)])                  # half of it left of the image
    inside = np.array([False])
    got = _visible_fraction(corners, 640, 480, inside)
    assert got[0] > 0.95


def test_a_house_camera_that_is_not_in_the_scenario_is_named() -> None:
    import pytest

    from i24_sim.generate import generate
    from i24_sim.scenario import ScenarioError, load_scenario

    scenario = load_scenario(duration_s=1.0, road={"poles": 1, "cameras_per_pole": 1,
                                                   "length_ft": 3000.0},
                             render={"house_camera": "P07C03"})
    with pytest.raises(ScenarioError, match="render.house_camera: no camera 'P07C03'"):
        generate(scenario, 0, "/nonexistent/never_written", progress=False)
