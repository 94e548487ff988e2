"""Poles that lean about their feet, roadside structures and their shadows."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from i24_sim.drift import DriftModel
from i24_sim.geometry import builtin_site
from i24_sim.render import make_texture, render_frame
from i24_sim.roadside import make_roadside, shadow_quads, sun_direction
from i24_sim.scenario import DriftConfig, RenderConfig, RoadConfig, ScenarioError


@pytest.fixture(scope="module")
def site():
    return builtin_site(RoadConfig(poles=1, cameras_per_pole=3, length_ft=3000.0))


def test_sun_direction_known_answers() -> None:
    east = sun_direction(RenderConfig(sun_azimuth_deg=90.0, sun_elevation_deg=45.0), 0.0)
    assert east == pytest.approx([np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    # 15 deg/h of azimuth: after 6 h an eastern sun stands in the south
    south = sun_direction(RenderConfig(sun_azimuth_deg=90.0, sun_elevation_deg=30.0),
                          6 * 3600.0)
    assert south == pytest.approx([0.0, -np.cos(np.radians(30)), 0.5], abs=1e-12)


def test_a_pole_casts_its_height_over_tan_elevation_away_from_the_sun() -> None:
    pole = np.array([[[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 40.0], [0.0, 0, 40.0]]])
    sun = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5)])               # east, 45 deg up
    shadow = shadow_quads(pole, sun)[0]
    assert shadow[:2].tolist() == pole[0, :2].tolist()              # the foot stays
    assert np.allclose(shadow[2:], [[-39.0, 0, 0], [-40.0, 0, 0]])


def test_base_pivot_moves_the_camera_with_the_lean(site) -> None:
    cfg = DriftConfig(tilt_rad_per_hour=0.04, fluctuation_rad=0.0)
    turn = DriftModel(site, cfg, 0)
    lean = DriftModel(site, DriftConfig(tilt_rad_per_hour=0.04, fluctuation_rad=0.0,
                                        pivot="base"), 0)
    cam_id = site.camera_ids[0]
    rest = turn.camera(cam_id, 0.0)
    assert np.allclose(turn.camera(cam_id, 3600.0).centre, rest.centre)   # about its centre
    moved = lean.camera(cam_id, 3600.0)
    foot = np.array([*rest.centre[:2], 0.0])
    angle = np.linalg.norm(lean.sway[1].rotvec(3600.0))                   # 0.04 rad
    assert angle == pytest.approx(0.04)
    # the camera stays 110 ft from the foot and moves by at most 110 ft x the angle
    assert np.linalg.norm(moved.centre - foot) == pytest.approx(rest.centre[2])
    shift = np.linalg.norm(moved.centre - rest.centre)
    assert 0.0 < shift <= rest.centre[2] * angle + 1e-9
    assert np.allclose(moved.r, turn.camera(cam_id, 3600.0).r)           # same orientation
    with pytest.raises(ScenarioError, match="drift.pivot"):
        DriftConfig(pivot="top").validate()


def test_roadside_is_drawn_and_shadows_move_with_the_sun(site) -> None:
    cam = site.cameras[0]
    texture, roadside = make_texture(site, cam, 0), make_roadside(site, cam, 0)
    cfg = RenderConfig(noise_sigma=0.0, roadside=True)
    camera = cam.camera
    rng = np.random.default_rng(0)
    empty = np.zeros((0, 8, 2))
    bare = render_frame(texture, camera, empty, np.zeros(0, int), cfg, rng)
    noon = render_frame(texture, camera, empty, np.zeros(0, int), cfg, rng, roadside=roadside)
    later = render_frame(texture, camera, empty, np.zeros(0, int), cfg, rng, t=3600.0,
                         roadside=roadside)
    assert not np.array_equal(bare, noon)
    # wall panels in view show their own colours at their centres (save where a light
    # pole stands in front, or far panels shrink to a few pixels of seam and edge)
    panel = roadside.layers == 0
    pix, depth = camera.project(roadside.quads[panel].mean(axis=1))
    inside = (depth > 0) & (pix[:, 0] > 2) & (pix[:, 0] < 957) & (pix[:, 1] > 2) \
        & (pix[:, 1] < 537)
    assert inside.sum() >= 10
    u, v = np.round(pix[inside]).astype(int).T
    match = np.abs(noon[v, u].astype(float) - roadside.colours[panel][inside]).max(axis=1) < 3
    assert match.mean() > 0.7
    # shadows darken the ground and turn with the sun: 15 deg of azimuth in an hour
    gray = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY).astype(float) for f in (bare, noon, later)]
    shaded_now = (gray[1] < 0.7 * gray[0]).sum()
    assert shaded_now > 500
    assert ((gray[1] < 0.7 * gray[0]) != (gray[2] < 0.7 * gray[0])).sum() > 200
    with pytest.raises(ScenarioError, match="sun_elevation"):
        RenderConfig(sun_elevation_deg=2.0).validate()
