"""Track markers encoded from columns equal rosbags' serialization of the same
MarkerArray, byte for byte, and read back with the tracks' values."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.markers import EB_RGBA, MARKER_NAMESPACE, WB_RGBA, encode_track_markers
from i24_msgs_py.typestore import i24_typestore

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"


def _tracks(n: int) -> TracksArray:
    rng = np.random.default_rng(n)
    return TracksArray(
        stamp_ns=1_623_877_200_123_456_789 + n, ids=rng.integers(0, 2**40, n),
        x=rng.uniform(0, 2e4, n), y=rng.uniform(-60, 60, n), length=rng.uniform(10, 60, n),
        width=rng.uniform(5, 9, n), height=rng.uniform(4, 13, n),
        speed=rng.uniform(-90, 90, n), direction=rng.choice([1, -1], n),
        classes=rng.integers(0, 8, n), confidences=rng.random(n), status=rng.integers(0, 3, n))


def _reference(store, tracks: TracksArray) -> bytes:
    t = store.types
    sec, nanosec = divmod(tracks.stamp_ns, 1_000_000_000)

    def marker(k: int | None) -> object:
        m = t["visualization_msgs/msg/Marker"]
        zero = t["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
        header = t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
            frame_id="roadway")
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0))
        scale = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        color = t["std_msgs/msg/ColorRGBA"](r=0.0, g=0.0, b=0.0, a=0.0)
        ident, kind, action = 0, 0, 3
        if k is not None:
            d, length = float(tracks.direction[k]), float(tracks.length[k])
            h = float(tracks.height[k])
            pose = t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](
                    x=float(tracks.x[k]) + 0.5 * d * length, y=float(tracks.y[k]), z=h / 2),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
            scale = t["geometry_msgs/msg/Vector3"](x=length, y=float(tracks.width[k]), z=h)
            rgba = EB_RGBA if d > 0 else WB_RGBA
            color = t["std_msgs/msg/ColorRGBA"](*(np.float32(v) for v in rgba))
            ident, kind, action = int(tracks.ids[k]) % 2**31, 1, 0
        return m(
            header=header, ns=MARKER_NAMESPACE, id=ident, type=kind, action=action, pose=pose,
            scale=scale, color=color,
            lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False, points=[], colors=[], texture_resource="",
            texture=t["sensor_msgs/msg/CompressedImage"](
                header=t["std_msgs/msg/Header"](stamp=zero, frame_id=""), format="",
                data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=t["visualization_msgs/msg/MeshFile"](filename="",
                                                           data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    msg = t[MARKER_ARRAY](markers=[marker(None)] + [marker(k) for k in range(len(tracks))])
    return bytes(store.serialize_cdr(msg, MARKER_ARRAY))


@pytest.mark.parametrize("n", [0, 1, 2, 5])
def test_markers_equal_the_reference_serializer(n: int) -> None:
    store = i24_typestore()
    tracks = _tracks(n)
    got = encode_track_markers(tracks)
    assert got == _reference(store, tracks)
    back = store.deserialize_cdr(got, MARKER_ARRAY).markers
    assert back[0].action == 3 and len(back) == n + 1
    for k, m in enumerate(back[1:]):
        assert m.id == int(tracks.ids[k]) % 2**31 and m.header.frame_id == "roadway"
        assert m.scale.x == pytest.approx(float(tracks.length[k]))
