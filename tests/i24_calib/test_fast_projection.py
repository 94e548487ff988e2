"""The bulk projection path (image boxes -> roadway boxes) against the exact one.

The bulk path (``Calibration.image_to_roadway``: ``boxes.image_to_roadway_boxes``, the feet
by ``MedianCurve.closest_frames``) must give what the exact primitives give, composed the
way the conversion is defined (App. 1.2-1.4): footprint through H, height by the algebraic
start and two Gauss-Newton steps, feet by ``MedianCurve.closest`` (the certified search),
length as the arc length between the feet, width along ``MedianCurve.frame``'s normal.
"""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.boxes import BOTTOM, TOP, RoadwayBoxSet
from i24_calib.calibration import Calibration
from i24_calib.curve import MedianCurve
from i24_calib.homography import apply_homography, in_front
from i24_calib.validity import Invalid

from ..geometry_fixtures import circle_curve
from .curve_fixtures import around, perturbed

#: The bulk path agrees with the exact one to this (ft), box by box.
AGREE_FT = 1e-6
SIDES = 12           # camera-sides of the real calibration, drawn with the boxes' seed
BOXES = 2500         # per side
GN_STEPS = 2


def _reference_height(p: np.ndarray, footprint: np.ndarray, tops: np.ndarray) -> np.ndarray:
    """App. 1.2 step v, written out: algebraic least squares, then Gauss-Newton steps."""
    x, y = footprint[..., 0], footprint[..., 1]
    ground = [p[r, 0] * x + p[r, 1] * y + p[r, 3] for r in range(3)]
    up = p[:, 2]
    ox, oy = tops[..., 0], tops[..., 1]
    ex, ey = ground[0] - ox * ground[2], ground[1] - oy * ground[2]
    fx, fy = up[0] - ox * up[2], up[1] - oy * up[2]
    h = -(ex * fx + ey * fy).sum(axis=1) / (fx * fx + fy * fy).sum(axis=1)
    for _ in range(GN_STEPS):
        w = ground[2] + h[:, None] * up[2]
        px, py = (ground[0] + h[:, None] * up[0]) / w, (ground[1] + h[:, None] * up[1]) / w
        jx, jy = (up[0] - px * up[2]) / w, (up[1] - py * up[2]) / w
        h = h - ((px - ox) * jx + (py - oy) * jy).sum(axis=1) / (jx * jx + jy * jy).sum(axis=1)
    return h


def _reference(cal: Calibration, camera: str, direction: int, corners: np.ndarray,
               classes: np.ndarray) -> RoadwayBoxSet:
    """The exact conversion from the exact primitives (the definitions, unoptimized)."""
    side, system = cal.side(camera, direction), cal.roadway
    curve = system.curve
    finite = np.isfinite(corners).all(axis=(1, 2))
    c = np.where(finite[:, None, None], corners, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fp, _ = apply_homography(side.h, c[:, BOTTOM])
        height = _reference_height(side.p, fp, c[:, TOP])
    from_class = np.isfinite(height) & ~(height > 0)
    height = np.where(from_class, cal.class_heights(classes), height)
    x, y = fp[..., 0], fp[..., 1]
    area = 0.5 * np.abs((x[:, 0] - x[:, 3]) * (y[:, 1] - y[:, 2])
                        - (x[:, 1] - x[:, 2]) * (y[:, 0] - y[:, 3]))
    reason = np.zeros(len(c), np.uint8)
    reason[~(area > 1.0) | ~np.isfinite(height)] = Invalid.DEGENERATE
    front = in_front(side.p, np.concatenate([fp, np.zeros((len(c), 4, 1))], axis=-1))
    reason[~front.all(axis=1)] = Invalid.ABOVE_HORIZON
    reason[~finite] = Invalid.NONFINITE
    bad = reason != 0
    fp = np.where(bad[:, None, None], np.nan, fp)
    n = len(c)
    back, ahead = 0.5 * (fp[:, 2] + fp[:, 3]), 0.5 * (fp[:, 0] + fp[:, 1])
    rp = system.state_to_roadway(np.concatenate([back, ahead]))
    xb, xf, yb, yf = rp.x[:n], rp.x[n:], rp.y[:n], rp.y[n:]
    dirs = system.direction_of(0.5 * (yb + yf))
    x_out = np.where((xf - xb) * dirs >= 0, xb, xf)
    arc = curve.arc_length_at(np.concatenate([xb, xf]))
    length = np.abs(arc[n:] - arc[:n])
    _, _, normal = curve.frame(np.concatenate([xb, xf]))
    lmr = np.concatenate([fp[:, 3] - fp[:, 2], fp[:, 1] - fp[:, 0]])
    sep = np.abs((lmr * normal).sum(axis=1))
    width = 0.5 * (sep[:n] + sep[n:])
    r = np.maximum(rp.reason[:n], rp.reason[n:])
    r = np.where((r == 0) & curve.ill_conditioned_between(xb, xf), Invalid.ILL_CONDITIONED, r)
    r = np.where(reason != 0, reason, r)
    degenerate = (r == 0) & ~((length > 0) & (width > 0) & (height > 0))
    r = np.where(degenerate, Invalid.DEGENERATE, r).astype(np.uint8)
    ok = r == 0
    return RoadwayBoxSet(*(np.where(ok, a, np.nan) for a in (x_out, 0.5 * (yb + yf), length,
                                                             width, height)),
                         direction=dirs, reason=r, height_from_class=from_class & ok)


def _boxes(cal: Calibration, name: str, rng: np.random.Generator
           ) -> tuple[np.ndarray, np.ndarray]:
    """Seeded image boxes of a side: in and beyond its view, noisy, some junk, some NaN,
    some flat (class height), some in the sky."""
    side = cal.sides[name]
    x0, x1, _, _ = side.extent
    d = side.direction
    truth = (rng.uniform(x0 - 300, x1 + 300, BOXES), d * rng.uniform(0, 180, BOXES),
             rng.uniform(10, 70, BOXES), rng.uniform(5, 9, BOXES), rng.uniform(4, 14, BOXES),
             np.full(BOXES, d, np.int8))
    corners, _ = cal.roadway_to_image(side.camera_id, d, *truth)
    corners = corners + rng.normal(0, 1.0, corners.shape)
    junk = rng.random(BOXES) < 0.1
    corners[junk] = rng.uniform(0, 1920, (junk.sum(), 8, 2)) * [1, 0.5625]
    corners[::97] = np.nan
    corners[5::101, 4:] = corners[5::101, :4]
    corners[7::53, :, 1] -= 900
    return corners, rng.integers(0, 6, BOXES)


@pytest.mark.data
def test_bulk_projection_equals_the_exact_one(real_calibration: Calibration) -> None:
    rng = np.random.default_rng(15)
    names = sorted(n for n, s in real_calibration.sides.items()
                   if s.valid and s.extent is not None)
    reasons = np.zeros(16, np.int64)
    for name in (names[k] for k in rng.choice(len(names), SIDES, replace=False)):
        side = real_calibration.sides[name]
        corners, classes = _boxes(real_calibration, name, rng)
        fast = real_calibration.image_to_roadway(side.camera_id, side.direction, corners, classes)
        ref = _reference(real_calibration, side.camera_id, side.direction, corners, classes)
        np.testing.assert_array_equal(fast.reason, ref.reason, err_msg=name)
        np.testing.assert_array_equal(fast.direction, ref.direction, err_msg=name)
        np.testing.assert_array_equal(fast.height_from_class, ref.height_from_class)
        for field in ("x", "y", "length", "width", "height"):
            a, b = getattr(fast, field), getattr(ref, field)
            np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=f"{name} {field}")
            assert np.nanmax(np.abs(a - b)) <= AGREE_FT, (name, field)
        reasons += np.bincount(fast.reason, minlength=16)
    # the seeded boxes reach the reasons the bulk path must keep
    for code in (Invalid.OK, Invalid.NONFINITE, Invalid.DEGENERATE, Invalid.TOO_FAR,
                 Invalid.ABOVE_HORIZON):
        assert reasons[code] > 0, code.name


def _check_feet(curve: MedianCurve, points: np.ndarray) -> np.ndarray:
    """closest_frames against closest, frame and arc_length_at; returns the reasons."""
    exact = curve.closest(points)
    feet = curve.closest_frames(points)
    fast = feet.closest
    np.testing.assert_array_equal(fast.u, exact.u)             # the same Newton iterates
    np.testing.assert_array_equal(fast.reason, exact.reason)
    np.testing.assert_array_equal(fast.global_search, exact.global_search)
    assert np.nanmax(np.abs(fast.cross - exact.cross)) <= AGREE_FT
    ok = exact.reason == Invalid.OK
    assert np.allclose(fast.radius[ok], exact.radius[ok], rtol=1e-6)
    _, _, normal = curve.frame(exact.u)
    assert np.nanmax(np.abs(feet.normal - normal)) <= 1e-9
    assert np.nanmax(np.abs(feet.arc - curve.arc_length_at(exact.u))) <= AGREE_FT
    np.testing.assert_array_equal(np.isnan(feet.arc), np.isnan(exact.u))
    return exact.reason


@pytest.mark.data
def test_closest_frames_on_the_real_median(real_calibration: Calibration) -> None:
    curve = real_calibration.roadway.curve
    points = np.concatenate([around(curve, 1.0, 21_500.0, 80.0, 20_000, seed=3),
                             around(curve, 25_800.0, 26_900.0, 120.0, 5_000, seed=4),
                             around(curve, -500.0, curve.u_max + 500, 260.0, 5_000, seed=5)])
    points[::211] = np.nan
    reason = _check_feet(curve, points)
    assert {Invalid.OK, Invalid.NONFINITE, Invalid.TOO_FAR} <= set(reason.tolist())


def test_closest_frames_on_an_ill_conditioned_curve() -> None:
    curve = perturbed(circle_curve(), 2000.0, 60.0)
    points = around(curve, 1700.0, 2300.0, 100.0, 8_000, seed=2)
    reason = _check_feet(curve, points)
    assert (reason == Invalid.ILL_CONDITIONED).any() and (reason == Invalid.OK).any()


def test_closest_frames_takes_columns_and_keeps_them() -> None:
    curve = circle_curve()
    points = around(curve, 10.0, 3990.0, 80.0, 1_000, seed=6)
    x, y = points[:, 0].copy(), points[:, 1].copy()
    x[3] = np.nan
    before = (x.copy(), y.copy())
    a, b = curve.closest_frames((x, y)), curve.closest_frames(np.column_stack([x, y]))
    np.testing.assert_array_equal(a.closest.u, b.closest.u)
    np.testing.assert_array_equal(x, before[0])                  # the caller's arrays
    np.testing.assert_array_equal(y, before[1])
    assert np.isnan(a.normal[3]).all() and np.isnan(a.arc[3])
    assert a.closest.reason[3] == Invalid.NONFINITE
