"""Facts of the real I-24 calibration (../shared/data/i24)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_calib.calibration import Calibration
from i24_calib.curve import MedianCurve
from i24_calib.homography import apply_homography, in_front, project_to_image
from i24_calib.refit import rebuild_p, refit_calibration
from i24_calib.spline_fit import fit_median

pytestmark = pytest.mark.data
STORED_MEAN_FT = 0.4590
TRUSTED_X_FT = 21_500.0


def _mile_markers(i24_data: Path) -> np.ndarray:
    return np.loadtxt(i24_data / "i24_motion_aux" / "mile_marker_layer.csv", delimiter=",",
                      skiprows=1)


def test_every_side_loads(real_calibration: Calibration) -> None:
    assert len(real_calibration.sides) == 490
    assert len(real_calibration.camera_ids) == 245
    total = sum(len(s.image_pts) for s in real_calibration.sides.values())
    assert total == 47_988


def test_mile_marker_60(real_calibration: Calibration, i24_data: Path) -> None:
    mm = _mile_markers(i24_data)
    rp = real_calibration.roadway.state_to_roadway(mm[:, 3:5])
    x60 = rp.x[np.isclose(mm[:, 0], 60.0)][0]
    assert abs(x60 - 6983.5) <= 1.0
    assert x60 + 309_816.5 == pytest.approx(60 * 5280, abs=1.0)


def test_all_mile_markers_near_the_median(real_calibration: Calibration,
                                          i24_data: Path) -> None:
    mm = _mile_markers(i24_data)
    cp = real_calibration.roadway.curve.closest(mm[:, 3:5])
    assert len(mm) == 26 and (cp.reason == 0).all()
    assert np.abs(cp.cross).max() <= 8.0


def test_up_projects_upward_for_every_stored_p(real_calibration: Calibration) -> None:
    for side in real_calibration.sides.values():
        ground = np.column_stack([side.state_pts, np.zeros(len(side.state_pts))])
        raised = ground + [0.0, 0.0, 10.0]
        rows = project_to_image(side.p, raised)[:, 1] - project_to_image(side.p, ground)[:, 1]
        assert (rows < 0).all(), side.name
        assert in_front(side.p, ground).all(), side.name


def test_p_rebuilt_from_vanishing_point_and_scale(real_calibration: Calibration) -> None:
    worst = 0.0
    for side in real_calibration.sides.values():
        ground = side.state_pts[:: max(1, len(side.state_pts) // 8)]
        p = rebuild_p(side.p[:, [0, 1, 3]], side.p, ground, np.linspace(3, 15, len(ground)))
        rel = np.abs(p[:, 2] - side.p[:, 2]).max() / np.abs(side.p[:, 2]).max()
        worst = max(worst, rel)
    assert worst <= 1e-6


def test_refit_is_at_least_as_good_as_stored(real_calibration: Calibration) -> None:
    _, fits = refit_calibration(real_calibration)
    assert len(fits) == 490
    ours = np.mean([f.mean_ft for f in fits])
    stored = np.mean([f.stored_mean_ft for f in fits])
    assert stored == pytest.approx(STORED_MEAN_FT, abs=5e-5)
    assert ours <= stored


@pytest.fixture(scope="module")
def refit(real_calibration: Calibration) -> Calibration:
    return refit_calibration(real_calibration)[0]


@settings(max_examples=300, deadline=None)
@given(x=st.floats(0.0, TRUSTED_X_FT), off=st.floats(-80.0, 80.0))
def test_state_roadway_state_round_trip_on_the_real_spline(real_calibration: Calibration,
                                                          x: float, off: float) -> None:
    curve = real_calibration.roadway.curve
    pos, _, normal = curve.frame(np.array([x]))
    state = pos + off * normal
    rp = real_calibration.roadway.state_to_roadway(state)
    if x < 1.0:  # the foot point can fall before the first sample
        return
    assert rp.reason[0] == 0
    back, _ = real_calibration.roadway.roadway_to_state(rp.x, rp.y)
    assert np.linalg.norm(back - state) <= 0.01


def test_round_trip_over_the_whole_spline_including_the_kink(
        real_calibration: Calibration) -> None:
    curve = real_calibration.roadway.curve
    rng = np.random.default_rng(0)
    x = rng.uniform(1.0, curve.u_max - 1.0, 200_000)
    off = rng.uniform(-80.0, 80.0, x.size)
    pos, _, normal = curve.frame(x)
    state = pos + off[:, None] * normal
    rp = real_calibration.roadway.state_to_roadway(state)
    back, _ = real_calibration.roadway.roadway_to_state(rp.x, rp.y)
    ok = rp.reason == 0
    assert ok.mean() > 0.999  # only points beyond the kink's curvature radius are flagged
    assert np.linalg.norm(back - state, axis=1)[ok].max() <= 0.01
    assert (np.abs(off[~ok]) >= curve.radius_of_curvature(x[~ok]) - 1.0).all()


@settings(max_examples=200, deadline=None)
@given(index=st.integers(0, 489), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0))
def test_image_state_image_round_trip(refit: Calibration, index: int, a: float,
                                      b: float) -> None:
    side = refit.sides[sorted(refit.sides)[index]]
    pts = side.image_pts  # a blend of two ground points stays on the ground (below horizon)
    i, j = int(a * (len(pts) - 1)), int(b * (len(pts) - 1))
    px = (0.3 + 0.4 * a) * pts[i:i + 1] + (0.7 - 0.4 * a) * pts[j:j + 1]
    state, _ = apply_homography(side.h, px)
    ground = np.column_stack([state, [0.0]])
    back = project_to_image(side.p, ground)
    assert in_front(side.p, ground)[0] and np.linalg.norm(back - px) <= 0.01


def test_yellow_lines_at_12_ft_after_correction(real_calibration: Calibration,
                                                i24_data: Path) -> None:
    for name, sign in (("EB", 1), ("WB", -1)):
        pts = np.loadtxt(i24_data / "aerial_yellow_line_points" / f"ae_cache_{name}.csv",
                         delimiter=",", skiprows=1, usecols=(0, 1))
        rp = real_calibration.roadway.state_to_roadway(pts)
        ok = rp.reason == 0
        assert ok.mean() > 0.95
        assert np.median(rp.y[ok]) * sign == pytest.approx(12.0, abs=0.25)


def test_median_fitted_from_yellow_lines_matches_stored(real_calibration: Calibration,
                                                        i24_data: Path) -> None:
    folder = i24_data / "aerial_yellow_line_points"
    eb, wb = (np.loadtxt(folder / f"ae_cache_{d}.csv", delimiter=",", skiprows=1,
                         usecols=(0, 1)) for d in ("EB", "WB"))
    stored: MedianCurve = real_calibration.roadway.curve
    fit = fit_median(eb, wb, reference=stored.points[0])
    curve = fit.system.curve
    assert curve.ds == pytest.approx(0.1)
    pts = curve.position(np.arange(curve.u_min, curve.u_max, 1.0))
    cp = stored.closest(pts)
    both = (cp.u > 3_700) & (cp.u < 13_100) & (cp.reason == 0)
    dist = np.abs(cp.cross[both])
    assert both.sum() > 9_000
    assert dist.mean() <= 1.0 and dist.max() <= 2.5
    assert fit.system.eb_side == real_calibration.roadway.eb_side
    assert np.all((fit.system.yellow.gamma_eb > 5) & (fit.system.yellow.gamma_eb < 15))


def test_geodesy_matches_the_mile_marker_layer(i24_data: Path) -> None:
    from i24_calib.geodesy import lonlat_to_state, state_to_lonlat

    mm = _mile_markers(i24_data)
    lonlat = state_to_lonlat(mm[:, 3:5])
    assert np.abs(lonlat - mm[:, 1:3]).max() < 1e-5  # degrees, ~1 ft
    assert np.abs(lonlat_to_state(lonlat) - mm[:, 3:5]).max() < 1e-6
