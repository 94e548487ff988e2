"""i24-play -> i24-record across two processes reproduces a bag; CLIs fail cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
N_MESSAGES = 2000
TOPICS = ("/i24/P01C01/boxes_image", "/i24/P01C02/boxes_image")


def _write_source(path: Path) -> list[ImageBoxesArray]:
    rng = np.random.default_rng(3)
    frames = []
    with BagWriter(path) as writer:
        for i in range(N_MESSAGES):
            cam = TOPICS[i % 2].split("/")[2]
            n = 20
            frame = ImageBoxesArray(
                stamp_ns=1_700_000_000_000_000_000 + i * 1_000_000, camera_id=cam,
                corners=rng.random((n, 8, 2)) * 960, classes=rng.integers(0, 8, n),
                confidences=rng.random(n))
            writer.write(TOPICS[i % 2], frame.stamp_ns, frame)
            frames.append(frame)
    return frames


def _run(cmd: list[str], timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=os.environ)


def test_play_into_record_loses_nothing(tmp_path: Path, ros_domain: int) -> None:
    frames = _write_source(tmp_path / "src")
    out = tmp_path / "rec"
    recorder = subprocess.Popen([str(BIN / "i24-record"), "-e", "^/i24/", "-o", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        played = _run([str(BIN / "i24-play"), str(tmp_path / "src"),
                       "--wait-for-subscribers", "20"])
        assert played.returncode == 0, played.stderr
        assert f"published {N_MESSAGES} messages" in played.stdout
        assert "not every topic has a subscriber" not in played.stderr
    finally:
        time.sleep(0.5)
        recorder.send_signal(signal.SIGINT)
        stdout, stderr = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, stderr
    assert f"wrote {N_MESSAGES} messages" in stdout
    got = {topic: [] for topic in TOPICS}
    for topic, data in BagReader(out).arrays():
        got[topic].append(data)
    for k, topic in enumerate(TOPICS):
        assert got[topic] == frames[k::2]  # every message, in order, stamps preserved


def test_sigterm_closes_a_readable_bag(tmp_path: Path, ros_domain: int) -> None:
    _write_source(tmp_path / "src")
    out = tmp_path / "rec"
    recorder = subprocess.Popen([str(BIN / "i24-record"), *TOPICS, "-o", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    player = subprocess.Popen([str(BIN / "i24-play"), str(tmp_path / "src"), "--rate", "0.5",
                               "--wait-for-subscribers", "20"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # mid-run: the bag lasts 2 s of bag time, 4 s at rate 0.5, after discovery
    recorder.send_signal(signal.SIGTERM)
    stdout, stderr = recorder.communicate(timeout=30)
    player.send_signal(signal.SIGINT)
    player.communicate(timeout=30)
    assert recorder.returncode == 0, stderr
    written = int(stdout.split("wrote ")[1].split(" ")[0])
    assert written > 0
    assert len(list(BagReader(out).messages())) == written  # everything received is in it


def test_play_subset_options(tmp_path: Path, ros_domain: int) -> None:
    _write_source(tmp_path / "src")
    result = _run([str(BIN / "i24-play"), str(tmp_path / "src"), "--start", "1.0",
                   "--duration", "0.5", "--topics", TOPICS[0], "--rate", "5"])
    assert result.returncode == 0, result.stderr
    assert "published 251 messages" in result.stdout  # offsets 1.000 .. 1.500 s, every 2 ms


def test_play_starts_at_the_wall_clock_time_given(tmp_path: Path, ros_domain: int) -> None:
    _write_source(tmp_path / "src")
    at = time.time() + 3.0
    result = _run([str(BIN / "i24-play"), str(tmp_path / "src"), "--duration", "0.1",
                   "--topics", TOPICS[0], "--start-at", f"{at:.3f}"])
    assert result.returncode == 0, result.stderr
    assert time.time() >= at + 0.1                      # started no sooner than asked
    assert "warning" not in result.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["i24-play", "/no/such/bag"], "/no/such/bag: no such file or folder"),
    (["i24-play", "{tmp}"], "not a rosbag2 folder"),
    (["i24-play", "{src}", "--rate", "0"], "--rate must be > 0"),
    (["i24-play", "{src}", "--start-at", "-1"], "--start-at must be >= 0"),
    (["i24-play", "{src}", "--topics", "/nope"], "no topic /nope in the bag"),
    (["i24-record", "-o", "{tmp}/x"], "nothing to record"),
    (["i24-record", "-e", "(", "-o", "{tmp}/y"], "--regex"),
])
def test_cli_errors_are_one_line_without_traceback(tmp_path: Path, args: list[str],
                                                   message: str, ros_domain: int) -> None:
    src = tmp_path / "src"
    if "{src}" in " ".join(args):
        with BagWriter(src) as writer:
            writer.write(TOPICS[0], 1, ImageBoxesArray(stamp_ns=1, camera_id="P01C01"))
    empty = tmp_path / "empty"
    empty.mkdir()
    cmd = [str(BIN / args[0])] + [a.format(tmp=empty, src=src) for a in args[1:]]
    result = _run(cmd)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_play_warns_of_a_truncated_bag_and_strict_refuses_it(tmp_path: Path,
                                                             ros_domain: int) -> None:
    _write_source(tmp_path / "src")
    cut = tmp_path / "cut.mcap"
    data = (tmp_path / "src" / "src.mcap").read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    lenient = _run([str(BIN / "i24-play"), str(cut), "--rate", "100"])
    assert lenient.returncode == 0, lenient.stderr
    assert f"i24-play: warning: {cut}: file ends early" in lenient.stderr
    played = int(lenient.stdout.split("published ")[1].split(" ")[0])
    assert 0 < played < N_MESSAGES
    strict = _run([str(BIN / "i24-play"), str(cut), "--strict"])
    assert strict.returncode == 2 and "Traceback" not in strict.stderr
    assert f"i24-play: error: {cut}: the file was not closed" in strict.stderr
    assert "published" not in strict.stdout
