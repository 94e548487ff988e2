"""``i24-homography-estimator`` in a real graph: images played from a bag in, ONLINE records
out on /i24/homography -- the same records as ``i24-calib reestimate --method online``."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i24_calib.reestimate.series import read_series
from i24_msgs_py.arrays import HomographySource
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC, image_topic

from .conftest import DriftRun

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
CAMERA = "P02C01"


def _stop(proc: subprocess.Popen[str]) -> str:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return out + err


def test_online_records_from_played_images(drift_run: DriftRun, tmp_path: Path,
                                           ros_domain: int) -> None:
    estimator = subprocess.Popen(
        [str(BIN / "i24-homography-estimator"), "--ros-args", "-p",
         f"calibration:={drift_run.bag / 'calibration'}", "-p", f"cameras:=[{CAMERA}]"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    recorder = subprocess.Popen([str(BIN / "i24-record"), HOMOGRAPHY_TOPIC, "-o",
                                 str(tmp_path / "rec")], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        played = subprocess.run(
            [str(BIN / "i24-play"), str(drift_run.bag), "--topics", image_topic(CAMERA),
             "--rate", "10", "--wait-for-subscribers", "60"],
            capture_output=True, text=True, timeout=180)
        assert played.returncode == 0, played.stderr
        assert "published 150 messages" in played.stdout
    finally:
        log = _stop(estimator)
        _stop(recorder)
    got = [r for r in read_series(tmp_path / "rec") if r.source == HomographySource.ONLINE]
    want = [r for r in drift_run.series["online"] if r.camera_id == CAMERA]
    assert got, log
    key = lambda r: (int(r.direction), r.valid_from_ns)  # noqa: E731
    latest = {key(r): r for r in got}  # a record with the same start replaces the earlier
    by_key = {key(r): r for r in want}
    assert sorted(latest) == sorted(by_key)
    for k, r in latest.items():
        np.testing.assert_allclose(r.h, by_key[k].h, rtol=1e-9)
