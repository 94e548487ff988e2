"""The generated scenario: truth consistent with the cameras, SUMO sane, renders right,
deterministic."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.homography import apply_homography, project_to_image
from i24_msgs_py.bag import BagReader
from i24_sim.drift import DriftModel
from i24_sim.generate import GenerationResult, generate
from i24_sim.geometry import builtin_site
from i24_sim.scenario import Scenario
from i24_sim.traffic import simulate_traffic


def _truth(run: GenerationResult) -> dict[str, np.ndarray]:
    with np.load(run.path / "truth.npz") as z:
        return {k: z[k] for k in z.files}


def test_truth_in_state_plane_matches_roadway(small_run: GenerationResult) -> None:
    truth = _truth(small_run)
    cal = Calibration.load(small_run.path / "calibration")
    rows = slice(0, None, 97)
    rp = cal.roadway.state_to_roadway(np.column_stack([truth["state_x"][rows],
                                                       truth["state_y"][rows]]))
    np.testing.assert_allclose(rp.x, truth["x"][rows], atol=0.01)
    np.testing.assert_allclose(rp.y, truth["y"][rows], atol=0.01)


def test_outputs_exist(small_run: GenerationResult) -> None:
    manifest = json.loads((small_run.path / "manifest.json").read_text())
    assert manifest["seed"] == 5 and manifest["counts"]["frames"] == 40
    topics = BagReader(small_run.path).topics()
    assert topics["/i24/P01C01/image/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert topics["/i24/P01C01/boxes_image"] == "i24_msgs/msg/ImageBoxes"
    assert topics["/i24/truth/tracks"] == "i24_msgs/msg/Tracks"
    assert len(Calibration.load(small_run.path / "calibration").sides) == 8


def test_truth_pixels_equal_projection_with_true_p(small_run: GenerationResult,
                                                   small_scenario: Scenario) -> None:
    truth = _truth(small_run)
    cal = Calibration.load(small_run.path / "calibration")
    cams = list(truth["camera_ids"])
    frames = {}
    for topic, boxes in BagReader(small_run.path).arrays():
        if topic.endswith("/truth/boxes_image"):
            frames.setdefault(boxes.camera_id, []).append(boxes)
    worst = 0.0
    from i24_calib.boxes import roadway_to_state_corners
    from i24_sim.views import project_view

    site = builtin_site(small_scenario.road)
    for cam_id, seq in frames.items():
        ci = cams.index(cam_id)
        for k in (0, 17, 39):
            sel = truth["frame"] == k
            corners, _ = roadway_to_state_corners(
                truth["x"][sel], truth["y"][sel], truth["length"][sel], truth["width"][sel],
                truth["height"][sel], truth["direction"][sel], cal.roadway)
            p = truth["true_p"][ci, k]
            cam = next(c for c in site.cameras if c.camera_id == cam_id)
            view = project_view(DriftModel(site, small_scenario.drift, 5).camera(cam_id, k / 10),
                                corners, truth["direction"][sel], truth["x"][sel], cam.extent)
            expected = project_to_image(p, corners[view.rows])
            got = seq[k].corners
            assert got.shape == expected.shape
            worst = max(worst, float(np.abs(got - expected).max(initial=0.0)))
    assert worst <= 0.01  # float32 pixels


def test_reference_error_follows_the_drift(small_run: GenerationResult,
                                           small_scenario: Scenario) -> None:
    from i24_sim.drift import reference_calibration
    from i24_sim.scenario import load_scenario

    truth = _truth(small_run)
    site = builtin_site(small_scenario.road)
    drift = DriftModel(site, small_scenario.drift, 5)
    for k in (0, 39):  # the bag's true P(t) is the drift model's
        np.testing.assert_allclose(truth["true_p"][0, k], drift.p("P01C01", k / 10), rtol=1e-12)
    scenario = load_scenario()
    site = builtin_site(scenario.road)
    drift = DriftModel(site, scenario.drift, 0)
    h_ref = reference_calibration(site, drift, scenario.drift.reference_noise_px, 0)[
        ("P01C03", 1)].h
    lo, hi, _, _ = site.cameras[2].extent[1]
    ground, _ = site.roadway.roadway_to_state(np.linspace(lo, hi, 40), np.full(40, 30.0))
    xyz = np.column_stack([ground, np.zeros(40)])
    errors = []
    for t in np.arange(0.0, 60.0, 1.0):
        pix, _ = drift.camera("P01C03", t).project(xyz)
        errors.append(np.linalg.norm(apply_homography(h_ref, pix)[0] - ground, axis=1).max())
    assert errors[0] < 1.0            # the annotators' fit: ~1 px of click noise
    assert 4.0 < max(errors) < 20.0   # seed Fig. 5: up to ~10 ft at long range


def test_sumo_traffic_is_sane_and_has_a_wave(small_scenario: Scenario) -> None:
    from i24_sim.scenario import load_scenario

    scenario = load_scenario(duration_s=30.0)
    site = builtin_site(scenario.road)
    traj, stats = simulate_traffic(scenario, site, 0, progress=False)
    assert stats.collisions == 0 and stats.teleports == 0
    assert stats.lane_changes > 10
    mph = traj.speed / (5280 / 3600)
    assert mph.min() >= 0 and mph.max() <= 85.9
    lo, hi = site.covered_x
    seen = (traj.x > lo) & (traj.x < hi)
    assert (mph[seen] < 20).mean() > 0.05  # the stop-and-go wave passes the cameras
    assert (mph[seen] > 35).mean() > 0.05  # and free flow beside it
    y = np.abs(traj.y)
    assert (y > 12).all() and (y < 12 + 4 * 12).all()


def test_vehicles_appear_inside_their_boxes(small_run: GenerationResult,
                                            small_scenario: Scenario) -> None:
    from i24_calib.boxes import roadway_to_state_corners
    from i24_sim.views import project_view

    reader = BagReader(small_run.path)
    cam, k = "P01C01", 20
    images = [m for _, m in reader.read([f"/i24/{cam}/image/compressed"])]
    truth_boxes = [b for _, b in reader.arrays([f"/i24/{cam}/truth/boxes_image"])]
    frame = cv2.imdecode(np.asarray(images[k].data), cv2.IMREAD_COLOR).astype(float)
    diff = np.abs(frame - _background(small_run, cam)).sum(axis=2)
    truth = _truth(small_run)
    site = builtin_site(small_scenario.road)
    sel = truth["frame"] == k
    corners, _ = roadway_to_state_corners(truth["x"][sel], truth["y"][sel], truth["length"][sel],
                                          truth["width"][sel], truth["height"][sel],
                                          truth["direction"][sel], site.roadway)
    view = project_view(DriftModel(site, small_scenario.drift, 5).camera(cam, k / 10), corners,
                        truth["direction"][sel], truth["x"][sel], site.cameras[0].extent)
    inside, anywhere = (np.zeros(diff.shape, np.uint8) for _ in range(2))
    for box in truth_boxes[k].corners:
        cv2.fillConvexPoly(inside, cv2.convexHull(box.astype(np.int32)), 1)
    for box in view.drawn_corners:  # every vehicle drawn, in a camera-side's extent or not
        cv2.fillConvexPoly(anywhere, cv2.convexHull(np.round(box).astype(np.int32)), 1)
    vehicle_free = cv2.dilate(anywhere, np.ones((5, 5), np.uint8)) == 0
    assert inside.sum() > 1000
    assert diff[inside == 1].mean() > 8 * diff[vehicle_free].mean()


def _background(run: GenerationResult, cam: str) -> np.ndarray:
    from i24_sim.render import make_texture, render_frame
    from i24_sim.scenario import RenderConfig, load_scenario

    manifest = json.loads((run.path / "manifest.json").read_text())
    scenario = load_scenario(road=manifest["scenario"]["road"],
                             drift=manifest["scenario"]["drift"])
    site = builtin_site(scenario.road)
    sim_cam = next(c for c in site.cameras if c.camera_id == cam)
    camera = DriftModel(site, scenario.drift, manifest["seed"]).camera(cam, 2.0)
    tex = make_texture(site, sim_cam, manifest["seed"])
    return render_frame(tex, camera, np.zeros((0, 8, 2)), np.zeros(0),
                        RenderConfig(noise_sigma=0.0), np.random.default_rng(0)).astype(float)


def test_lane_dashes_where_the_geometry_says(small_run: GenerationResult,
                                             small_scenario: Scenario) -> None:
    site = builtin_site(small_scenario.road)
    empty = _background(small_run, "P01C01")
    camera = DriftModel(site, small_scenario.drift, 5).camera("P01C01", 2.0)
    lo, hi, _, _ = site.cameras[0].extent[1]
    starts = np.arange(np.ceil(lo / 40) * 40, hi - 40, 40)
    on, off = [], []
    for x in starts:
        for dx, bucket in ((5.0, on), (25.0, off)):  # dash middle vs gap middle
            state, _ = site.roadway.roadway_to_state(np.array([x + dx]), np.array([24.0]))
            pix, _ = camera.project(np.array([[*state[0], 0.0]]))
            c, r = np.round(pix[0]).astype(int)
            if 0 <= r < empty.shape[0] and 0 <= c < empty.shape[1]:
                bucket.append(empty[r, c].mean())
    assert len(on) >= 4 and np.mean(on) > np.mean(off) + 60


def test_same_seed_gives_identical_output(small_scenario: Scenario, small_run: GenerationResult,
                                          tmp_path) -> None:
    import dataclasses

    quick = dataclasses.replace(small_scenario, render=dataclasses.replace(
        small_scenario.render, enabled=False))
    again = generate(quick, 5, tmp_path / "again", progress=False)
    a, b = _truth(small_run), _truth(again)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    dets = [list(BagReader(p).arrays(["/i24/P01C02/boxes_image"])) for p in
            (small_run.path, again.path)]
    assert dets[0] == dets[1]


def test_existing_output_refused(small_scenario: Scenario, small_run: GenerationResult) -> None:
    from i24_msgs_py.errors import BagError

    with pytest.raises(BagError, match="exists already"):
        generate(small_scenario, 5, small_run.path, progress=False)


def test_reference_calibration_keeps_the_clicked_labels(small_run: GenerationResult) -> None:
    """The annotator's lane-dash clicks and their state plane corners are the labels that
    re-estimation rediscovers; the reference H fits them to about the click noise."""
    cal = Calibration.load(small_run.path / "calibration")
    for side in cal.sides.values():
        assert side.image_pts is not None and len(side.image_pts) >= 12
        err = np.linalg.norm(apply_homography(side.h, side.image_pts)[0] - side.state_pts,
                             axis=1)
        assert np.median(err) < 1.0


def test_frames_every_n_steps(small_scenario: Scenario, tmp_path) -> None:
    import dataclasses

    scenario = dataclasses.replace(small_scenario, duration_s=1.0, render=dataclasses.replace(
        small_scenario.render, every_n_frames=4))
    generate(scenario, 5, tmp_path / "b", progress=False)
    reader = BagReader(tmp_path / "b")
    frames = [m for m in reader.messages(["/i24/P01C01/image/compressed"])]
    boxes = [m for m in reader.messages(["/i24/P01C01/boxes_image"])]
    assert (len(frames), len(boxes)) == (3, 10)  # steps 0, 4, 8 of 10
