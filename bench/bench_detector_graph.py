"""Benchmark: the streaming graph with ``i24-detector`` in model mode (the shipped RetinaNet
on the rendered frames) next to replay mode (the simulated detection set), same cameras and
window: HOTA, DetA, AssA, MOTA, IDF1 of the recorded tracks (issue 8).

The model runs on CPU far below real time here, so the frames are played slowed down
(``--rate``); reliable keep-last-1000 queues keep every frame.

    .venv/bin/python bench/bench_detector_graph.py [--bag bags/default] [--cameras P02C01 ...]
        [--duration 15] [--rate 0.1]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from i24_calib.calibration import Calibration
from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.nodes.node_tools import wait_for_subscriptions
from i24_msgs_py.topics import image_topic

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _run_graph(bag: Path, out: Path, cameras: list[str], mode: str, duration: float,
               rate: float) -> None:
    graph = subprocess.Popen(
        [str(BIN / "i24-launch"), str(REPO / "launch" / "graph.launch.yaml"), f"bag:={bag}",
         f"out:={out}", f"camera:=[{','.join(cameras)}]", f"detector_mode:={mode}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ)
    try:
        assert graph.stdout is not None
        while "nodes up" not in graph.stdout.readline():
            if graph.poll() is not None:
                raise SystemExit(f"graph exited: {graph.stderr.read() if graph.stderr else ''}")
        topics = ["/i24/tracks", *(f"/i24/{c}/boxes_image" for c in cameras)]
        if not wait_for_subscriptions(topics, timeout_s=120):
            raise SystemExit("graph not matched in 120 s")
        played = subprocess.run([str(BIN / "i24-play"), str(bag), "--topics",
                                 *[image_topic(c) for c in cameras], "--duration",
                                 str(duration), "--rate", str(rate),
                                 "--wait-for-subscribers", "60"], capture_output=True,
                                text=True)
        print(f"  {mode}: {played.stdout.strip()}")
        time.sleep(5.0 if mode == "replay" else 30.0)  # the model's queue drains
    finally:
        graph.send_signal(signal.SIGINT)
        graph.communicate(timeout=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path, default=REPO / "bags" / "default")
    parser.add_argument("--out", type=Path, default=REPO / "out" / "detector_graph")
    parser.add_argument("--cameras", nargs="+", default=["P02C01", "P02C02", "P02C03"])
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--rate", type=float, default=0.1)
    args = parser.parse_args()
    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "61")
    cal = Calibration.load(args.bag / "calibration")
    ext = [s.extent for s in cal.sides.values() if s.camera_id in args.cameras and s.extent]
    x_range = (min(e[0] for e in ext), max(e[1] for e in ext))
    rows = ["| detector | HOTA | DetA | AssA | MOTA | IDF1 | Recall | Precision |",
            "|---|---|---|---|---|---|---|---|"]
    for mode in ("replay", "model"):
        out = args.out / mode
        if out.exists():
            subprocess.run(["rm", "-rf", str(out)], check=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        _run_graph(args.bag, out, args.cameras, mode, args.duration, args.rate)
        result = subprocess.run([str(BIN / "i24-eval"), str(out), "--truth", str(args.bag),
                                 "--x-range", str(x_range[0]), str(x_range[1]), "--json",
                                 str(args.out / f"{mode}.json")], capture_output=True,
                                text=True)
        if result.returncode != 0:
            raise SystemExit(result.stderr)
        s = json.loads((args.out / f"{mode}.json").read_text())
        rows.append(f"| {mode} | {s['hota']:.3f} | {s['det_a']:.3f} | {s['ass_a']:.3f} | "
                    f"{s['mota']:.3f} | {s['idf1']:.3f} | {s['recall']:.3f} | "
                    f"{s['precision']:.3f} |")
        print(f"  {mode}: {time.perf_counter() - t0:.0f} s wall")
    table = "\n".join(rows)
    (args.out / "summary.md").write_text(table + "\n")
    print(f"{len(args.cameras)} cameras, {args.duration:g} s of {args.bag}, x in {x_range} ft")
    print(table)


if __name__ == "__main__":
    main()
