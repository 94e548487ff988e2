"""TimeSpaceRaster: points binned by (x, time) per direction, known answers and a histogram
reference; buffered binning equals binning at once; the PNG it saves."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from i24_msgs_py import time_space
from i24_msgs_py.time_space import TimeSpaceRaster

T0 = 1_700_000_000_000_000_000
NS = 1_000_000_000


def _ns(seconds) -> np.ndarray:
    return T0 + np.round(np.asarray(seconds, float) * NS).astype(np.int64)


def _raster(**kw) -> TimeSpaceRaster:
    return TimeSpaceRaster(**{"t0_ns": T0, "duration_s": 10.0, "x_range": (100.0, 200.0),
                              "dt_s": 2.0, "dx_ft": 20.0, **kw})


def test_shape_and_empty() -> None:
    r = _raster()
    assert set(r.counts) == {1, -1} and set(r.sums) == {1, -1}
    assert r.counts[1].shape == r.counts[-1].shape == (5, 5)
    assert r.counts[1].dtype == np.int64 and r.total == 0
    assert _raster(duration_s=9.0, x_range=(0.0, 105.0)).counts[1].shape == (6, 5)


def test_known_bins_per_direction() -> None:
    r = _raster()
    t = [0.0, 1.99, 2.0, 9.99, 4.5, 4.5, 0.5]
    x = [100.0, 119.9, 120.0, 199.99, 150.0, 150.0, 100.0]
    d = [1, 1, 1, -1, -1, -1, -1]
    v = [10.0, 20.0, 30.0, 40.0, 5.0, 7.0, 1.0]
    r.add(_ns(t), x, d, v)
    eb = np.zeros((5, 5), np.int64)
    eb[0, 0], eb[1, 1] = 2, 1
    wb = np.zeros((5, 5), np.int64)
    wb[4, 4], wb[2, 2], wb[0, 0] = 1, 2, 1
    np.testing.assert_array_equal(r.counts[1], eb)
    np.testing.assert_array_equal(r.counts[-1], wb)
    assert r.sums[1][0, 0] == 30.0 and r.sums[1][1, 1] == 30.0
    assert r.sums[-1][4, 4] == 40.0 and r.sums[-1][2, 2] == 12.0 and r.sums[-1][0, 0] == 1.0
    assert r.sums[1].sum() == 60.0 and r.sums[-1].sum() == 53.0
    assert r.total == 7


def test_out_of_range_points_are_dropped() -> None:
    r = _raster()
    t = [10.0, 12.0, 5.0, 5.0, -2.5, -30.0, 5.0, 5.0]
    x = [150.0, 150.0, 200.0, 99.99, 150.0, 150.0, 150.0, 1e9]
    d = [1, -1, 1, -1, 1, -1, 0, 1]          # direction 0 belongs to neither side
    r.add(_ns(t), x, d, np.ones(8))
    assert r.total == 0
    assert r.sums[1].sum() == 0.0 and r.sums[-1].sum() == 0.0


def test_a_point_just_before_t0_is_dropped() -> None:
    r = _raster()
    r.add(_ns([-1.0]), [150.0], [1])
    assert r.total == 0


def test_without_values_sums_stay_zero() -> None:
    r = _raster()
    r.add(_ns([1.0, 3.0]), [110.0, 130.0], [1, -1])
    assert r.total == 2 and r.sums[1].sum() == 0.0 and r.sums[-1].sum() == 0.0


def _random_points(n: int, seed: int):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 13.0, n)               # some after the span
    x = rng.uniform(80.0, 220.0, n)             # some off either end
    d = rng.choice([-1, 1], n)
    v = rng.uniform(0.0, 100.0, n)
    return t, x, d, v


def test_equals_a_histogram_reference() -> None:
    t, x, d, v = _random_points(5000, seed=1)
    r = _raster()
    r.add(_ns(t), x, d, v)
    x_edges, t_edges = np.arange(100.0, 200.1, 20.0), np.arange(0.0, 10.1, 2.0)
    for sign in (1, -1):
        sel = d == sign
        counts, _, _ = np.histogram2d(x[sel], t[sel], [x_edges, t_edges])
        sums, _, _ = np.histogram2d(x[sel], t[sel], [x_edges, t_edges], weights=v[sel])
        np.testing.assert_array_equal(r.counts[sign], counts.astype(np.int64))
        np.testing.assert_allclose(r.sums[sign], sums, rtol=1e-12)
    inside = (t < 10.0) & (x >= 100.0) & (x < 200.0)
    assert r.total == int(inside.sum())


def test_buffered_flush_equals_direct(monkeypatch: pytest.MonkeyPatch) -> None:
    t, x, d, v = _random_points(3000, seed=2)
    direct = _raster()
    direct.add(_ns(t), x, d, v)
    monkeypatch.setattr(time_space, "_BUFFER_POINTS", 250)
    chunked = _raster()
    for lo in range(0, 3000, 97):
        chunked.add(_ns(t[lo:lo + 97]), x[lo:lo + 97], d[lo:lo + 97], v[lo:lo + 97])
        assert chunked._buffered < 250 + 97
    for sign in (1, -1):
        np.testing.assert_array_equal(chunked.counts[sign], direct.counts[sign])
        np.testing.assert_allclose(chunked.sums[sign], direct.sums[sign], rtol=1e-12)
    assert chunked.total == direct.total
    chunked.add(_ns([1.0]), [101.0], [1], [3.0])       # more after reading: still counted
    assert chunked.counts[1][0, 0] == direct.counts[1][0, 0] + 1


@pytest.mark.parametrize("kw", [{"duration_s": 0.0}, {"dt_s": 0.0}, {"dx_ft": -1.0},
                                {"x_range": (5.0, 5.0)}])
def test_bad_arguments(kw: dict) -> None:
    with pytest.raises(ValueError, match="TimeSpaceRaster"):
        _raster(**kw)


def test_save_png_shows_counts_and_mean_values(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.axes

    shown: list[np.ndarray] = []
    original = matplotlib.axes.Axes.imshow

    def record(self, image, *args, **kwargs):
        shown.append(np.array(image, float))
        return original(self, image, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "imshow", record)
    r = _raster()
    r.add(_ns([1.0, 1.5, 5.0, 5.0]), [110.0, 115.0, 150.0, 190.0], [1, 1, -1, -1],
          [20.0, 40.0, -60.0, 30.0])
    out = r.save_png(tmp_path / "ts.png", "test", colour="value")
    assert out == tmp_path / "ts.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cv2.imread(str(out)).shape == (770, 1760, 3)        # 16 x 7 in at 110 dpi
    wb, eb = shown                                             # WB left, EB right
    assert np.isnan(eb).sum() == 24 and eb[0, 0] == 30.0      # the mean of 20 and 40
    assert np.isnan(wb).sum() == 23 and wb[2, 2] == 60.0 and wb[4, 2] == 30.0   # |mean|
    shown.clear()
    r.save_png(tmp_path / "count.png", "test")
    wb, eb = shown
    assert eb[0, 0] == 2.0 and wb[2, 2] == 1.0 and np.isnan(eb).sum() == 24
    assert (tmp_path / "count.png").read_bytes()[:4] == b"\x89PNG"
