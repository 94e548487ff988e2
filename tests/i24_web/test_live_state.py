"""The live page's data and its server, without ROS: frames, history, HTTP and WebSocket."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import numpy as np
import pytest
from websockets.sync.client import connect

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_web.live_state import LiveState
from i24_web.server import LiveServer


def _tracks(stamp_s: float, n: int) -> TracksArray:
    return TracksArray(stamp_ns=int(stamp_s * 1e9), ids=np.arange(1, n + 1), x=np.arange(n) * 50.0,
                       y=np.full(n, 18.0), length=np.full(n, 16.0), width=np.full(n, 6.0),
                       height=np.full(n, 5.0), speed=np.full(n, 88.0), direction=np.ones(n),
                       classes=np.zeros(n), confidences=np.ones(n), status=np.ones(n))


def test_frames_carry_the_newest_tracks_and_each_history_point_once() -> None:
    state = LiveState(history_s=2.0, history_every_s=0.5)
    for k in range(10):                       # 10 Hz for 1 s: points at 0, 0.5 s
        state.add_tracks(_tracks(k / 10, 3))
    frame = state.frame()
    assert frame["tracks"]["n"] == 3 and frame["tracks"]["stamp"] == pytest.approx(0.9)
    assert frame["tracks"]["x"] == [0.0, 50.0, 100.0] and frame["tracks_in"] == 10
    assert [p["t"] for p in frame["points"]] == [0.0, 0.5]
    assert frame["points"][0]["x"] == [8.0, 58.0, 108.0]       # centres: x + l / 2 (EB)
    assert state.frame()["points"] == []                         # sent once
    for k in range(10, 40):                                      # to 3.9 s: history 2 s
        state.add_tracks(_tracks(k / 10, 3))
    assert [p["t"] for p in state.history()["points"]] == [2.0, 2.5, 3.0, 3.5]
    assert [p["t"] for p in state.frame()["points"]] == [2.0, 2.5, 3.0, 3.5]


def test_health_and_homography_sources() -> None:
    state = LiveState()
    state.add_diagnostics("tracker", {"steps": "3", "dropped_late": "0"})
    state.add_homography("P01C01_EB", 2)
    frame = state.frame()
    assert frame["health"] == {"tracker": {"steps": "3", "dropped_late": "0"}}
    assert frame["homographies"] == {"P01C01_EB": "dynamic"} and frame["tracks"] is None


def test_the_server_sends_the_history_then_frames_and_serves_only_its_files() -> None:
    state = LiveState()
    state.add_tracks(_tracks(1.0, 2))
    server = LiveServer(state, port=0, rate_hz=20.0).start()
    try:
        base = f"http://127.0.0.1:{server.port}"
        html = urllib.request.urlopen(base + "/", timeout=5).read().decode()
        assert '<canvas id="road"' in html and '<script src="app.js">' in html
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(base + "/../server.py", timeout=5)
        with connect(f"ws://127.0.0.1:{server.port}/ws", open_timeout=5) as ws:
            first = json.loads(ws.recv(timeout=5))
            assert first["type"] == "history" and len(first["points"]) == 1
            frame = json.loads(ws.recv(timeout=5))
            assert frame["type"] == "frame" and frame["tracks"]["id"] == [1, 2]
            assert frame["clients"] == 1
    finally:
        server.stop()


def test_a_port_in_use_is_a_clear_error() -> None:
    first = LiveServer(LiveState(), port=0).start()
    try:
        with pytest.raises(I24Error, match=f"cannot serve on 127.0.0.1:{first.port}"):
            LiveServer(LiveState(), port=first.port).start()
    finally:
        first.stop()


def test_the_server_thread_alone_runs_at_the_niceness_asked() -> None:
    import os
    import threading

    own = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    server = LiveServer(LiveState(), port=0, nice=min(own + 7, 19)).start()
    try:
        thread = next(t for t in threading.enumerate() if t.name == "i24-web")
        assert thread.native_id is not None
        assert os.getpriority(os.PRIO_PROCESS, thread.native_id) == min(own + 7, 19)
        assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == own
    finally:
        server.stop()
