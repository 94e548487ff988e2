"""i24-foxglove against a client of our own: plain ``websockets`` speaking the Foxglove
WebSocket protocol (serverInfo, advertise, subscribe, binary message data), the payloads
decoded with protobuf from the schemas the server advertised."""

from __future__ import annotations

import base64
import json
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from i24_msgs_py.bag import BagReader

from .browser import free_port, serving

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
CAMERA = "P01C01"
websockets_sync = pytest.importorskip("websockets.sync.client")
pytest.importorskip("google.protobuf")


@pytest.fixture
def bridge(ros_domain: int) -> Iterator[int]:
    port = free_port()
    with serving([str(BIN / "i24-foxglove"), "--ros-args", "-p", f"port:={port}", "-p",
                  f"cameras:=[{CAMERA}]"], port):
        yield port


def _message_class(channel: dict[str, Any]) -> Any:
    """The protobuf class of an advertised channel, built from its FileDescriptorSet."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def test_tracks_and_images_arrive_with_their_schemas_and_stamps(
        bridge: int, rendered_scenario: tuple[Path, Path]) -> None:
    bag, tracks_bag = rendered_scenario
    players = [subprocess.Popen([str(BIN / "i24-play"), str(b), "--topics", topic,
                                 "--wait-for-subscribers", "30"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
               for b, topic in ((tracks_bag, "/i24/tracks"),
                                (bag, f"/i24/{CAMERA}/image/compressed"))]
    got: dict[str, list[tuple[int, Any]]] = {"scene": [], "image": []}
    try:
        with websockets_sync.connect(f"ws://127.0.0.1:{bridge}",
                                     subprotocols=["foxglove.sdk.v1"],  # type: ignore
                                     open_timeout=10) as ws:
            channels: dict[str, dict[str, Any]] = {}
            deadline = time.monotonic() + 30
            while len(channels) < 3 and time.monotonic() < deadline:
                msg = ws.recv(timeout=10)
                if isinstance(msg, str):
                    op = json.loads(msg)
                    if op["op"] == "advertise":
                        channels.update({c["topic"]: c for c in op["channels"]})
            scene, image = channels["/i24/tracks"], channels[f"/i24/{CAMERA}/image/compressed"]
            assert (scene["schemaName"], scene["encoding"]) == ("foxglove.SceneUpdate",
                                                                "protobuf")
            assert image["schemaName"] == "foxglove.CompressedImage"
            assert channels["/diagnostics"]["encoding"] == "json"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": scene["id"]}, {"id": 2, "channelId": image["id"]}]}))
            classes = {1: ("scene", _message_class(scene)), 2: ("image", _message_class(image))}
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and min(len(v) for v in got.values()) < 5:
                msg = ws.recv(timeout=10)
                if isinstance(msg, bytes) and msg[0] == 1:       # message data
                    sub, log_time = struct.unpack_from("<IQ", msg, 1)
                    name, cls = classes[sub]
                    got[name].append((log_time, cls.FromString(msg[13:])))
    finally:
        for p in players:
            p.terminate()
            p.communicate(timeout=30)
    tracks = {t.stamp_ns: t for _, t in BagReader(tracks_bag).arrays(["/i24/tracks"])}
    for log_time, update in got["scene"]:
        t = tracks[log_time]                                     # the log time: the stamp
        assert len(update.entities) == len(t)
        assert sorted(int(e.id) for e in update.entities) == sorted(t.ids.tolist())
        assert all(e.frame_id == "roadway" for e in update.entities)
        assert all(e.timestamp.seconds * 10**9 + e.timestamp.nanos == log_time
                   for e in update.entities)
    stamps = {raw.log_time_ns for raw in BagReader(bag).messages(
        [f"/i24/{CAMERA}/image/compressed"])}
    for log_time, frame in got["image"]:
        assert log_time in stamps and frame.format == "jpeg"
        assert frame.timestamp.seconds * 10**9 + frame.timestamp.nanos == log_time
        pixels = cv2.imdecode(np.frombuffer(frame.data, np.uint8), cv2.IMREAD_COLOR)
        assert pixels is not None and pixels.shape[0] > 100
    assert len(got["scene"]) >= 5 and len(got["image"]) >= 5
