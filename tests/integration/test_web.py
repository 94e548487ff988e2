"""i24-web in a real browser: headless Chromium (Debian's chromium and chromedriver) driven by
Selenium, against tracks streamed by i24-play from an offline tracking run of a scenario."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from i24_msgs_py.bag import BagReader
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.cli import main_track

from .browser import free_port, serving

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
SCREENSHOTS = os.environ.get("I24_SCREENSHOTS")       # a folder: keep the screenshots there


@pytest.fixture(scope="module")
def tracks_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("web")
    scenario = load_scenario(duration_s=20.0, road={"poles": 2, "cameras_per_pole": 3,
                                                    "length_ft": 4000.0},
                             traffic={"warmup_s": 60.0, "bottleneck_x_ft": 2600.0,
                                      "bottleneck_start_s": -50.0,
                                      "bottleneck_duration_s": 60.0},
                             render={"enabled": False})
    generate(scenario, 3, root / "bag", progress=False)
    assert main_track([str(root / "bag"), "--tracker", "bytetrack_l2", "--out",
                       str(root / "tracks"), "--quiet"]) == 0
    return root / "tracks"


@pytest.fixture
def web(tracks_bag: Path, ros_domain: int) -> Iterator[int]:
    port = free_port()
    with serving([str(BIN / "i24-web"), "--ros-args", "-p", f"port:={port}"], port):
        yield port


def _tracks_by_stamp(bag: Path) -> dict[str, int]:
    return {f"{t.stamp_ns / 1e9:.3f}": len(t) for _, t in BagReader(bag).arrays(["/i24/tracks"])}


def test_the_page_draws_every_track_of_the_stamp_it_shows(web: int, browser: Any,
                                                          tracks_bag: Path,
                                                          tmp_path: Path) -> None:
    player = subprocess.Popen([str(BIN / "i24-play"), str(tracks_bag), "--topics",
                               "/i24/tracks", "--wait-for-subscribers", "30"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        browser.get(f"http://127.0.0.1:{web}/")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not browser.execute_script(
                "return document.body.dataset.stamp"):
            time.sleep(0.2)
        expected = _tracks_by_stamp(tracks_bag)
        samples = []
        for _ in range(5):       # the stamp shown and the footprints drawn, read together
            stamp, drawn, frames = browser.execute_script(
                "const d = document.body.dataset; return [d.stamp, d.drawn, d.frames];")
            samples.append((stamp, int(drawn), int(frames)))
            time.sleep(0.5)
        assert all(s in expected for s, _, _ in samples), samples
        assert [d for _, d, _ in samples] == [expected[s] for s, _, _ in samples]
        assert max(d for _, d, _ in samples) > 10
        rate = (samples[-1][2] - samples[0][2]) / 2.0
        assert rate >= 5.0, f"{rate} updates/s"
        ts = int(browser.execute_script("return document.getElementById('ts-eb')"
                                        ".dataset.points || 0"))
        assert ts > 0
        assert int(browser.execute_script("return document.body.dataset.nodes")) >= 1  # web
        shot = tmp_path / "web_live.png"
        browser.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
        if SCREENSHOTS:
            Path(SCREENSHOTS).mkdir(parents=True, exist_ok=True)
            shutil.copy(shot, Path(SCREENSHOTS) / shot.name)
    finally:
        player.terminate()
        player.communicate(timeout=30)
    urls = [json.loads(e["message"])["message"].get("params", {}).get("request", {})
            .get("url", "") for e in browser.get_log("performance")]
    network = [u for u in urls if u.startswith(("http:", "https:", "ws:", "wss:"))]
    ours = (f"http://127.0.0.1:{web}/", f"ws://127.0.0.1:{web}/")
    assert len(network) >= 3 and all(u.startswith(ours) for u in network), network


def test_the_server_binds_loopback_and_serves_only_its_files(web: int) -> None:
    page = urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=5)
    assert page.headers["Content-Type"].startswith("text/html")
    assert "://" not in page.read().decode()            # nothing absolute: nothing elsewhere
    js = urllib.request.urlopen(f"http://127.0.0.1:{web}/app.js", timeout=5).read().decode()
    assert js.count("://") == 1 and "ws://${location.host}/ws" in js
    for path in ("/../setup.py", "/static/../web_params.py", "/nothing"):
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{web}{path}", timeout=5)
        assert err.value.code == 404
    addresses = {a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None)
                 if a[0] == socket.AF_INET} - {"127.0.0.1", "127.0.1.1"}
    for address in addresses:
        with socket.socket() as s:
            s.settimeout(1.0)
            assert s.connect_ex((address, web)) != 0, f"reachable on {address}"


def test_the_camera_view_draws_the_frames_boxes_and_the_tracks_projected_back(
        rendered_scenario: tuple[Path, Path], browser: Any, ros_domain: int) -> None:
    from i24_calib.calibration import Calibration
    from i24_web.camera_view import CameraView

    bag, tracks_bag = rendered_scenario
    port = free_port()
    players: list[subprocess.Popen[str]] = []
    with serving([str(BIN / "i24-web"), "--ros-args", "-p", f"port:={port}", "-p",
                  "camera:=P01C01", "-p", f"calibration:={bag / 'calibration'}"], port):
        browser.get(f"http://127.0.0.1:{port}/")
        try:
            players = [subprocess.Popen([str(BIN / "i24-play"), str(b), "--topics", *topics,
                                         "--wait-for-subscribers", "30"],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)
                       for b, topics in ((tracks_bag, ["/i24/tracks"]),
                                         (bag, ["/i24/P01C01/image/compressed",
                                                "/i24/P01C01/boxes_image"]))]
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not browser.execute_script(
                    "return document.getElementById('camera').dataset.tracksStamp"):
                time.sleep(0.2)
            time.sleep(1.0)
            stamp, boxes, drawn, tracks_stamp = browser.execute_script(
                "const d = document.getElementById('camera').dataset;"
                "return [d.stamp, d.boxes, d.tracks, d.tracksStamp];")
        finally:
            for p in players:
                p.terminate()
                p.communicate(timeout=30)
    detected = {f"{b.stamp_ns / 1e9:.3f}": len(b) for _, b in
                BagReader(bag).arrays(["/i24/P01C01/boxes_image"])}
    assert int(boxes) == detected[stamp] > 0                # the frame's own boxes
    tracks = {f"{t.stamp_ns / 1e9:.3f}": t for _, t in BagReader(tracks_bag).arrays(
        ["/i24/tracks"])}
    peer = CameraView("P01C01", Calibration.load(bag / "calibration"))
    peer.add_tracks(tracks[tracks_stamp])
    expected = peer._projected(tracks[tracks_stamp])
    assert tracks_stamp <= stamp and int(drawn) == len(expected["id"]) > 0
