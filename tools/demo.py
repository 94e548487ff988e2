"""``make demo``: run the parts of the main job that exist, on the embedded default, and say so.

Today: a bag of per-camera detection messages is written, replayed with ``i24-play`` into
``i24-record`` across processes (a real ROS 2 graph on loopback), and the recording is checked
against the source.  Outputs land in ``bags/``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.topics import boxes_topic

ROOT = Path(__file__).resolve().parents[1]
BAGS = ROOT / "bags"
BIN = Path(sys.executable).parent
CAMERAS = ("P01C01", "P01C02", "P02C01", "P02C02")
SECONDS, FPS, BOXES = 10, 10, 20


def write_source(path: Path) -> int:
    rng = np.random.default_rng(0)
    count = 0
    with BagWriter(path) as writer:
        for frame in range(SECONDS * FPS):
            stamp = 1_700_000_000 * 10**9 + frame * 10**9 // FPS
            for cam in CAMERAS:
                writer.write(boxes_topic(cam), stamp, ImageBoxesArray(
                    stamp_ns=stamp, camera_id=cam, corners=rng.random((BOXES, 8, 2)) * 960,
                    classes=rng.integers(0, 8, BOXES), confidences=rng.random(BOXES)))
                count += 1
    return count


def main() -> int:
    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    BAGS.mkdir(exist_ok=True)
    src, rec = BAGS / "demo_detections", BAGS / "demo_recorded"
    for path in (src, rec):
        shutil.rmtree(path, ignore_errors=True)
    count = write_source(src)
    print(f"[1/3] wrote {count} ImageBoxes messages ({len(CAMERAS)} cameras, {SECONDS} s at "
          f"{FPS} fps, {BOXES} boxes each) to {src}")
    recorder = subprocess.Popen([str(BIN / "i24-record"), "-e", "^/i24/", "-o", str(rec)],
                                stdout=subprocess.PIPE, text=True)
    played = subprocess.run([str(BIN / "i24-play"), str(src), "--wait-for-subscribers", "20"],
                            capture_output=True, text=True)
    time.sleep(0.5)
    recorder.send_signal(signal.SIGINT)
    out, _ = recorder.communicate(timeout=30)
    print(f"[2/3] {played.stdout.strip()}; {out.strip().splitlines()[-1]}")
    source = list(BagReader(src).arrays())
    recorded = sorted(BagReader(rec).arrays(), key=lambda m: (m[1].stamp_ns, m[0]))
    source.sort(key=lambda m: (m[1].stamp_ns, m[0]))
    same = source == recorded
    print(f"[3/3] recording {'equals' if same else 'DIFFERS from'} the source: "
          f"{len(recorded)}/{len(source)} messages")
    print("Not yet part of the demo: simulator, projection, tracking, evaluation "
          "(open issues 3-8).")
    return 0 if same and played.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
