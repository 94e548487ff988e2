"""The streaming graph end to end: separate processes, own ROS_DOMAIN_ID, loopback only."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from i24_calib.calibration import Calibration
from i24_msgs_py.bag import BagReader
from i24_msgs_py.nodes.node_tools import wait_for_subscriptions
from i24_msgs_py.topics import image_topic
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps
from i24_track.evaluate import evaluate_tracks, roadway_sequence
from i24_track.trackers import make_tracker

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
CAMERAS = ["P01C01", "P01C02", "P02C01", "P02C02"]
FRAMES = 60


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = load_scenario(duration_s=FRAMES / 10, road={"poles": 2, "cameras_per_pole": 2,
                                                           "length_ft": 4000.0},
                             traffic={"warmup_s": 60.0, "bottleneck_x_ft": 2600.0,
                                      "bottleneck_start_s": -50.0,
                                      "bottleneck_duration_s": 60.0})
    path = tmp_path_factory.mktemp("graph") / "sample"
    generate(scenario, 5, path, progress=False)
    return path


def _launch(bag: Path, out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(BIN / "i24-launch"), str(REPO / "launch" / "graph.launch.yaml"), f"bag:={bag}",
         f"out:={out}", f"camera:=[{','.join(CAMERAS)}]", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ)


RECORDED = ("/i24/tracks", "/i24/roadway/boxes", *(f"/i24/{c}/boxes_image" for c in CAMERAS))


def _wait_up(proc: subprocess.Popen[str], timeout: float = 90.0,
             recorded: tuple[str, ...] = RECORDED) -> None:
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "nodes up" in line:
            assert wait_for_subscriptions(recorded)  # the recorder is matched
            return
        if proc.poll() is not None:
            raise AssertionError(f"launcher exited: {proc.stderr.read() if proc.stderr else ''}")
    raise AssertionError("graph not up in time")


def _play(bag: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "i24-play"), str(bag), "--topics",
                           *[image_topic(c) for c in CAMERAS], "--wait-for-subscribers", "20",
                           *extra], capture_output=True, text=True, timeout=120)


def _stop(proc: subprocess.Popen[str]) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def test_streaming_equals_batch_and_nothing_is_dropped(sample_bag: Path, tmp_path: Path,
                                                       ros_domain: int) -> None:
    out = tmp_path / "tracks"
    graph = _launch(sample_bag, out)
    try:
        _wait_up(graph)
        played = _play(sample_bag)
        assert played.returncode == 0, played.stderr
        time.sleep(2.0)  # the tracker releases its window after 0.3 s without boxes
    finally:
        code, err = _stop(graph)
    assert code == 0, err
    reader = BagReader(out)
    stream = [t for _, t in reader.arrays(["/i24/tracks"])]
    road = [b for _, b in reader.arrays(["/i24/roadway/boxes"])]
    assert len(road) == FRAMES * len(CAMERAS)           # nothing dropped at 1x real time
    assert len(stream) == FRAMES
    cal = Calibration.load(sample_bag / "calibration")
    frames = roadway_steps(sample_bag, cal)
    assert sum(len(b) for b in road) == sum(len(f) for f in frames)
    tracker = make_tracker("bytetrack_l2")
    batch = [tracker.update(f) for f in frames]
    truth = [t for _, t in BagReader(sample_bag).arrays(["/i24/truth/tracks"])]
    covered = tuple(json.loads((sample_bag / "manifest.json").read_text())["covered_x_ft"])
    s = evaluate_tracks(roadway_sequence(truth, stream, covered))      # type: ignore[arg-type]
    b = evaluate_tracks(roadway_sequence(truth, batch, covered))       # type: ignore[arg-type]
    assert abs(s.hota - b.hota) <= 0.01 and s.hota > 0.3
    diagnostics = [d for _, d in reader.read(["/diagnostics"])]
    assert diagnostics  # every node reports at 1 Hz


def test_sigint_mid_run_leaves_a_readable_bag(sample_bag: Path, tmp_path: Path,
                                              ros_domain: int) -> None:
    out = tmp_path / "tracks"
    graph = _launch(sample_bag, out)
    try:
        _wait_up(graph)
        player = subprocess.Popen([str(BIN / "i24-play"), str(sample_bag), "--topics",
                                   *[image_topic(c) for c in CAMERAS], "--rate", "0.5",
                                   "--wait-for-subscribers", "20"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(6.0)
    finally:
        code, err = _stop(graph)
        player.kill()
    assert code == 0, err
    tracks = list(BagReader(out).arrays(["/i24/tracks"]))
    assert 0 < len(tracks) < FRAMES


def test_compose_runs_the_graph_in_one_process(sample_bag: Path, tmp_path: Path,
                                               ros_domain: int) -> None:
    out = tmp_path / "tracks"
    graph = _launch(sample_bag, out, "--compose")
    assert graph.stdout is not None
    line = graph.stdout.readline()
    assert "7 nodes up in-process, 1 processes" in line
    try:
        time.sleep(8.0)  # discovery in one process
        assert _play(sample_bag).returncode == 0
        time.sleep(2.0)
    finally:
        code, err = _stop(graph)
    assert code == 0, err
    assert len(list(BagReader(out).arrays(["/i24/tracks"]))) == FRAMES


def test_respawn_restarts_a_dead_node(tmp_path: Path, ros_domain: int) -> None:
    launch = tmp_path / "respawn.launch.yaml"
    launch.write_text("launch:\n  - node:\n      exec: i24-tracker\n      name: tracker_r\n"
                      "      respawn: true\n      respawn_delay: 0.2\n")
    graph = subprocess.Popen([str(BIN / "i24-launch"), str(launch)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=os.environ)
    try:
        _wait_up(graph, recorded=())
        subprocess.run(["pkill", "-KILL", "-f", "__node:=tracker_r"], check=False)
        time.sleep(3.0)
        assert graph.poll() is None  # still running: the node came back
    finally:
        code, err = _stop(graph)
    assert code == 0
    assert "node tracker_r exited (-9); respawning" in err


def test_a_dead_node_is_reported(sample_bag: Path, tmp_path: Path, ros_domain: int) -> None:
    graph = _launch(sample_bag, tmp_path / "tracks")
    try:
        _wait_up(graph)
        subprocess.run(["pkill", "-KILL", "-f", "__node:=detector_P01C02"], check=False)
        graph.wait(timeout=30)
    finally:
        if graph.poll() is None:
            _stop(graph)
    assert graph.returncode == 2
    assert "node detector_P01C02 died" in graph.stderr.read()  # type: ignore[union-attr]


@pytest.mark.parametrize(("exe", "params", "message"), [
    ("i24-tracker", ["latency_window_s:=20.0"], "'latency_window_s' is invalid (valid range"),
    ("i24-tracker", ["tracker:=deepsort"], "'tracker' = 'deepsort' is not one of"),
    ("i24-detector", ["camera_id:=P01C01", "mode:=model", "threads:=0"],
     "'threads' is invalid (valid range"),
    ("i24-detector", ["camera_id:=P01C01"], "'detections_bag' is required in replay mode"),
    ("i24-roadway-projector", [], "parameter 'calibration' is required"),
    ("i24-tracker", ["shard:=lo:0:north:-inf:5:800"], "direction 'north' is not eb, wb or both"),
    ("i24-track-merger", [], "parameter 'shards' is required"),
    ("i24-track-merger", ["shards:=['a:0:both:-inf:5:800']"],
     "'a' ends at x = 5.0 ft; the last must end at +inf"),
])
def test_invalid_parameters_are_refused_at_start(exe: str, params: list[str], message: str,
                                                 ros_domain: int) -> None:
    cmd = [str(BIN / exe), "--ros-args", *[a for p in params for a in ("-p", p)]]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
