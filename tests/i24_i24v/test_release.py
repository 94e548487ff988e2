"""The I-24 Video release through the project: a simulated scenario exported in the release's
layout, imported, tracked and evaluated as the direct path; release folders built here with
NaN sides, a dynamic series, a GPS gap, 4K and 1080p matrices, torch pickles and bad input."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.reestimate.series import read_series
from i24_i24v.detections import sorted_rows
from i24_i24v.export import MM_OFFSET_FT, export_tracks
from i24_i24v.homographies import field_of_view_reach, resolution
from i24_i24v.release_writer import write_release
from i24_i24v.unpickle import PickleRefused, loads_pickle
from i24_i24v.video import release_videos, video_stamps
from i24_msgs_py.arrays import HomographySource, TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import GPS_TOPIC, ROADWAY_BOXES_TOPIC, image_topic
from i24_redact.polygons import read_redactions
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_detection_steps, roadway_steps, run_tracker
from i24_track.protocol import GpsProtocol, score_gps
from i24_track.trackers import make_tracker
from i24_track.trajectories import to_frames

BIN = Path(sys.executable).parent
SMALL = {"duration_s": 12.0, "road": {"poles": 2, "cameras_per_pole": 2, "length_ft": 4000.0},
         "traffic": {"warmup_s": 60.0, "bottleneck_x_ft": 2600.0, "bottleneck_start_s": -50.0,
                     "bottleneck_duration_s": 60.0},
         "artifacts": {"undefined_sides": ["P02C02_WB"],
                       "privacy_masks": {"P01C01": [[0, 0], [60, 0], [60, 40]]}}}


def _run(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("i24v")
    bag = root / "bag"
    generate(load_scenario(**SMALL), 3, bag, progress=False)
    written = write_release(bag, root / "release", progress=False)
    result = _run(BIN / "i24-i24v", "import", root / "release", "--out", root / "imported",
                  "--roadway", bag / "calibration", "--time-origin-ns", written.origin_ns,
                  "--quiet")
    assert result.returncode == 0, result.stderr
    return {"bag": bag, "release": root / "release", "imported": root / "imported",
            "root": root}


def test_round_trip_scores_equal_the_direct_path(exported: dict[str, Path]) -> None:
    bag, imp, root = exported["bag"], exported["imported"], exported["root"]
    lo, hi = json.loads((bag / "manifest.json").read_text())["covered_x_ft"]
    for tracker in ("sort", "bytetrack_l2"):
        scores = []
        for name, source, truth in (("direct", bag, bag), ("release", imp / "detections",
                                                           imp / "gps")):
            out = root / f"{name}_{tracker}"
            assert _run(BIN / "i24-track", source, "--tracker", tracker, "--out", out,
                        "--quiet").returncode == 0
            result = _run(BIN / "i24-eval", out, "--gps", truth, "--x-range", lo, hi,
                          "--json", out.with_suffix(".json"))
            assert result.returncode == 0, result.stderr
            scores.append(json.loads(out.with_suffix(".json").read_text()))
        direct, release = scores
        assert direct["steps"] == release["steps"] > 100
        assert direct["recall"] > 0.5
        for key in ("hota", "mota", "idf1", "det_a", "ass_a", "recall_per_gt"):
            assert abs(direct[key] - release[key]) <= 1e-6, (tracker, key)


def test_round_trip_every_tracker_in_process(exported: dict[str, Path]) -> None:
    """The other trackers through the same cores (the Oracle needs the exact truth, which the
    release does not hold)."""
    bag, imp = exported["bag"], exported["imported"]
    x_range = tuple(json.loads((bag / "manifest.json").read_text())["covered_x_ft"])
    direct = roadway_steps(bag, Calibration.load(bag / "calibration"))
    release = roadway_detection_steps(imp / "detections")
    assert [s.stamp_ns for s in direct] == [s.stamp_ns for s in release]
    truths = [[t for _, t in BagReader(b).arrays([GPS_TOPIC])] for b in (bag, imp / "gps")]
    det_range = (direct[0].stamp_ns, direct[-1].stamp_ns)
    for tracker in ("iout", "kiou", "bytetrack_iou"):
        scores = []
        for steps, truth in zip((direct, release), truths, strict=True):
            tracks = to_frames(run_tracker(make_tracker(tracker), steps),
                               [s.stamp_ns for s in steps])
            scores.append(score_gps(truth, tracks, det_range, GpsProtocol(x_range=x_range))[0])
        for key in ("hota", "mota", "idf1"):
            assert abs(getattr(scores[0], key) - getattr(scores[1], key)) <= 1e-6, tracker


@pytest.mark.ros
def test_the_video_source_publishes_the_exported_frames(exported: dict[str, Path],
                                                       tmp_path: Path, ros_domain: int
                                                       ) -> None:
    from .test_video import _record_while

    _record_while([str(BIN / "i24-video-source"), "--ros-args", "-p",
                   f"video_dir:={exported['release'] / 'video'}", "-p", "rate:=0.0", "-p",
                   "wait_for_subscribers_s:=120.0"], tmp_path / "rec")
    def stamps(bag: Path) -> dict[str, list[int]]:
        out: dict[str, list[int]] = {}
        for raw, msg in BagReader(bag).read([image_topic(c) for c in ("P01C01", "P01C02",
                                                                      "P02C01", "P02C02")]):
            stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
            out.setdefault(raw.topic, []).append(stamp)
        return out

    want = stamps(exported["bag"])
    assert sum(len(v) for v in want.values()) == 480
    assert stamps(tmp_path / "rec") == want


def test_round_trip_homographies(exported: dict[str, Path]) -> None:
    bag, imp = exported["bag"], exported["imported"]
    ref, got = Calibration.load(bag / "calibration"), Calibration.load(imp / "calibration")
    assert set(ref.sides) == set(got.sides)
    for name, side in ref.sides.items():
        if not side.valid:
            assert not got.sides[name].valid and name == "P02C02_WB"
            continue
        for a, b in ((side.h, got.sides[name].h), (side.p, got.sides[name].p)):
            assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()
    report = json.loads((imp / "import.json").read_text())["parts"]["homographies"]
    assert report["pixels_found"] == "1080p" and report["undefined_sides"] == ["P02C02_WB"]
    series = read_series(imp / "homographies")
    dyn = [r for r in series if r.source == HomographySource.DYNAMIC
           and r.camera_id == "P01C01" and r.direction == 1]
    assert len(dyn) == 2                                    # t = 0 and 10 s of a 12 s scene
    with np.load(bag / "truth.npz") as truth:
        cam = list(truth["camera_ids"]).index("P01C01")
        true_p = truth["true_p"][cam, 100]                  # frame 100 = 10 s at 10 fps
        start = int(truth["start_ns"])
    assert np.abs(dyn[1].p - true_p).max() <= 1e-9 * np.abs(true_p).max()
    assert dyn[1].valid_from_ns == start + 5 * 10**9 and dyn[1].valid_until_ns == start + 15 * 10**9
    assert not any(r.valid for r in series if r.camera_id == "P02C02" and r.direction == -1)


def test_videos_carry_the_bag_frames_exact_stamps(exported: dict[str, Path]) -> None:
    bag, release = exported["bag"], exported["release"]
    videos = release_videos(release / "video")
    assert len(videos) == 4
    reader = BagReader(bag)
    for path in videos:
        cam = path.name.split("_")[0]
        want = [int(m.header.stamp.sec) * 10**9 + int(m.header.stamp.nanosec)
                for _, m in reader.read([image_topic(cam)])]
        assert video_stamps(path).tolist() == want


def test_redactions_and_manual_truth(exported: dict[str, Path]) -> None:
    imp = exported["imported"]
    doc = json.loads((imp / "redactions.json").read_text())
    poly = doc["cameras"]["P01C01"][0]
    assert poly["points"] == [[0, 0], [60, 0], [60, 40]] and poly["end_s"] == pytest.approx(12)
    plan = read_redactions(imp / "redactions.json")           # i24-redact reads it as it is
    cam = plan.for_camera("P01C01")
    assert cam.polygons[0].mode == "blur" and cam.image_size == (1920, 1080)
    assert len(cam.active(cam.time_origin_ns + 12 * 10**9)) == 1
    assert cam.active(cam.time_origin_ns + 12 * 10**9 + 1) == ()
    manual = [t for _, t in BagReader(imp / "manual").arrays([GPS_TOPIC])]
    gps = [t for _, t in BagReader(imp / "gps").arrays([GPS_TOPIC])]
    assert {int(i) for f in manual for i in f.ids} <= {int(i) for f in gps for i in f.ids}
    assert all(f.stamp_ns % 10**9 == 0 for f in manual)      # once a second


def test_export_array_and_documents(exported: dict[str, Path], tmp_path: Path) -> None:
    frames = [TracksArray(stamp_ns=10**9 * k, ids=[5, 9], x=[100.0 + k, 200.0],
                          y=[6.0, -20.0], length=[15, 40], width=[6, 8.5], height=[5, 12],
                          speed=[1, -1], direction=[1, -1], classes=[0, 5],
                          confidences=[1, 1], status=[1, 1]) for k in range(3)]
    assert export_tracks(frames, tmp_path / "t.npy") == 6
    arr = np.load(tmp_path / "t.npy")
    assert arr.shape == (6, 8) and arr[:3, 7].tolist() == [5, 5, 5]
    assert arr[:3, 0].tolist() == [0.0, 1.0, 2.0] and arr[2, 1] == 102.0
    assert export_tracks(frames, tmp_path / "t.json") == 2
    docs = json.loads((tmp_path / "t.json").read_text())
    wb = next(d for d in docs if d["_id"] == "9")
    assert wb["direction"] == -1 and wb["y_position"] == [20.0] * 3         # WB positive
    assert wb["x_position"][0] == 200.0 + MM_OFFSET_FT and wb["length"] == 40.0
    assert wb["coarse_vehicle_class"] == 5 and wb["first_timestamp"] == 0.0


# -- release folders built in the tests ----------------------------------------------------

def _hg(folder: Path, name: str, h: np.ndarray, p: np.ndarray) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / f"H_{name}.npy", h)
    np.save(folder / f"P_{name}.npy", p)


@pytest.mark.data
@pytest.mark.parametrize("scale,found", [(1.0, "4K"), (0.5, "1080p")])
def test_real_matrices_4k_or_1080p(i24_data: Path, tmp_path: Path, scale: float,
                                   found: str) -> None:
    cal = Calibration.load(i24_data / "calibration_P01_P40")
    names = [n for n, s in cal.sides.items() if s.valid and s.extent][:40]
    reaches = [field_of_view_reach(cal.sides[n].scaled(scale).p, cal, cal.sides[n].camera_id,
                                   cal.sides[n].direction) for n in names]
    assert resolution([r for r in reaches if r is not None]) == found
    rel = tmp_path / "rel" / "annotations" / "hg"
    for n in names[:12]:
        side = cal.sides[n].scaled(scale)
        _hg(rel / "reference", n, side.h, side.p)
    _hg(rel / "reference", "P03C01_WB", np.full((3, 3), np.nan), np.full((3, 4), np.nan))
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp",
                  "--roadway", i24_data / "calibration_P01_P40", "--only", "homographies")
    assert result.returncode == 0, result.stderr
    assert f"matrices in {found} pixels" in result.stdout and "P03C01_WB" in result.stdout
    got = Calibration.load(tmp_path / "imp" / "calibration")
    video = cal.sides[names[0]].scaled(0.5)                  # always 1080p video pixels
    assert np.allclose(got.sides[names[0]].p, video.p, rtol=1e-12)
    assert not got.sides["P03C01_WB"].valid


def _gps_csv(path: Path, rows: list[list[float]], header: str | None = None) -> None:
    head = header or ("id,State Plane X (ft),State Plane Y (ft),Roadway X (ft),"
                      "Roadway Y (ft),Timestamp (s),Length (ft),Width (ft),Height (ft)")
    path.write_text(head + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")


def _sawtooth_release(root: Path) -> None:
    """GPS of one vehicle at 10 Hz with a 1.2 s gap and a truncated end; detections."""
    ann = root / "annotations"
    ann.mkdir(parents=True)
    t = np.round(np.arange(0, 8.0, 0.1), 1)
    t = t[(t < 3.0) | (t >= 4.2)]                            # the sawtooth gap
    _gps_csv(ann / "final_gps.csv", [[7, 0, 0, 1000 + 80 * s, 6.0, s, 15, 6, 5] for s in t])
    det_t = np.round(np.arange(1.0, 6.0, 0.1), 1)            # detections 1..5.9 s
    det = np.column_stack([det_t, 1000 + 80 * det_t, np.full(len(det_t), 6.0),
                           np.full((len(det_t), 3), [15, 6, 5]), np.zeros(len(det_t)),
                           np.full(len(det_t), 0.9)])
    np.save(ann / "final_detections.npy", det[::-1])         # not sorted by time


def test_gps_gap_and_unsorted_detections(tmp_path: Path) -> None:
    _sawtooth_release(tmp_path / "rel")
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp",
                  "--only", "detections,gps")
    assert result.returncode == 0, result.stderr
    assert "sorted by time on the way" in result.stdout
    stamps = [b.stamp_ns for _, b in BagReader(tmp_path / "imp" / "detections")
              .arrays([ROADWAY_BOXES_TOPIC])]
    assert stamps == sorted(stamps) and len(stamps) == 50
    assert _run(BIN / "i24-track", tmp_path / "imp" / "detections", "--tracker", "sort",
                "--out", tmp_path / "tr", "--quiet").returncode == 0
    result = _run(BIN / "i24-eval", tmp_path / "tr", "--gps", tmp_path / "imp" / "gps",
                  "--json", tmp_path / "s.json")
    assert result.returncode == 0, result.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    # scored from the first detection (1.0 s) to the last (5.9 s), gap interpolated; the
    # tracker needs its first boxes to confirm, so a few early instants are misses
    assert s["steps"] == 50 and s["recall"] > 0.85 and s["idsw"] == 0


def test_sorting_by_buckets_is_stable_and_bounded() -> None:
    rng = np.random.default_rng(0)
    arr = np.column_stack([rng.integers(0, 50, 1000) / 10.0, np.arange(1000.0),
                           np.ones((1000, 6))])
    out = np.concatenate(list(sorted_rows(arr, rows=100)))
    order = np.lexsort((arr[:, 1], arr[:, 0]))               # time, then file order
    assert np.array_equal(out, arr[order])


def _torch_pickle(path: Path) -> None:
    code = f"""
import pickle, torch
runs = [[torch.tensor([[0.0, 100.0, 6.0, 15, 6, 5, 0, 0.9], [0.1, 108.0, 6.0, 15, 6, 5, 0, 0.8]],
                      dtype=torch.float64), 0],
        [torch.tensor([[0.0, 500.0, -20.0, 40, 8.5, 12, 0, 0.7]]).float(), torch.tensor(5)]]
pickle.dump((None, runs), open({str(path)!r}, "wb"))
"""
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_results_pickle_of_torch_tensors_read_without_torch(tmp_path: Path) -> None:
    track = tmp_path / "rel" / "annotations" / "track"
    track.mkdir(parents=True)
    _torch_pickle(track / "KIOU_results.cpkl")
    check = f"""
import sys, json
from i24_i24v.unpickle import load_pickle
_, runs = load_pickle({str(track / 'KIOU_results.cpkl')!r})
assert "torch" not in sys.modules, "torch was imported"
print(json.dumps([[r[0].tolist(), int(r[1])] for r in runs]))
"""
    out = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    runs = json.loads(out.stdout)
    assert runs[0][0][1][1] == 108.0 and runs[1][1] == 5 and runs[1][0][0][4] == 8.5
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp",
                  "--only", "tracks")
    assert result.returncode == 0, result.stderr
    frames = [t for _, t in BagReader(tmp_path / "imp" / "tracks" / "KIOU").arrays()]
    assert [len(f) for f in frames] == [2, 1] and frames[0].classes.tolist() == [0, 5]


def test_a_hostile_pickle_is_refused(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self) -> tuple[object, tuple[str]]:
            import os
            return (os.system, (f"touch {marker}",))

    with pytest.raises(PickleRefused, match="refused global posix.system"):
        loads_pickle(pickle.dumps(Evil()), "evil.cpkl")
    assert not marker.exists()
    rel = tmp_path / "rel" / "annotations"
    rel.mkdir(parents=True)
    (rel / "final_redactions.cpkl").write_bytes(pickle.dumps(Evil()))
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp",
                  "--only", "redactions")
    assert result.returncode == 2 and "final_redactions.cpkl" in result.stderr
    assert "refused global" in result.stderr and "Traceback" not in result.stderr
    assert not marker.exists()


def test_bad_input_names_the_file_and_keeps_the_rest(tmp_path: Path,
                                                      circle_calibration: Calibration
                                                      ) -> None:
    _sawtooth_release(tmp_path / "rel")
    ann = tmp_path / "rel" / "annotations"
    _gps_csv(ann / "final_manual.csv", [[1, 2, 3]], header="id,Roadway X (ft),Timestamp (s)")
    _hg(ann / "hg" / "reference", "P01C01_EB", np.eye(3), np.ones((3, 3)))    # P not 3 x 4
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp",
                  "--roadway", tmp_path / "nowhere")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "final_manual.csv: missing column(s) roadway y" in result.stderr
    assert "nowhere: no such calibration folder" in result.stderr
    assert "redactions: skipped" in result.stdout                # absent, not asked for
    imp = tmp_path / "imp"
    assert (imp / "detections" / "metadata.yaml").is_file()      # the rest is imported
    assert (imp / "gps" / "metadata.yaml").is_file()
    report = json.loads((imp / "import.json").read_text())["parts"]
    assert "error" in report["manual"] and "error" in report["homographies"]
    circle_calibration.save(tmp_path / "cal")
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "imp2",
                  "--roadway", tmp_path / "cal", "--only", "homographies,redactions")
    assert result.returncode == 2
    assert "P_P01C01_EB.npy: shape (3, 3) is not 3 x 4" in result.stderr
    assert "H_P01C01_EB.npy: missing" not in result.stderr
    assert "final_redactions.cpkl" in result.stderr               # asked for, missing
    result = _run(BIN / "i24-i24v", "import", tmp_path / "missing", "--out", tmp_path / "x")
    assert result.returncode == 2 and "no such release folder" in result.stderr
    result = _run(BIN / "i24-i24v", "import", tmp_path / "rel", "--out", tmp_path / "y",
                  "--only", "gps,bogus")
    assert result.returncode == 2 and "unknown part(s) bogus" in result.stderr
