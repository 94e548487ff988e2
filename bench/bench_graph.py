"""Benchmark: how many cameras the streaming graph sustains in real time (figures).

For N cameras (built-in geometry, 3 per pole) it starts the homography server, the roadway
projector and the tracker as separate processes, publishes every camera's ImageBoxes (~20
boxes) at 10 fps stamped with the current time for ``--seconds``, and measures loss
(roadway messages received vs sent) and the latency from frame stamp to track publication
(p50 / p99).
Target (issue 6): >= 24 cameras with zero loss and p99 <= 250 ms.

    .venv/bin/python bench/bench_graph.py [--cameras 8 16 24 32] [--seconds 10]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
FPS = 10.0
BOXES = 20


def make_calibration(n_cameras: int, folder: Path) -> dict[str, np.ndarray]:
    """A built-in site with enough poles; returns one frame of corners per camera."""
    from i24_calib.calibration import Calibration, CameraSide
    from i24_msgs_py.classes import MEAN_SIZE_FT
    from i24_sim.drift import DriftModel, reference_calibration
    from i24_sim.geometry import builtin_site
    from i24_sim.scenario import load_scenario

    poles = math.ceil(n_cameras / 3)
    scenario = load_scenario(road={"poles": poles, "length_ft": 600.0 * poles + 2400.0})
    site = builtin_site(scenario.road)
    drift = DriftModel(site, scenario.drift, 0)
    ref = reference_calibration(site, drift, 0.5, 0)
    sides, frames = {}, {}
    rng = np.random.default_rng(0)
    for cam in site.cameras[:n_cameras]:
        for d, ext in cam.extent.items():
            if (cam.camera_id, d) in ref:
                side = CameraSide(cam.camera_id, d, *ref[(cam.camera_id, d)], ext)
                sides[side.name] = side
    cal = Calibration(site.roadway, sides, dict(MEAN_SIZE_FT))
    cal.save(folder)
    for cam in site.cameras[:n_cameras]:
        x0, x1, _, _ = cam.extent[1]
        corners, ok = cal.roadway_to_image(
            cam.camera_id, 1, rng.uniform(x0, x1 - 20, BOXES), rng.choice([18, 30, 42, 54], BOXES),
            np.full(BOXES, 15.0), np.full(BOXES, 6.0), np.full(BOXES, 5.0), np.ones(BOXES))
        frames[cam.camera_id] = corners
    return frames


def run(n_cameras: int, seconds: float) -> tuple[int, int, float, float]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from i24_msgs.msg import ImageBoxes, RoadwayBoxes, Tracks
    from i24_msgs_py.arrays import ImageBoxesArray
    from i24_msgs_py.convert import stamp_to_ns, to_msg
    from i24_msgs_py.topics import QosKind, boxes_topic, qos_profile

    with tempfile.TemporaryDirectory() as tmp:
        frames = make_calibration(n_cameras, Path(tmp) / "cal")
        cams = sorted(frames)
        procs = [subprocess.Popen([str(BIN / "i24-homography-server"), "--ros-args", "-p",
                                   f"calibration:={tmp}/cal"], env=os.environ),
                 subprocess.Popen([str(BIN / "i24-roadway-projector"), "--ros-args", "-p",
                                   f"calibration:={tmp}/cal", "-p",
                                   f"cameras:=[{','.join(cams)}]"], env=os.environ),
                 subprocess.Popen([str(BIN / "i24-tracker"), "--ros-args", "-p",
                                   f"expected_cameras:={len(cams)}"], env=os.environ)]
        rclpy.init()
        node = rclpy.create_node("bench_graph")
        qos = qos_profile(QosKind.STREAM)
        pubs = {c: node.create_publisher(ImageBoxes, boxes_topic(c), qos) for c in cams}
        received, latencies = [0], []
        node.create_subscription(RoadwayBoxes, "/i24/roadway/boxes",
                                 lambda m: received.__setitem__(0, received[0] + 1), qos)
        node.create_subscription(Tracks, "/i24/tracks", lambda m: latencies.append(
            (time.time_ns() - stamp_to_ns(m.header.stamp)) / 1e6), qos)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(
                p.get_subscription_count() > 0 for p in pubs.values()):
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        sent = 0
        start = time.monotonic()
        for k in range(int(seconds * FPS)):
            target = start + k / FPS
            while time.monotonic() < target:
                executor.spin_once(timeout_sec=max(0.0, target - time.monotonic()))
            stamp = time.time_ns()
            for c in cams:
                pubs[c].publish(to_msg(ImageBoxesArray(
                    stamp_ns=stamp, camera_id=c, corners=frames[c],
                    classes=np.zeros(BOXES), confidences=np.full(BOXES, 0.9))))
                sent += 1
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        rclpy.shutdown()
        for p in procs:
            p.terminate()
            p.wait(timeout=20)
    lat = np.array(latencies) if latencies else np.array([np.nan])
    return sent, received[0], float(np.percentile(lat, 50)), float(np.percentile(lat, 99))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", type=int, nargs="+", default=[8, 16, 24, 32])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    from i24_msgs_py.env import configure_ros_environment

    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "78")
    print(f"{'cameras':>7} | {'sent':>6} | {'lost':>5} | {'p50 ms':>7} | {'p99 ms':>7}")
    best = 0
    for n in args.cameras:
        sent, got, p50, p99 = run(n, args.seconds)
        print(f"{n:>7} | {sent:>6} | {sent - got:>5} | {p50:>7.1f} | {p99:>7.1f}", flush=True)
        if sent == got and p99 <= 250:
            best = n
    print(f"most cameras in real time with zero loss and p99 <= 250 ms: {best} "
          "(target >= 24)")


if __name__ == "__main__":
    main()
