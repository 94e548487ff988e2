"""The corridor-scale simulator (``detections.occlusion: boxes``): block projection against the
per-frame projection, the rectangle occlusion model's known answers, drift poses against
Rodrigues, GPS and SUMO blocks, the new scenario keys, and a tiny corridor run on the real
calibration (deterministic, complete, consistent with its own truth)."""

from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import numpy as np
import pytest

from i24_calib.boxes import roadway_to_state_corners
from i24_calib.calibration import Calibration
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import decode_tracks, image_boxes_columns
from i24_msgs_py.errors import BagError
from i24_msgs_py.topics import GPS_TOPIC, HOMOGRAPHY_TOPIC, TRUTH_TOPIC
from i24_sim.block_detections import simulate_block_detections
from i24_sim.block_views import BlockView, _visible_share, project_block
from i24_sim.corridor import _BlockTask, _near_group, _run_task
from i24_sim.drift import DriftModel, rotation_matrices
from i24_sim.generate import GenerationResult, generate
from i24_sim.geometry import builtin_site
from i24_sim.gps import GpsLogger
from i24_sim.scenario import (
    DetectionConfig,
    DriftConfig,
    GpsConfig,
    RoadConfig,
    Scenario,
    ScenarioError,
    TrafficConfig,
    load_scenario,
)
from i24_sim.site_setup import site_for
from i24_sim.traffic import (
    TrafficPart,
    Trajectories,
    _write_routes,
    sumo_step,
    traffic_blocks,
    upsample,
)
from i24_sim.views import project_view

NS = 1_000_000_000
WHOLE_IMAGE = [[0, 0], [960, 0], [960, 540], [0, 540]]


# --- the rectangle occlusion model -------------------------------------------------------

def _share(frame, rects, width=100, height=100) -> np.ndarray:
    r = np.asarray(rects, float)
    return _visible_share(np.asarray(frame), r[:, :2], r[:, 2:], width, height)


def test_visible_share_known_answers() -> None:
    # far first within a frame: a box is hidden only by the boxes after it
    np.testing.assert_array_equal(_share([0, 0], [[10, 10, 20, 20], [0, 0, 30, 30]]), [0, 1])
    np.testing.assert_array_equal(_share([0, 0], [[0, 0, 30, 30], [10, 10, 20, 20]]),
                                  [1 - 100 / 900, 1])
    np.testing.assert_array_equal(_share([0, 0], [[0, 0, 20, 10], [10, 0, 30, 10]]), [0.5, 1])
    np.testing.assert_array_equal(_share([0, 1], [[0, 0, 20, 10], [0, 0, 20, 10]]), [1, 1])
    np.testing.assert_array_equal(_share([0, 0], [[0, 0, 20, 10], [50, 50, 60, 60]]), [1, 1])


def test_visible_share_independent_covers_and_groups() -> None:
    # two disjoint quarter covers: 0.75 * 0.75 (the independence model, not 0.5)
    got = _share([0, 0, 0], [[0, 0, 40, 10], [0, 0, 10, 10], [30, 0, 40, 10]])
    np.testing.assert_allclose(got, [0.5625, 1, 1], rtol=1e-15)
    # frames of different sizes in one call
    got = _share([0, 0, 0, 2, 2, 5], [[0, 0, 10, 10], [0, 0, 5, 10], [0, 0, 10, 5],
                                      [0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 1, 1]])
    np.testing.assert_allclose(got, [0.25, 0.5, 1, 0, 1, 1], rtol=1e-15)
    assert _share([], np.zeros((0, 4))).shape == (0,)


def test_visible_share_clips_to_the_image() -> None:
    # the far box is half outside the image: only its 10 x 10 inside part counts
    got = _share([0, 0], [[-10, 0, 10, 10], [0, 0, 5, 10]], width=100, height=100)
    np.testing.assert_allclose(got, [0.5, 1], rtol=1e-15)
    got = _share([0, 0], [[90, 90, 120, 120], [95, 90, 200, 200]], width=100, height=100)
    np.testing.assert_allclose(got, [0.5, 1], rtol=1e-15)


def test_visible_share_ignores_other_frames_and_zero_areas() -> None:
    # frame 0: a zero-area far box (nothing of it can be covered), a far box wholly under
    # the near one, the near one; frame 1: one lone box (the padding slots hide nothing)
    got = _share([0, 0, 0, 1], [[10, 10, 10, 10], [10, 10, 20, 20], [0, 0, 50, 50],
                                [0, 0, 50, 50]])
    np.testing.assert_array_equal(got, [1.0, 0.0, 1.0, 1.0])


def test_a_group_is_sent_only_its_rows(site) -> None:
    """The rows the main process sends a worker (:func:`_near_group`) give the detections
    of the whole block, byte for byte."""
    rng = np.random.default_rng(5)
    n_frames, per_frame = 5, 60
    n = n_frames * per_frame
    x0, x1 = site.x_range
    d = rng.choice(np.array([1, -1], np.int8), n)
    traj = Trajectories(np.repeat(np.arange(n_frames), per_frame), np.arange(n),
                        rng.uniform(x0 - 500, x1 + 500, n),
                        d * (18.0 + 12.0 * rng.integers(0, 4, n)), rng.uniform(0, 90, n), d,
                        rng.uniform(12, 60, n), rng.uniform(5.5, 8.5, n),
                        rng.uniform(4, 13, n), rng.integers(0, 7, n).astype(np.uint8))
    group = ((0, site.cameras[0]), (1, site.cameras[1]))
    stamps = np.arange(n_frames, dtype=np.int64) * NS // 10
    drift = DriftModel(site, DriftConfig(), 1)

    def run(rows: Trajectories) -> list:
        return _run_task(_BlockTask(0, 0, stamps, stamps / NS, rows, group, site.roadway,
                                    drift, DetectionConfig(), {}, True, 1))

    near = _near_group(traj, group)
    assert 0 < len(near) < len(traj)
    for a, b in zip(run(traj), run(near), strict=True):
        assert (a.boxes, a.truth, a.detections) == (b.boxes, b.truth, b.detections)
        assert a.detections > 0


# --- block projection against the per-frame projection -----------------------------------

@pytest.fixture(scope="module")
def site():
    return builtin_site(RoadConfig(poles=2, cameras_per_pole=2))


def _vehicles(site, cam, n: int, rng: np.random.Generator):
    dirs = np.array(sorted(cam.extent))
    d = rng.choice(dirs, n)
    x0 = min(e[0] for e in cam.extent.values()) - 150
    x1 = max(e[1] for e in cam.extent.values()) + 150
    x = rng.uniform(x0, x1, n)
    y = d * (18.0 + 12.0 * rng.integers(0, 4, n))
    length, width, height = rng.uniform(12, 60, n), rng.uniform(5.5, 8.5, n), \
        rng.uniform(4, 13, n)
    corners, _ = roadway_to_state_corners(x, y, length, width, height, d, site.roadway)
    return corners, x, d


def test_project_block_one_frame_equals_project_view(site) -> None:
    rng = np.random.default_rng(0)
    cam = site.cameras[0]
    corners, x, d = _vehicles(site, cam, 80, rng)
    view = project_view(cam.camera, corners, d, x, cam.extent)
    block = project_block(cam.camera.k, cam.camera.r[None], cam.camera.t[None],
                          (cam.camera.width, cam.camera.height), corners,
                          np.zeros(len(x), np.int64), x, d, cam.extent)
    assert len(view.rows) >= 10 and block.n_frames == 1
    np.testing.assert_array_equal(block.rows, view.rows)
    np.testing.assert_array_equal(block.frame, np.zeros(len(view.rows)))
    np.testing.assert_allclose(block.corners, view.corners, atol=1e-6, rtol=0)
    np.testing.assert_allclose(block.range_ft, view.range_ft, rtol=1e-12)
    assert ((block.visible >= 0) & (block.visible <= 1)).all()
    assert (block.visible < 1).any()        # 80 vehicles by 1 camera: some are hidden


@pytest.mark.parametrize("pivot", ["camera", "base"])
def test_project_block_frames_equal_project_view_with_drift(site, pivot: str) -> None:
    cfg = DriftConfig(tilt_rad_per_hour=0.5, fluctuation_rad=0.02, fluctuation_period_s=4.0,
                      pivot=pivot)
    drift = DriftModel(site, cfg, seed=5)
    cam = site.cameras[3]
    times = np.array([0.0, 1.3, 2.6, 7.1])
    rng = np.random.default_rng(1)
    per_frame = [_vehicles(site, cam, 50, rng) for _ in times]
    corners = np.concatenate([p[0] for p in per_frame])
    x = np.concatenate([p[1] for p in per_frame])
    d = np.concatenate([p[2] for p in per_frame])
    frame = np.repeat(np.arange(len(times)), 50)
    rot, trans = drift.poses(cam.camera_id, times)
    block = project_block(cam.camera.k, rot, trans, (960, 540), corners, frame, x, d,
                          cam.extent)
    assert block.n_frames == 4 and (np.diff(block.frame) >= 0).all()
    for f, t in enumerate(times):
        sel = slice(50 * f, 50 * f + 50)
        view = project_view(drift.camera(cam.camera_id, t), corners[sel], d[sel], x[sel],
                            cam.extent)
        here = block.frame == f
        assert here.sum() == len(view.rows) > 0
        np.testing.assert_array_equal(block.rows[here] - 50 * f, view.rows)
        np.testing.assert_allclose(block.corners[here], view.corners, atol=1e-6, rtol=0)
        np.testing.assert_allclose(block.range_ft[here], view.range_ft, rtol=1e-9)


def test_block_view_checks_its_columns() -> None:
    z = np.zeros(2)
    with pytest.raises(ValueError, match="BlockView.rows"):
        BlockView(np.zeros(2, int), np.zeros(3, int), np.zeros((2, 8, 2)), z, z, 1)
    with pytest.raises(ValueError, match="not sorted"):
        BlockView(np.array([1, 0]), np.zeros(2, int), np.zeros((2, 8, 2)), z, z, 2)


# --- drift ------------------------------------------------------------------------------

def test_rotation_matrices_equal_rodrigues() -> None:
    rng = np.random.default_rng(2)
    vecs = np.concatenate([rng.normal(0, 0.01, (20, 3)), rng.normal(0, 1.5, (20, 3)),
                           np.zeros((1, 3)), [[1e-14, 0, 0], [np.pi, 0, 0], [0, 0, -3.0]]])
    got = rotation_matrices(vecs)
    want = np.stack([cv2.Rodrigues(v)[0] for v in vecs])
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(got @ got.transpose(0, 2, 1), np.broadcast_to(np.eye(3), got.shape),
                               atol=1e-12)


@pytest.mark.parametrize("pivot", ["camera", "base"])
def test_poses_equal_camera_at_each_time(site, pivot: str) -> None:
    drift = DriftModel(site, DriftConfig(tilt_rad_per_hour=0.3, fluctuation_rad=0.01,
                                         pivot=pivot), seed=9)
    times = np.array([0.0, 0.1, 5.0, 123.4, 3600.0])
    for cam in site.cameras:
        rot, trans = drift.poses(cam.camera_id, times)
        assert rot.shape == (5, 3, 3) and trans.shape == (5, 3)
        for f, t in enumerate(times):
            want = drift.camera(cam.camera_id, t)
            np.testing.assert_allclose(rot[f], want.r, atol=1e-12)
            np.testing.assert_allclose(trans[f], want.t, atol=1e-6)
        sway = drift.sway[cam.pole]
        np.testing.assert_allclose(sway.rotvecs(times), np.stack([sway.rotvec(t) for t in times]),
                                   atol=1e-15)
    np.testing.assert_allclose(rot[0], site.cameras[-1].camera.r, atol=1e-15)   # at rest at 0


def test_base_pivot_moves_the_camera_centre(site) -> None:
    cfg = DriftConfig(tilt_rad_per_hour=0.3, fluctuation_rad=0.01)
    cam = site.cameras[0]
    about_camera = DriftModel(site, cfg, 9).camera(cam.camera_id, 600.0)
    about_base = DriftModel(site, dataclasses.replace(cfg, pivot="base"), 9).camera(
        cam.camera_id, 600.0)
    np.testing.assert_allclose(about_camera.centre, cam.camera.centre, atol=1e-9)
    np.testing.assert_allclose(about_camera.r, about_base.r, atol=1e-15)
    moved = np.linalg.norm(about_base.centre - cam.camera.centre)
    rotvec = DriftModel(site, cfg, 9).sway[cam.pole].rotvec(600.0)
    angle = np.linalg.norm(rotvec)
    # the centre turns about the pole's foot: a chord of the arm perpendicular to the axis
    arm = cam.camera.centre[2] * np.sqrt(1.0 - (rotvec[2] / angle) ** 2)
    assert moved == pytest.approx(2.0 * arm * np.sin(angle / 2), rel=1e-9)
    assert moved > 0.1


# --- block detections ---------------------------------------------------------------------

def _view(n_frames: int = 4) -> tuple[BlockView, np.ndarray]:
    rng = np.random.default_rng(3)
    frame = np.sort(rng.integers(0, n_frames - 1, 30))     # the last frame empty
    base = rng.uniform([50, 250], [900, 500], (30, 1, 2))
    corners = base + rng.uniform(-30, 30, (30, 8, 2))
    visible = rng.uniform(0, 1, 30)
    visible[:5] = 1.0
    return (BlockView(frame, np.arange(30), corners, rng.uniform(20, 700, 30), visible,
                      n_frames), rng.integers(0, 8, 30))


PERFECT = DetectionConfig(corner_noise_px=0.0, miss_rate=0.0, far_miss_rate=0.0,
                          occluded_miss_rate=0.0, false_positives_per_frame=0.0,
                          duplicate_rate=0.0, class_confusion=0.0, min_visible_fraction=0.0)


def test_perfect_detector_returns_the_truth() -> None:
    view, classes = _view()
    dets = simulate_block_detections(view, classes, PERFECT, np.random.default_rng(0),
                                     (960, 540))
    assert len(dets) == 30 and dets.n_frames == 4
    np.testing.assert_array_equal(dets.frame, view.frame)
    np.testing.assert_array_equal(dets.corners, view.corners.astype(np.float32))
    np.testing.assert_array_equal(dets.classes, classes.astype(np.uint8))
    assert dets.corners.dtype == np.float32 and dets.confidences.dtype == np.float32
    assert ((dets.confidences >= 0.05) & (dets.confidences <= 1.0)).all()
    bounds = dets.frame_bounds()
    assert bounds[0] == 0 and bounds[-1] == 30 and bounds[-2] == 30      # last frame empty
    np.testing.assert_array_equal(np.diff(bounds), np.bincount(view.frame, minlength=4))


def test_min_visible_duplicates_and_determinism() -> None:
    view, classes = _view()
    half = dataclasses.replace(PERFECT, min_visible_fraction=0.5)
    dets = simulate_block_detections(view, classes, half, np.random.default_rng(0), (960, 540))
    np.testing.assert_array_equal(dets.corners, view.corners[view.visible >= 0.5]
                                  .astype(np.float32))
    dup = dataclasses.replace(PERFECT, duplicate_rate=1.0)
    twice = simulate_block_detections(view, classes, dup, np.random.default_rng(0), (960, 540))
    assert len(twice) == 60 and (np.bincount(twice.frame, minlength=4) ==
                                 2 * np.bincount(view.frame, minlength=4)).all()
    noisy = DetectionConfig()
    a = simulate_block_detections(view, classes, noisy, np.random.default_rng([1, 2]), (960, 540))
    b = simulate_block_detections(view, classes, noisy, np.random.default_rng([1, 2]), (960, 540))
    c = simulate_block_detections(view, classes, noisy, np.random.default_rng([1, 3]), (960, 540))
    for name in ("frame", "corners", "classes", "confidences"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert len(a) != len(c) or not np.array_equal(a.corners, c.corners)


def test_false_positives_copy_a_real_box_shape() -> None:
    view, classes = _view()
    fp = dataclasses.replace(PERFECT, false_positives_per_frame=4.0)
    dets = simulate_block_detections(view, classes, fp, np.random.default_rng(4), (960, 540))
    real = {tuple(np.round(c, 3).ravel()) for c in view.corners.astype(np.float32)}
    extra = [i for i, c in enumerate(dets.corners) if tuple(np.round(c, 3).ravel()) not in real]
    assert len(dets) == 30 + len(extra) and len(extra) > 0
    assert 3 not in set(dets.frame[extra].tolist())            # no boxes: no false positives
    for i in extra:
        f = dets.frame[i]
        shapes = view.corners[view.frame == f] - view.corners[view.frame == f].mean(
            axis=1, keepdims=True)
        mine = dets.corners[i] - dets.corners[i].mean(axis=0)
        assert np.abs(shapes - mine).max(axis=(1, 2)).min() < 1e-3
        assert dets.corners[i].mean(axis=0)[1] >= 0.4 * 540 - 1e-3
        assert 0.05 <= dets.confidences[i] <= 0.4


# --- GPS ----------------------------------------------------------------------------------

def _traj(n_vehicles: int = 12, n_frames: int = 120) -> Trajectories:
    frame = np.repeat(np.arange(n_frames), n_vehicles)
    vid = np.tile(np.arange(n_vehicles) * 2 + 1, n_frames)
    n = len(frame)
    return Trajectories(frame, vid, 100.0 + 7.0 * frame + vid, np.full(n, -30.0) + 0.01 * frame,
                        np.full(n, 70.0), np.full(n, -1, np.int8), np.full(n, 15.0),
                        np.full(n, 6.0), np.full(n, 5.0), np.zeros(n, np.uint8))


def test_gps_logger_is_independent_of_the_blocks() -> None:
    traj = _traj()
    cfg = GpsConfig(instrumented_fraction=0.5, dropout_rate_per_s=0.5, dropout_s=1.0,
                    bias_ft=2.0)
    whole = GpsLogger(cfg, 10.0, seed=7)
    rows = np.flatnonzero(whole.carries(traj.vid))
    x_all, y_all = whole.positions(traj, rows)
    split = GpsLogger(cfg, 10.0, seed=7)
    xs, ys = [], []
    for lo, hi in ((0, 33), (33, 34), (34, 120)):
        block = traj.take((traj.frame >= lo) & (traj.frame < hi))
        r = np.flatnonzero(split.carries(block.vid))
        x, y = split.positions(block, r)
        xs.append(x)
        ys.append(y)
    np.testing.assert_array_equal(np.concatenate(xs), x_all)
    np.testing.assert_array_equal(np.concatenate(ys), y_all)
    np.testing.assert_array_equal(split.instrumented, whole.instrumented)
    assert 0 < len(whole.instrumented) < 12
    assert (np.diff(whole.instrumented) > 0).all()
    vid = traj.vid[rows]
    held = sum(int((np.diff(x_all[vid == v]) == 0).sum()) for v in whole.instrumented)
    assert held > 0                            # some dropouts happened


def test_gps_logger_known_bias_and_fractions() -> None:
    traj = _traj()
    cfg = GpsConfig(instrumented_fraction=1.0, dropout_rate_per_s=0.0, bias_ft=1.5)
    gps = GpsLogger(cfg, 10.0, seed=3)
    assert gps.carries(traj.vid).all()
    np.testing.assert_array_equal(gps.instrumented, np.arange(12) * 2 + 1)
    rows = np.arange(len(traj))
    x, y = gps.positions(traj, rows)
    for v in (1, 7, 23):
        bias = np.random.default_rng([3, 13, v]).normal(0.0, 1.5, 2)
        sel = traj.vid == v
        np.testing.assert_allclose(x[sel] - traj.x[sel], bias[0], atol=1e-9)
        np.testing.assert_allclose(y[sel] - traj.y[sel], bias[1], atol=1e-9)
    none = GpsLogger(GpsConfig(instrumented_fraction=0.0), 10.0, seed=3)
    assert not none.carries(traj.vid).any() and len(none.instrumented) == 0


def test_gps_dropouts_hold_the_last_fix() -> None:
    traj = _traj(n_vehicles=1, n_frames=35)
    cfg = GpsConfig(instrumented_fraction=1.0, dropout_rate_per_s=10.0, dropout_s=1.0,
                    bias_ft=0.0)                           # a dropout starts at every free fix
    gps = GpsLogger(cfg, 10.0, seed=0)
    x, _ = gps.positions(traj, np.arange(35))
    np.testing.assert_array_equal(x, traj.x[(np.arange(35) // 10) * 10])   # 10 frames each


# --- traffic ------------------------------------------------------------------------------

def _samples(rows: list[tuple[int, int, float, float, float]]) -> Trajectories:
    frame, vid, x, y, speed = (np.array(c) for c in zip(*rows, strict=True))
    n = len(frame)
    return Trajectories(frame.astype(np.int64), vid.astype(np.int64), x.astype(float),
                        y.astype(float), speed.astype(float), np.ones(n, np.int8),
                        np.full(n, 15.0) + vid, np.full(n, 6.0), np.full(n, 5.0),
                        np.full(n, 2, np.uint8))


def test_upsample_known_answer() -> None:
    traj = _samples([(0, 7, 0.0, 1.0, 10.0), (5, 7, 50.0, 6.0, 20.0),
                     (5, 8, 3.0, 3.0, 3.0),                      # seen once: kept alone
                     (0, 9, 0.0, 0.0, 0.0), (10, 9, 9.0, 9.0, 9.0)])   # 10 frames apart
    up = upsample(traj, 5)
    assert len(up) == 5 + 4
    seven = up.vid == 7
    np.testing.assert_array_equal(up.frame[seven], np.arange(6))
    np.testing.assert_allclose(up.x[seven], [0, 10, 20, 30, 40, 50], rtol=1e-15)
    np.testing.assert_allclose(up.y[seven], [1, 2, 3, 4, 5, 6], rtol=1e-15)
    np.testing.assert_allclose(up.speed[seven], [10, 12, 14, 16, 18, 20], rtol=1e-15)
    assert (up.length[seven] == 22.0).all() and (up.cls[seven] == 2).all()
    np.testing.assert_array_equal(up.frame[up.vid == 9], [0, 10])
    np.testing.assert_array_equal(up.frame[up.vid == 8], [5])
    order = np.lexsort((up.vid, up.frame))
    np.testing.assert_array_equal(order, np.arange(len(up)))      # by frame, then vehicle
    assert up.x.dtype == np.float64 and up.frame.dtype == np.int64


@pytest.mark.parametrize(("fps", "step", "want"), [
    (10.0, 0.0, (0.1, 1)), (10.0, 0.5, (0.5, 5)), (10.0, 1.0, (1.0, 10)), (30.0, 0.1, (0.1, 3)),
    (15.0, 0.2, (0.2, 3)),
])
def test_sumo_step(fps: float, step: float, want: tuple[float, int]) -> None:
    got = sumo_step(Scenario(fps=fps, traffic=TrafficConfig(sumo_step_s=step)))
    assert got[1] == want[1] and got[0] == pytest.approx(want[0], rel=1e-12)


@pytest.mark.parametrize(("fps", "step"), [(10.0, 0.25), (10.0, 0.05), (30.0, 0.05),
                                           (1.0, 0.5)])
def test_sumo_step_must_be_whole_frames(fps: float, step: float) -> None:
    with pytest.raises(ScenarioError, match="traffic.sumo_step_s"):
        sumo_step(Scenario(fps=fps, traffic=TrafficConfig(sumo_step_s=step)))


def test_traffic_blocks_checks_the_block_length(site) -> None:
    scenario = Scenario(traffic=TrafficConfig(sumo_step_s=0.5))
    with pytest.raises(ScenarioError, match="block_frames"):
        next(traffic_blocks(scenario, site, 0, 0, progress=False))
    with pytest.raises(ScenarioError, match="output.block_s: 7 frames"):
        next(traffic_blocks(scenario, site, 0, 7, progress=False))


def test_duration_need_not_be_whole_sumo_steps() -> None:
    from i24_sim.traffic import simulate_traffic

    scenario = load_scenario(duration_s=0.3, road={"poles": 1, "cameras_per_pole": 1},
                             traffic={"warmup_s": 1.0, "sumo_step_s": 0.2})
    traj, _ = simulate_traffic(scenario, builtin_site(scenario.road), 0, progress=False)
    assert set(traj.frame.tolist()) <= {0, 1, 2}


def test_traffic_part() -> None:
    assert TrafficPart().directions == ("eb", "wb")
    seed_rng = TrafficPart().sizes_rng(5).random(3)
    np.testing.assert_array_equal(seed_rng, np.random.default_rng(5).random(3))
    np.testing.assert_array_equal(TrafficPart(("wb",), 2, 1).sizes_rng(5).random(3),
                                  np.random.default_rng([5, 1]).random(3))
    for bad in (dict(directions=("nb",)), dict(directions=()), dict(vid_stride=0),
                dict(vid_stride=2, vid_offset=2), dict(vid_offset=-1)):
        with pytest.raises(ScenarioError, match="TrafficPart"):
            TrafficPart(**bad)


def test_demand_segments() -> None:
    assert TrafficConfig(demand_veh_h=4000.0).demand_segments() == [(-np.inf, 4000.0)]
    cfg = TrafficConfig(demand_veh_h=4000.0, demand_profile={"600": 2.0, "-30": 1.0,
                                                             "5": 0.5})
    assert cfg.demand_segments() == [(-np.inf, 4000.0), (5.0, 2000.0), (600.0, 8000.0)]


def test_routes_follow_the_demand_profile(tmp_path: Path) -> None:
    scenario = load_scenario(duration_s=10.0, traffic={
        "warmup_s": 30.0, "demand_veh_h": 4000.0, "class_mix": {"sedan": 3.0, "semi": 1.0},
        "demand_profile": {"-30": 1.0, "5": 0.5, "8": 0.0}})
    path, types = _write_routes(tmp_path, scenario, ("wb",))
    assert types == {"sedan": 0, "semi": 4}
    flows = {f.get("id"): f.attrib for f in ET.parse(path).getroot().iter("flow")}
    assert sorted(flows) == ["wb_sedan_0", "wb_sedan_1", "wb_semi_0", "wb_semi_1"]
    assert (flows["wb_sedan_0"]["begin"], flows["wb_sedan_0"]["end"]) == ("0.0", "35.0")
    assert (flows["wb_semi_1"]["begin"], flows["wb_semi_1"]["end"]) == ("35.0", "38.0")
    assert float(flows["wb_sedan_0"]["vehsPerHour"]) == 3000.0
    assert float(flows["wb_semi_0"]["vehsPerHour"]) == 1000.0
    assert float(flows["wb_sedan_1"]["vehsPerHour"]) == 1500.0
    assert {f["route"] for f in flows.values()} == {"wb"}


# --- scenario keys ------------------------------------------------------------------------

def test_new_scenario_keys_from_yaml(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("traffic:\n  demand_profile: {-300: 0.7, 0: 0.8, 600: 1.1}\n"
                    "  action_step_s: 0.5\n  sumo_step_s: 0.5\n"
                    "render: {enabled: false}\ndetections: {occlusion: boxes}\n"
                    "output: {block_s: 5, workers: 2, split_mb: 64, image_truth: false}\n"
                    "road: {x_max_ft: 6000}\n"
                    "artifacts: {undefined_sides: [P01-P07_EB, P09C01_WB]}\n")
    s = load_scenario(path)
    assert s.traffic.demand_profile == {"-300": 0.7, "0": 0.8, "600": 1.1}
    segments = s.traffic.demand_segments()
    assert [t for t, _ in segments] == [-np.inf, 0.0, 600.0]
    assert [v for _, v in segments] == pytest.approx([3850.0, 4400.0, 6050.0], rel=1e-12)
    assert (s.traffic.action_step_s, s.traffic.sumo_step_s) == (0.5, 0.5)
    assert s.detections.occlusion == "boxes" and s.road.x_max_ft == 6000.0
    assert (s.output.block_s, s.output.workers, s.output.split_mb, s.output.image_truth) == \
        (5.0, 2, 64.0, False)
    a = s.artifacts
    assert [a.side_undefined(n) for n in ("P01C01_EB", "P07C06_EB", "P04C03_EB")] == [True] * 3
    assert [a.side_undefined(n) for n in ("P08C01_EB", "P01C01_WB", "P00C01_EB")] == [False] * 3
    assert a.side_undefined("P09C01_WB") and not a.side_undefined("P09C02_WB")
    assert Scenario().detections.occlusion == "raster" and Scenario().output.split_mb == 0.0


@pytest.mark.parametrize(("overrides", "message"), [
    ({"detections": {"occlusion": "boxes"}}, "detections.occlusion: boxes makes detections only"),
    ({"detections": {"occlusion": "exact"}, "render": {"enabled": False}},
     "detections.occlusion: must be one of raster, boxes"),
    ({"traffic": {"demand_profile": {"soon": 1.0}}}, "traffic.demand_profile.soon"),
    ({"traffic": {"demand_profile": {"0": -1.0}}}, r"traffic.demand_profile.0: must be >= 0"),
    ({"traffic": {"demand_profile": {"0": "high"}}}, "traffic.demand_profile: expected"),
    ({"traffic": {"sumo_step_s": -0.5}}, "traffic.sumo_step_s"),
    ({"traffic": {"action_step_s": -1.0}}, "traffic.action_step_s"),
    ({"output": {"block_s": 0.0}}, "output.block_s"),
    ({"output": {"workers": -1}}, "output.workers"),
    ({"output": {"split_mb": -1.0}}, "output.split_mb"),
    ({"output": {"shards": 3}}, "output.shards: unknown key"),
    ({"road": {"x_max_ft": -1.0}}, "road.x_max_ft"),
    ({"artifacts": {"undefined_sides": ["P01-P07"]}}, "artifacts.undefined_sides"),
])
def test_bad_new_keys_name_the_key(overrides: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        load_scenario(**overrides)


# --- a tiny corridor on the real calibration -------------------------------------------------

def _tiny(i24_data: Path, **extra) -> Scenario:
    return load_scenario(
        name="tiny", duration_s=10.0, render={"enabled": False},
        road={"source": "calibration", "calibration": str(i24_data / "calibration_P01_P40"),
              "cameras": ["P10-P11"], "x_max_ft": 6000.0},
        traffic={"warmup_s": 30.0, "sumo_step_s": 0.5, "action_step_s": 0.5,
                 "demand_profile": {"-30": 1.0, "5": 0.5}},
        detections={"occlusion": "boxes"},
        artifacts={"undefined_sides": ["P10-P10_EB"], "masked_regions": {"P10C06": WHOLE_IMAGE}},
        output={"workers": 1, "split_mb": 0.3, "block_s": 4.0}, **extra)


@pytest.fixture(scope="module")
def corridor(i24_data: Path, tmp_path_factory: pytest.TempPathFactory
             ) -> tuple[Scenario, GenerationResult, GenerationResult, GenerationResult]:
    scenario = _tiny(i24_data)
    root = tmp_path_factory.mktemp("corridor")
    a = generate(scenario, 3, root / "a", progress=False)
    b = generate(scenario, 3, root / "b", progress=False)
    c = generate(scenario, 4, root / "c", progress=False)
    return scenario, a, b, c


def _by_topic(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for m in BagReader(path, strict=True).messages():
        out.setdefault(m.topic, []).append((m.log_time_ns, m.data))
    return out


def _boxes(messages: list[tuple[int, bytes]]) -> list[tuple]:
    return [image_boxes_columns(raw) for _, raw in messages]


def test_same_seed_same_bytes_other_seed_differs(corridor) -> None:
    _, a, b, c = corridor
    ta, tb, tc = _by_topic(a.path), _by_topic(b.path), _by_topic(c.path)
    assert sorted(ta) == sorted(tb) == sorted(tc)
    for topic in ta:
        assert ta[topic] == tb[topic], topic
    assert [f.name for f in BagReader(b.path).files] == [
        f"b_{k}.mcap" for k in range(len(BagReader(a.path).files))]
    with np.load(a.path / "truth.npz") as za, np.load(b.path / "truth.npz") as zb:
        assert za.files == zb.files
        for k in za.files:
            np.testing.assert_array_equal(za[k], zb[k])
    for f in sorted((a.path / "calibration").iterdir()):
        assert f.read_bytes() == (b.path / "calibration" / f.name).read_bytes(), f.name
    assert (a.detections, a.truth_boxes, a.traffic) == (b.detections, b.truth_boxes, b.traffic)
    differ = [t for t in ta if t.endswith("/boxes_image") and ta[t] != tc[t]]
    assert len(differ) >= 10
    assert ta[TRUTH_TOPIC] != tc[TRUTH_TOPIC]


def test_split_bag_of_several_files(corridor) -> None:
    _, a, _, _ = corridor
    files = BagReader(a.path).files
    assert len(files) >= 2
    assert [f.name for f in files] == [f"a_{k}.mcap" for k in range(len(files))]


def test_one_message_per_camera_and_frame(corridor) -> None:
    scenario, a, _, _ = corridor
    topics = _by_topic(a.path)
    cameras = [f"P{p}C0{c}" for p in (10, 11) for c in range(1, 7)]
    stamps = [int(scenario.start_time_s * NS) + k * NS // 10 for k in range(100)]
    assert a.frames == 100 and a.cameras == 12
    for cam in cameras:
        for topic in (f"/i24/{cam}/boxes_image", f"/i24/{cam}/truth/boxes_image"):
            assert [t for t, _ in topics[topic]] == stamps, topic
            assert [s for s, *_ in _boxes(topics[topic])] == stamps
            assert {cid for _, cid, *_ in _boxes(topics[topic])} == {cam}
    assert [t for t, _ in topics[TRUTH_TOPIC]] == stamps
    assert [t for t, _ in topics[GPS_TOPIC]] == stamps
    assert [decode_tracks(raw).stamp_ns for _, raw in topics[GPS_TOPIC]] == stamps
    assert len(topics[HOMOGRAPHY_TOPIC]) == len(Calibration.load(a.path / "calibration").sides)
    assert set(topics) == {TRUTH_TOPIC, GPS_TOPIC, HOMOGRAPHY_TOPIC} | {
        f"/i24/{c}/{k}" for c in cameras for k in ("boxes_image", "truth/boxes_image")}
    counts = BagReader(a.path).message_counts()
    assert counts == {t: len(m) for t, m in topics.items()}


def test_manifest_counts_equal_the_messages(corridor) -> None:
    _, a, _, _ = corridor
    topics = _by_topic(a.path)
    manifest = json.loads((a.path / "manifest.json").read_text())
    dets = {t: _boxes(m) for t, m in topics.items()
            if t.endswith("/boxes_image") and "/truth/" not in t}
    truth = {t: _boxes(m) for t, m in topics.items() if t.endswith("/truth/boxes_image")}
    n_dets = sum(len(b[3]) for msgs in dets.values() for b in msgs)
    n_truth = sum(len(b[3]) for msgs in truth.values() for b in msgs)
    assert n_dets > 100 and n_truth > 100
    assert manifest["counts"]["detections"] == a.detections == n_dets
    assert manifest["counts"]["truth_boxes"] == a.truth_boxes == n_truth
    assert manifest["counts"]["frames"] == 100 and manifest["counts"]["cameras"] == 12
    assert manifest["counts"]["vehicles"] == a.traffic.vehicles > 0
    busy = sorted(b[0] for msgs in dets.values() for b in msgs if len(b[3]))
    assert manifest["detections_range_ns"] == [busy[0], busy[-1]]
    assert manifest["seed"] == 3 and manifest["scenario"]["detections"]["occlusion"] == "boxes"
    assert sorted(manifest["cameras"]) == sorted(c.split("/")[2] for c in dets)


def test_masked_camera_detects_nothing(corridor) -> None:
    _, a, _, _ = corridor
    topics = _by_topic(a.path)
    assert sum(len(b[3]) for b in _boxes(topics["/i24/P10C06/boxes_image"])) == 0
    assert sum(len(b[3]) for b in _boxes(topics["/i24/P10C06/truth/boxes_image"])) > 0


def test_gps_ids_are_the_instrumented_ones(corridor) -> None:
    scenario, a, _, _ = corridor
    topics = _by_topic(a.path)
    truth = [decode_tracks(raw) for _, raw in topics[TRUTH_TOPIC]]
    gps = [decode_tracks(raw) for _, raw in topics[GPS_TOPIC]]
    with np.load(a.path / "truth.npz") as z:
        instrumented = z["instrumented"]
        assert list(z["camera_ids"]) == [f"P{p}C0{c}" for p in (10, 11) for c in range(1, 7)]
        assert int(z["n_frames"]) == 100 and float(z["fps"]) == 10.0
    on_gps = np.unique(np.concatenate([g.ids for g in gps]))
    np.testing.assert_array_equal(on_gps, instrumented)
    assert 0 < len(instrumented) < len(np.unique(np.concatenate([t.ids for t in truth])))
    diffs: dict[int, list[float]] = {}
    for t, g in zip(truth, gps, strict=True):
        assert set(g.ids.tolist()) <= set(t.ids.tolist())
        pos = {int(i): k for k, i in enumerate(t.ids)}
        for k, i in enumerate(g.ids.tolist()):
            diffs.setdefault(i, []).append(float(g.x[k] - t.x[pos[i]]))
    for vid, d in diffs.items():       # outside dropouts the GPS is off by its vehicle's bias
        bias = np.random.default_rng([3, 13, vid]).normal(0.0, scenario.gps.bias_ft, 2)[0]
        on_bias = np.isclose(d, bias, atol=1e-6)
        assert on_bias.mean() >= 0.5, vid


def test_truth_is_interpolated_between_sumo_samples(corridor) -> None:
    _, a, _, _ = corridor
    rows: dict[int, dict[int, float]] = {}
    for k, (_, raw) in enumerate(_by_topic(a.path)[TRUTH_TOPIC]):
        t = decode_tracks(raw)
        for i, x in zip(t.ids.tolist(), t.x.tolist(), strict=True):
            rows.setdefault(i, {})[k] = x
    checked = 0
    for track in rows.values():
        frames = sorted(track)
        assert frames == list(range(frames[0], frames[-1] + 1))      # no gaps
        for f0 in range(0, 100, 5):
            if f0 in track and f0 + 5 in track:
                for j in range(1, 5):
                    want = track[f0] + j / 5 * (track[f0 + 5] - track[f0])
                    assert track[f0 + j] == pytest.approx(want, abs=1e-6)
                    checked += 1
    assert checked > 1000


def test_truth_boxes_equal_the_drifted_projection(corridor) -> None:
    scenario, a, _, _ = corridor
    site = site_for(scenario)
    drift = DriftModel(site, scenario.drift, 3)
    topics = _by_topic(a.path)
    truth = [decode_tracks(raw) for _, raw in topics[TRUTH_TOPIC]]
    cams = {c.camera_id: c for c in site.cameras}
    compared = 0
    for cam_id in ("P10C02", "P11C05"):
        cam = cams[cam_id]
        boxes = _boxes(topics[f"/i24/{cam_id}/truth/boxes_image"])
        for k in (0, 37, 50, 99):
            t = truth[k]
            corners, _ = roadway_to_state_corners(t.x, t.y, t.length, t.width, t.height,
                                                  t.direction, site.roadway)
            view = project_view(drift.camera(cam_id, k / 10.0), corners, t.direction, t.x,
                                cam.extent)
            _, _, got_corners, got_classes, visible = boxes[k]
            assert len(got_classes) == len(view.rows)
            np.testing.assert_allclose(got_corners, view.corners, atol=2e-3, rtol=0)
            np.testing.assert_array_equal(got_classes, t.classes[view.rows])
            assert ((visible >= 0) & (visible <= 1)).all()
            compared += len(view.rows)
    assert compared > 20


def test_undefined_side_range_in_the_saved_calibration(corridor) -> None:
    _, a, _, _ = corridor
    cal = Calibration.load(a.path / "calibration")
    p10_eb = [s for s in cal.sides.values() if s.camera_id.startswith("P10") and s.direction == 1]
    assert len(p10_eb) == 5 and not any(s.valid for s in p10_eb)
    others = [s for s in cal.sides.values() if s not in p10_eb]
    assert len(others) == 17 and all(s.valid for s in others)
    records = {(h.camera_id, int(h.direction)): h.valid
               for _, h in BagReader(a.path).arrays([HOMOGRAPHY_TOPIC])}
    assert records == {(s.camera_id, s.direction): s.valid for s in cal.sides.values()}


def test_figures_exist(corridor) -> None:
    _, a, _, _ = corridor
    for name in ("time_space_truth.png", "detections_per_camera.png"):
        png = a.path / "figures" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert cv2.imread(str(png)).shape[1] == 1760


def test_pole_range_and_x_max_on_the_real_calibration(corridor) -> None:
    scenario, _, _, _ = corridor
    site = site_for(scenario)
    assert site.x_range == (0.0, 6000.0)
    assert site.camera_ids == [f"P{p}C0{c}" for p in (10, 11) for c in range(1, 7)]
    assert all(e[1] <= 6000.0 for c in site.cameras for e in c.extent.values())


def test_pole_range_matching_nothing(i24_data: Path) -> None:
    scenario = _tiny(i24_data)
    road = dataclasses.replace(scenario.road, cameras=("P90-P91",))
    with pytest.raises(ScenarioError, match="road.cameras: P90-P91 matches no camera"):
        site_for(dataclasses.replace(scenario, road=road))


def test_existing_output_is_refused(corridor) -> None:
    scenario, a, _, _ = corridor
    with pytest.raises(BagError, match="exists already"):
        generate(scenario, 3, a.path, progress=False)


def test_corridor_bad_sumo_step_is_a_scenario_error() -> None:
    with pytest.raises(ScenarioError, match="traffic.sumo_step_s"):
        load_scenario(duration_s=1.0, road={"poles": 1, "cameras_per_pole": 1},
                      traffic={"warmup_s": 2.0, "sumo_step_s": 0.25},
                      render={"enabled": False}, detections={"occlusion": "boxes"},
                      output={"workers": 1})
    with pytest.raises(ScenarioError, match="output.block_s"):
        load_scenario(traffic={"sumo_step_s": 0.5}, render={"enabled": False},
                      detections={"occlusion": "boxes"}, output={"block_s": 0.3})
