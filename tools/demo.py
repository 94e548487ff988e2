"""``make demo``: the main job, as far as it exists, on the embedded default scenario.

1. Generate ``scenarios/default.yaml`` (seed 0) into ``bags/default`` unless it is there.
2. Launch the streaming graph (``launch/graph.launch.yaml``: homography server, a detector
   per camera replaying the detection set, roadway projector, ByteTrack-L2 tracker, recorder;
   one process each), play the scenario's frames into it at 1x with ``i24-play``, and score
   the recorded tracks with ``i24-eval`` (table and plots).
3. Project every detection to roadway coordinates with the bag's reference calibration and
   evaluate it against the exact truth at lax IoU 0.1, per camera-side; time-space plot.
4. Fuse all cameras with each of the six trackers (SORT, IOUT, KIOU, ByteTrack-L2,
   ByteTrack-IoU, Oracle) offline, write the tracks to MCAP bags and score them against
   truth: HOTA, DetA, AssA, MOTA, IDF1, IDs per truth vehicle.
Still to come (open issues): homography re-estimation, the neural detector.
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

from i24_calib.calibration import Calibration
from i24_msgs_py.bag import BagReader
from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.topics import TRUTH_TOPIC, boxes_topic, image_topic
from i24_track.detection_eval import MatchCounts, match_camera_frame
from i24_track.projection import ProjectionStats, project_image_boxes

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "default"
OUT = ROOT / "out" / "demo"
BIN = Path(sys.executable).parent


def step_generate() -> None:
    if (BAG / "metadata.yaml").is_file() and (BAG / "truth.npz").is_file():
        print(f"[1/4] using the generated default scenario in {BAG}")
        return
    shutil.rmtree(BAG, ignore_errors=True)
    t0 = time.perf_counter()
    subprocess.run([str(BIN / "i24-sim"), str(ROOT / "scenarios" / "default.yaml"), "--seed",
                    "0", "--out", str(BAG)], check=True)
    print(f"[1/4] generated the default scenario in {time.perf_counter() - t0:.0f} s")


def step_graph(cameras: list[str]) -> None:
    """The streaming graph as separate processes, fed the scenario's frames at 1x (composed
    in one process, its 12 detectors' image decoding shares one core: 28 of 7,200 box
    messages reached the tracker too late, where separate processes drop none)."""
    rec = OUT / "graph_tracks"
    shutil.rmtree(rec, ignore_errors=True)
    graph = subprocess.Popen([str(BIN / "i24-launch"), str(ROOT / "launch" / "graph.launch.yaml"),
                              f"bag:={BAG}", f"out:={rec}", f"camera:=[{','.join(cameras)}]"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert graph.stdout is not None
    up = ""
    while "nodes up" not in up and graph.poll() is None:
        up = graph.stdout.readline().strip()
    print(f"[2/4] {up}")
    from i24_msgs_py.nodes.node_tools import wait_for_subscriptions

    # every link of the pipeline (detectors -> projector -> tracker -> recorder) is matched
    wait_for_subscriptions([*(boxes_topic(c) for c in cameras), "/i24/roadway/boxes",
                            "/i24/tracks"])
    played = subprocess.run([str(BIN / "i24-play"), str(BAG), "--topics",
                             *[image_topic(c) for c in cameras], "--wait-for-subscribers", "30"],
                            capture_output=True, text=True)
    time.sleep(2.0)
    graph.send_signal(signal.SIGINT)
    graph.communicate(timeout=60)
    counts: dict[str, int] = {}
    last: dict[str, dict[str, str]] = {}
    for raw, msg in BagReader(rec).read():
        counts[raw.topic] = counts.get(raw.topic, 0) + 1
        if raw.topic == "/diagnostics":
            for s in msg.status:
                last[s.name] = {kv.key: kv.value for kv in s.values}
    print(f"  {played.stdout.strip()}; recorded {counts.get('/i24/roadway/boxes', 0)} roadway "
          f"box messages and {counts.get('/i24/tracks', 0)} track messages")
    for name in ("roadway_projector", "tracker"):
        drops = {k: v for k, v in last.get(name, {}).items() if k.startswith("dropped")}
        print(f"  {name}: {drops or 'nothing dropped'}")
    result = subprocess.run([str(BIN / "i24-eval"), str(rec), "--truth", str(BAG), "--plots",
                             str(OUT / "graph_plots")], capture_output=True, text=True)
    print("  streamed tracks: " + result.stdout.strip().replace("\n", "\n  "))


def step_evaluate(cal: Calibration) -> None:
    truth = {t.stamp_ns: t for _, t in BagReader(BAG).arrays([TRUTH_TOPIC])}
    stats = ProjectionStats()
    points = []
    per_side: dict[str, MatchCounts] = {}
    for _, boxes in BagReader(BAG).arrays([boxes_topic(c) for c in cal.camera_ids]):
        road = project_image_boxes(boxes, cal, stats)  # once: for the scores and the plot
        points.append(np.column_stack([np.full(len(road), boxes.stamp_ns / 1e9), road.x,
                                       road.direction]))
        for name, counts in match_camera_frame(road, boxes.camera_id, truth[boxes.stamp_ns],
                                               cal).items():
            per_side.setdefault(name, MatchCounts()).add(counts)
    total = MatchCounts()
    print(f"[3/4] simulated detections projected to roadway coordinates with the reference "
          f"calibration ({stats.boxes_in} boxes in, {stats.boxes_out} out, dropped: "
          f"{stats.dropped}); matched to truth at IoU 0.1:")
    print(f"  {'camera-side':<12} {'recall':>7} {'precision':>9} {'|dx| ft':>8} {'|dy| ft':>8}")
    for name in sorted(per_side):
        c = per_side[name]
        total.add(c)
        print(f"  {name:<12} {c.recall:>7.3f} {c.precision:>9.3f} {c.mean_x_err:>8.2f} "
              f"{c.mean_y_err:>8.2f}")
    print(f"  {'all':<12} {total.recall:>7.3f} {total.precision:>9.3f} "
          f"{total.mean_x_err:>8.2f} {total.mean_y_err:>8.2f}")
    _plot(np.concatenate(points), truth, OUT / "time_space.png")
    print(f"  time-space diagram: {OUT / 'time_space.png'}")


def step_track(cal: Calibration) -> None:
    import json

    from i24_msgs_py.bag import BagWriter
    from i24_msgs_py.topics import TRACKS_TOPIC
    from i24_track.batch import roadway_steps, run_tracker
    from i24_track.evaluate import score_tracks
    from i24_track.linking.relink import link_frames
    from i24_track.trackers import TRACKER_NAMES, make_tracker
    from i24_track.trajectories import to_frames

    frames = roadway_steps(BAG, cal)
    n_boxes = sum(len(f) for f in frames)
    truth = [t for _, t in BagReader(BAG).arrays([TRUTH_TOPIC])]
    stamps = [t.stamp_ns for t in truth]
    covered = tuple(json.loads((BAG / "manifest.json").read_text())["covered_x_ft"])
    print(f"[4/4] the six trackers over all {len(cal.camera_ids)} cameras ({n_boxes} boxes in "
          f"{len(frames)} steps), scored against truth on x in {covered} ft:")
    for name in TRACKER_NAMES:
        t0 = time.perf_counter()
        tracker = make_tracker(name, truth=truth)
        trajectories = run_tracker(tracker, frames)
        rate = n_boxes / (time.perf_counter() - t0)
        tracks = to_frames(trajectories, stamps)
        path = OUT / f"tracks_{name}"
        shutil.rmtree(path, ignore_errors=True)
        with BagWriter(path) as writer:
            for frame in tracks:
                writer.write(TRACKS_TOPIC, frame.stamp_ns, frame)
        scores = score_tracks(truth, tracks, covered)   # the seed's protocol, as i24-eval
        print(f"  {name:<14} {scores.row()}  ({rate:,.0f} boxes/s, {len(trajectories)} tracks)")
        if name == "bytetrack_l2":   # and offline, linked and smoothed (i24-track --link)
            linked, result = link_frames(tracks)
            print(f"  {'  + link':<14} {score_tracks(truth, linked, covered).row()}  "
                  f"({len(result.links)} links, {result.trajectories} trajectories)")
        if name == "bytetrack_l2":   # and offline, linked and smoothed (i24-track --link)
            linked, result = link_frames(tracks)
            print(f"  {'  + link':<14} {score_tracks(truth, linked, covered).row()}  "
                  f"({len(result.links)} links, {result.trajectories} trajectories)")


def _plot(points: np.ndarray, truth: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = min(truth) / 1e9
    fig, axes = plt.subplots(1, 2, figsize=(14, 5), sharey=True)
    for ax, d, name in ((axes[0], 1, "EB"), (axes[1], -1, "WB")):
        tt = np.concatenate([np.full((g.direction == d).sum(), s / 1e9 - t0)
                             for s, g in truth.items()])
        tx = np.concatenate([g.x[g.direction == d] for g in truth.values()])
        ax.scatter(tt, tx, s=0.2, c="0.75", label="truth", rasterized=True)
        sel = points[:, 2] == d
        ax.scatter(points[sel, 0] - t0, points[sel, 1], s=0.2, c="tab:blue" if d > 0 else
                   "tab:red", label="detections (projected)", rasterized=True)
        ax.set_title(f"{name}: detections in roadway coordinates")
        ax.set_xlabel("time (s)")
        ax.legend(loc="upper right", markerscale=20)
    axes[0].set_ylabel("roadway x (ft)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    OUT.mkdir(parents=True, exist_ok=True)
    step_generate()
    cal = Calibration.load(BAG / "calibration")
    step_graph(cal.camera_ids)
    step_evaluate(cal)
    step_track(cal)
    print(f"outputs: {BAG} (scenario bag), {OUT} (recording, tracks, plots)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
