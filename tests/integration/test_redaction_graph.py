"""Redaction on the topics: the player masks at the source, the redactor node covers the
plates, the recorder keeps only redacted images (separate processes, own ROS_DOMAIN_ID)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from i24_msgs_py.bag import BagReader
from i24_msgs_py.nodes.node_tools import wait_for_subscriptions
from i24_msgs_py.topics import image_topic, redacted_image_topic
from i24_redact.legibility import score_plates
from i24_redact.polygons import CameraRedactions, RedactionPlan, write_redactions

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
CAMERAS = ["P01C01", "P02C01"]
HOUSE = np.array([[1400, 100], [1900, 100], [1900, 400], [1400, 400]], float)


@pytest.fixture(scope="module")
def privacy_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import yaml

    from i24_sim.generate import generate
    from i24_sim.scenario import load_scenario

    data = yaml.safe_load((REPO / "scenarios" / "privacy.yaml").read_text())
    data["duration_s"], data["road"]["cameras_per_pole"] = 2.0, 1
    data["render"]["house_camera"] = ""
    bag = tmp_path_factory.mktemp("privacy_graph") / "bag"
    generate(load_scenario(**data), 0, bag, progress=False)
    return bag


def _frames(bag: Path, topic: str) -> list[np.ndarray]:
    return [cv2.imdecode(np.asarray(m.data, np.uint8), cv2.IMREAD_COLOR)
            for _, m in BagReader(bag).read([topic])]


def _wait_recorded(out: Path, n: int, timeout_s: float) -> None:
    """Until the recorder's bag (read while it is written) holds ``n`` redacted frames."""
    topics = [redacted_image_topic(c) for c in CAMERAS]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if (out.exists() and any(out.glob("*.mcap"))
                and sum(1 for _ in BagReader(out).messages(topics)) >= n):
            return
        time.sleep(0.5)
    diag = {s.name: {kv.key: kv.value for kv in s.values}
            for _, d in BagReader(out).read(["/diagnostics"]) for s in d.status}
    raise AssertionError(f"fewer than {n} redacted frames recorded in {timeout_s} s; "
                         f"/diagnostics: {diag}")


def _stop(proc: subprocess.Popen[str]) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def test_recorded_and_published_frames_are_redacted(privacy_bag: Path, tmp_path: Path,
                                                    ros_domain: int) -> None:
    plan = RedactionPlan({"P01C01": CameraRedactions(masks=(HOUSE,))})
    write_redactions(plan, tmp_path / "redactions.json")
    out, raw_out = tmp_path / "redacted", tmp_path / "published_raw"
    graph = subprocess.Popen(
        [str(BIN / "i24-launch"), str(REPO / "launch" / "redact.launch.yaml"),
         f"bag:={privacy_bag}", f"out:={out}", f"camera:=[{','.join(CAMERAS)}]",
         f"redactions:={tmp_path / 'redactions.json'}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ)
    watcher = None
    try:
        assert wait_for_subscriptions([redacted_image_topic(c) for c in CAMERAS])
        # each camera's images: its detector and the redactor, then the watcher below
        assert wait_for_subscriptions(list(map(image_topic, CAMERAS)), subscribers=2,
                                      publishers=0, settle_s=0.0)
        # what the source publishes, recorded beside: no unmasked pixel may reach the topic
        watcher = subprocess.Popen([str(BIN / "i24-record"), *map(image_topic, CAMERAS),
                                    "-o", str(raw_out)], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, env=os.environ)
        assert wait_for_subscriptions(list(map(image_topic, CAMERAS)), subscribers=3,
                                      publishers=0)
        played = subprocess.run(
            [str(BIN / "i24-play"), str(privacy_bag), "--redactions",
             str(tmp_path / "redactions.json"), "--topics", *map(image_topic, CAMERAS),
             "--wait-for-subscribers", "30", "--subscribers", "3"], capture_output=True,
            text=True, timeout=180)
        assert played.returncode == 0, played.stderr
        _wait_recorded(out, 2 * 20, 60.0)   # the last frames wait boxes_wait_s for a later one
        time.sleep(1.5)                     # one more /diagnostics after the last frame
    finally:
        code, err = _stop(graph)
        watch_code, watch_err = _stop(watcher) if watcher is not None else (-1, "not started")
    assert code == 0, err
    assert watch_code == 0, watch_err
    recorded = BagReader(out).topics()
    assert not any(t.endswith("/image/compressed") for t in recorded)   # raw never recorded
    house = np.zeros((1080, 1920), np.uint8)
    cv2.fillPoly(house, [HOUSE.astype(np.int32)], 1)
    for bag, topic in ((out, redacted_image_topic("P01C01")), (raw_out, image_topic("P01C01"))):
        frames = _frames(bag, topic)
        assert len(frames) == 20, (bag, topic)                          # none lost
        assert all(f[house.astype(bool)].max() == 0 for f in frames)    # exactly 0, always
    score = score_plates(privacy_bag, out, redacted_image_topic)
    assert score.legible >= 300 and score.redacted_fraction >= 0.97, score
    diagnostics = {kv.key: kv.value for _, d in BagReader(out).read(["/diagnostics"])
                   for s in d.status if s.name == "redactor" for kv in s.values}
    assert int(diagnostics["images_out"]) == 40 and int(diagnostics["plates"]) > 0
