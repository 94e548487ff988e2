"""i24-detect: the shipped model over a bag's frames, written as a detection set that the
trackers' command lines read like a simulated one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i24_detect.detect_bag import detect_bag
from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import boxes_topic, truth_boxes_topic

BIN = Path(sys.executable).parent
CAMERAS = ["P01C02", "P02C02"]


@pytest.fixture(scope="module")
def detections(frames_bag: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dets") / "bag"
    counts = detect_bag(frames_bag, out, cameras=CAMERAS, score=0.1, progress=False)
    assert counts["frames_in"] == 40 and counts["frames_corrupt"] == 0   # 2 cameras x 20
    return out


def test_one_message_per_frame_at_its_stamp(frames_bag: Path, detections: Path) -> None:
    reader = BagReader(detections)
    assert set(reader.topics()) == {boxes_topic(c) for c in CAMERAS}
    assert (detections / "calibration").is_dir() and (detections / "manifest.json").is_file()
    stamps = [m.log_time_ns for m in reader.messages()]
    assert stamps == sorted(stamps)           # batches end per camera; written in order
    for camera_id in CAMERAS:
        got = [b for _, b in reader.arrays([boxes_topic(camera_id)])]
        truth = [b for _, b in BagReader(frames_bag).arrays([truth_boxes_topic(camera_id)])]
        assert [b.stamp_ns for b in got] == [t.stamp_ns for t in truth]
        assert all(b.camera_id == camera_id and (b.confidences >= 0.1).all() for b in got)
        # the model finds about as many vehicles as the camera sees (held-out seed)
        n_found = sum(len(b) for b in got)
        n_truth = sum(len(t) for t in truth)
        assert 0.6 * n_truth <= n_found <= 1.6 * n_truth, (n_found, n_truth)
        assert np.isfinite(np.concatenate([b.corners for b in got])).all()


def test_trackers_run_on_it(frames_bag: Path, detections: Path, tmp_path: Path) -> None:
    result = subprocess.run(
        [str(BIN / "i24-bench-trackers"), str(detections), "--truth", str(frames_bag),
         "--out", str(tmp_path), "--trackers", "sort", "oracle"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert len((tmp_path / "trackers.md").read_text().splitlines()) == 4


def test_bad_input_is_one_line(frames_bag: Path, detections: Path, tmp_path: Path) -> None:
    with pytest.raises(I24Error, match="exists already"):
        detect_bag(frames_bag, detections, cameras=CAMERAS[:1], progress=False)
    with pytest.raises(I24Error, match="P99C01 not in"):
        detect_bag(frames_bag, tmp_path / "x", cameras=["P99C01"], progress=False)
    # a bag without frames (the detection bag itself has none)
    with pytest.raises(I24Error, match="no frames on"):
        detect_bag(detections, tmp_path / "y", cameras=CAMERAS, progress=False)
    assert not (tmp_path / "y").exists()
    result = subprocess.run([str(BIN / "i24-detect"), str(frames_bag), "--out",
                             str(tmp_path / "z"), "--score", "1.5"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "--score must be in [0, 1)" in result.stderr
    assert "Traceback" not in result.stderr
