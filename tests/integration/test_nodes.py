"""Nodes in-process with parameter overrides: faults are counted, not fatal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray
from i24_msgs_py.convert import to_msg

rclpy = pytest.importorskip("rclpy")
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

pytestmark = pytest.mark.ros


def raw(*msgs: object) -> list[tuple[int, bytes]]:
    """A batch of serialized messages, as the nodes' raw inbox hands it over."""
    return [(0, serialize_message(m)) for m in msgs]


@pytest.fixture
def ros(ros_domain: int):
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_projector_drops_cameras_without_homography(ros: None, tmp_path: Path,
                                                    circle_calibration: Calibration) -> None:
    from i24_msgs_py.nodes.node_tools import ParameterError
    from i24_track.nodes.roadway_projector import RoadwayProjector

    circle_calibration.save(tmp_path / "cal")
    with pytest.raises(ParameterError, match="cameras: P09C09 not in the calibration"):
        RoadwayProjector("projector_bad", parameter_overrides=[
            Parameter("calibration", value=str(tmp_path / "cal")),
            Parameter("cameras", value=["P01C01", "P09C09"])])
    node = RoadwayProjector("projector_test", parameter_overrides=[
        Parameter("calibration", value=str(tmp_path / "cal")),
        Parameter("cameras", value=["P01C01"])])
    try:
        # no homography received yet: everything is dropped and counted
        node.on_batch(raw(to_msg(ImageBoxesArray(stamp_ns=10, camera_id="P01C01",
                                                 corners=np.zeros((2, 8, 2)), classes=[0, 0],
                                                 confidences=[1, 1]))))
        assert node.diag.counts["dropped_no_homography"] == 2
        from i24_msgs_py.arrays import Direction, HomographyRecord

        side = circle_calibration.side("P01C01", 1)
        node.on_homography(to_msg(HomographyRecord("P01C01", Direction.EB, side.h, side.p)))
        corners, _ = circle_calibration.roadway_to_image(
            "P01C01", 1, np.array([2250.0]), np.array([30.0]), np.array([15.0]),
            np.array([6.0]), np.array([5.0]), np.array([1]))
        node.on_batch(raw(to_msg(ImageBoxesArray(stamp_ns=11, camera_id="P01C01",
                                                 corners=corners, classes=[0],
                                                 confidences=[0.9]))))
        assert node.diag.counts["messages_out"] == 1
        bad = to_msg(ImageBoxesArray(stamp_ns=12, camera_id="P01C01"))
        bad.corners.append(1.0)                           # corners not a multiple of 16
        node.on_batch(raw(bad))
        assert node.diag.counts["malformed"] == 1
    finally:
        node.destroy_node()


def test_tracker_counts_late_messages(ros: None) -> None:
    from i24_track.nodes.tracker_node import TrackerNode

    node = TrackerNode("tracker_test", parameter_overrides=[
        Parameter("latency_window_s", value=0.2), Parameter("tracker", value="sort")])
    try:
        def msg(stamp_s: float) -> object:
            return to_msg(RoadwayBoxesArray(stamp_ns=int(stamp_s * 1e9)))

        for t in (1.0, 1.1, 1.5):      # one camera: each stamp is complete on arrival
            node.on_batch(raw(msg(t)))
        assert node.diag.counts["steps"] == 2
        node.on_batch(raw(msg(1.05)))       # older than what was released: late
        assert node.diag.counts["dropped_late"] == 1
        node.flush()
        assert node.diag.counts["steps"] == 3
    finally:
        node.destroy_node()


def test_a_shard_tracker_tracks_its_boxes_only_with_its_ids(ros: None) -> None:
    from i24_msgs_py.arrays import TracksArray
    from i24_msgs_py.cdr import decode_tracks
    from i24_track.nodes.tracker_node import TrackerNode
    from i24_track.shards import ID_BLOCK

    node = TrackerNode("tracker_shard_test", parameter_overrides=[
        Parameter("shard", value="hi:2:eb:0:inf:100"), Parameter("tracker", value="sort")])
    out: list[TracksArray] = []
    node.pub.publish = lambda data: out.append(decode_tracks(data))  # type: ignore[method-assign]
    try:
        assert node.pub.topic_name == "/i24/tracks/shards/hi"
        for k in range(3):     # EB at x -500 (outside), -60 (in the overlap), WB at 50
            node.on_batch(raw(to_msg(RoadwayBoxesArray(
                stamp_ns=k * 100_000_000, x=[-500.0 + 9 * k, -60.0 + 9 * k, 50.0 - 9 * k],
                y=[6.0, 18.0, -6.0], length=[16.0] * 3, width=[6.0] * 3, height=[5.0] * 3,
                direction=[1, 1, -1], classes=[0] * 3, confidences=[0.9] * 3,
                camera_ids=["P01C01"] * 3))))
        node.flush()
        ids = {int(i) for t in out for i in t.ids}
        assert len(out) == 3 and ids == {2 * ID_BLOCK + 1}
        assert all(float(t.y[0]) == pytest.approx(18.0, abs=1.0) for t in out if len(t))
    finally:
        node.destroy_node()


def test_merger_hands_off_per_stamp_and_counts_faults(ros: None) -> None:
    import time

    from i24_msgs_py.arrays import TracksArray
    from i24_msgs_py.cdr import decode_tracks, encode_tracks
    from i24_track.nodes.merger_node import TrackMergerNode
    from i24_track.shards import ID_BLOCK

    node = TrackMergerNode("merger_test", parameter_overrides=[
        Parameter("shards", value=["lo:0:both:-inf:0:800", "hi:1:both:0:inf:800"]),
        Parameter("latency_window_s", value=0.2)])
    out: list[TracksArray] = []
    node.pub.publish = lambda data: out.append(decode_tracks(data))  # type: ignore[method-assign]

    def tracks(stamp: int, track_id: int, centre: float) -> list[tuple[int, bytes]]:
        one = TracksArray(stamp_ns=stamp, ids=[track_id], x=[centre - 8.0], y=[6.0],
                          length=[16.0], width=[6.0], height=[5.0], speed=[90.0],
                          direction=[1], classes=[0], confidences=[1.0], status=[1])
        return [(0, encode_tracks(one))]
    try:
        node.on_batch("lo", tracks(1, 7, -50.0))
        assert out == []                                  # waits for hi's stamp 1
        node.on_batch("hi", tracks(1, ID_BLOCK + 3, -50.0))
        node.on_batch("hi", tracks(2, ID_BLOCK + 3, 5.0))
        node.on_batch("lo", tracks(2, 7, 5.0) + [(0, b"\x00\x01")])
        assert [t.ids.tolist() for t in out] == [[7], [7]]       # hi's track took lo's id
        node.on_batch("lo", tracks(1, 7, -50.0))                 # stamp 1 is out already
        node.on_batch("lo", tracks(3, 7, 15.0))                  # hi's stamp 3 never comes
        node.release(time.monotonic() + 1.0)
        counts = node.diag.counts
        assert (counts["malformed"], counts["dropped_late"], counts["steps_incomplete"],
                counts["steps"], counts["links"]) == (1, 1, 1, 3, 1)
        assert out[-1].ids.tolist() == []                        # lo's track in hi's core
    finally:
        node.destroy_node()


def test_parameter_range_is_declared(ros: None) -> None:
    from i24_track.nodes.tracker_node import TrackerNode

    node = TrackerNode("tracker_desc")
    try:
        desc = node.describe_parameter("latency_window_s")
        assert desc.floating_point_range[0].to_value == 10.0
        assert node.tracker.record is False   # a long-running node keeps no history
    finally:
        node.destroy_node()


def test_tracker_takes_its_config_fields_as_parameters(ros: None) -> None:
    from i24_msgs_py.nodes.node_tools import ParameterError
    from i24_track.nodes.tracker_node import TrackerNode
    from i24_track.trackers import tracker_config

    node = TrackerNode("tracker_config", parameter_overrides=[
        Parameter("tracker", value="sort"), Parameter("config.max_age_s", value=3.5)])
    try:
        assert node.tracker.config == tracker_config("sort", max_age_s=3.5)
        desc = node.describe_parameter("config.min_hits")
        assert desc.integer_range[0].from_value == 1
        assert node.get_parameter("config.min_confidence").value == 0.5   # sort's preset
    finally:
        node.destroy_node()
    with pytest.raises(ParameterError, match="config.nms_iou"):
        TrackerNode("tracker_bad", parameter_overrides=[Parameter("config.nms_iou", value=2.0)])


def test_tracker_steps_unsynchronized_cameras_at_each_box_stamp(ros: None) -> None:
    from i24_track.nodes.tracker_node import TrackerNode

    from ..i24_track.test_steps import position_error, unsynchronized_scene

    messages, x0, speed = unsynchronized_scene(7.0)   # three cameras 0 / 33 / 66 ms apart
    node = TrackerNode("tracker_unsynced", parameter_overrides=[
        Parameter("tracker", value="bytetrack_l2"), Parameter("step_s", value=0.1),
        Parameter("expected_cameras", value=3), Parameter("keep_trajectories", value=True)])
    try:
        for m in messages:
            node.on_batch(raw(to_msg(m)))
        node.flush()
        assert node.diag.counts["steps"] == len(messages) // 3   # one step per 0.1 s
        trajectories = node.tracker.finish()
        assert len(trajectories) == 10
        assert position_error(trajectories, x0, float(speed)) < 0.5
    finally:
        node.destroy_node()


def test_projector_takes_multi_camera_batches_as_their_frames(
        ros: None, tmp_path: Path, circle_calibration: Calibration) -> None:
    from i24_msgs_py.arrays import Direction, HomographyRecord
    from i24_msgs_py.cdr import encode_image_boxes_batch, encode_image_boxes_columns
    from i24_track.nodes.roadway_projector import RoadwayProjector

    circle_calibration.save(tmp_path / "cal")
    node = RoadwayProjector("projector_multi", parameter_overrides=[
        Parameter("calibration", value=str(tmp_path / "cal")),
        Parameter("cameras", value=["P01C01"]),
        Parameter("multi_camera_topics", value=["/i24/boxes_image_batch/test"])])
    try:
        for d in (Direction.EB, Direction.WB):
            side = circle_calibration.side("P01C01", int(d))
            node.on_homography(to_msg(HomographyRecord("P01C01", d, side.h, side.p)))
        corners, _ = circle_calibration.roadway_to_image(
            "P01C01", 1, np.array([2250.0, 2270.0, 2290.0]), np.array([30.0, 42.0, 18.0]),
            np.full(3, 15.0), np.full(3, 6.0), np.full(3, 5.0), np.ones(3))
        classes, conf = np.zeros(3, np.uint8), np.full(3, 0.9, np.float32)
        sent: list[bytes] = []
        node.pub.publish = sent.append            # what the node would put on the wire
        node.on_batch([(0, encode_image_boxes_columns(10, "P01C01", corners[:2], classes[:2],
                                                      conf[:2])),
                       (0, encode_image_boxes_columns(20, "P01C01", corners[2:], classes[2:],
                                                      conf[2:]))])
        singles, sent[:] = list(sent), []
        node.on_multi([(0, encode_image_boxes_batch(30, ["P01C01", "P01C01"],
                                                    np.array([10, 20]), np.array([2, 1]),
                                                    corners, classes, conf))])
        assert sent == singles and len(sent) == 2
        assert node.diag.counts["multi_messages_in"] == 1
    finally:
        node.destroy_node()


@pytest.mark.parametrize(("node", "param", "value"), [
    ("i24_track.nodes.roadway_projector:RoadwayProjector", "batch_max_messages", 0),
    ("i24_calib.nodes.homography_estimator:HomographyEstimator", "window_s", 0.1),
    ("i24_i24v.nodes.video_source:VideoSource", "wait_for_subscribers_s", 4000.0),
    ("i24_redact.nodes.redactor_node:RedactorNode", "margin_px", 99.0),
])
def test_nodes_refuse_out_of_range_parameters_by_name(ros: None, node: str, param: str,
                                                      value: object) -> None:
    import importlib

    from i24_msgs_py.nodes.node_tools import ParameterError

    module, name = node.split(":")
    cls = getattr(importlib.import_module(module), name)
    with pytest.raises(ParameterError, match=f"parameter '{param}' is invalid"):
        cls(f"{name.lower()}_range", parameter_overrides=[Parameter(param, value=value)])


@pytest.mark.parametrize(("module", "settings"), [
    ("i24_track.projector_params", ("ProjectorSettings",)),
    ("i24_calib.server_params", ("ServerSettings",)),
    ("i24_calib.estimator_params", ("EstimatorSettings",)),
    ("i24_detect.detector_params", ("DetectorSettings", "ModelSettings")),
    ("i24_i24v.video_source_params", ("VideoSourceSettings",)),
    ("i24_redact.redactor_params", ("RedactorSettings",)),
    ("i24_track.merger_params", ("MergerNodeSettings", "MergeConfig")),
    ("i24_web.web_params", ("WebSettings",)),
    ("i24_web.foxglove_params", ("FoxgloveSettings",)),
])
def test_parameter_files_load_into_ros_as_the_defaults(ros_domain: int, module: str,
                                                       settings: tuple[str, ...]) -> None:
    """Each written ``config/<node>.param.yaml`` read by ROS, declared with
    ``declare_settings``: the defaults (an empty string list included, declared ``[""]``)."""
    import importlib

    from rcl_interfaces.msg import ParameterType
    from rclpy.context import Context
    from rclpy.node import Node

    from i24_msgs_py.nodes.settings_params import declare_settings

    mod = importlib.import_module(module)
    package = module.split(".")[0]
    path = Path(__file__).resolve().parents[2] / "src" / package / "config" / \
        f"{mod.NODE_NAME}.param.yaml"
    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    try:
        node = Node(mod.NODE_NAME, context=context)
        for name in settings:
            cls = getattr(mod, name)
            assert declare_settings(node, cls) == cls()
        for key in ("cameras", "series", "multi_camera_topics", "shards"):
            if node.has_parameter(key):
                assert node.describe_parameter(key).type == ParameterType.PARAMETER_STRING_ARRAY
                assert node.get_parameter(key).value == [""]
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_string_tuple_fields_are_string_array_parameters(ros: None) -> None:
    from rclpy.node import Node

    from i24_msgs_py.nodes.settings_params import declare_settings
    from i24_track.projector_params import ProjectorSettings

    node = Node("string_tuples", parameter_overrides=[
        Parameter("cameras", value=["P01C01", "", "P01C02"])])
    try:
        got = declare_settings(node, ProjectorSettings)
        assert got.cameras == ("P01C01", "P01C02") and got.multi_camera_topics == ()
        assert node.describe_parameter("cameras").description == "camera ids to subscribe"
    finally:
        node.destroy_node()


def test_homography_server_serves_the_reference_without_series(
        ros: None, tmp_path: Path, circle_calibration: Calibration) -> None:
    from i24_calib.nodes.homography_server import HomographyServer
    from i24_msgs.srv import GetHomography

    circle_calibration.save(tmp_path / "cal")
    node = HomographyServer("server_test", parameter_overrides=[
        Parameter("calibration", value=str(tmp_path / "cal"))])
    try:
        assert node.settings.series == ()
        request = GetHomography.Request(camera_id="P01C01", direction=1)
        assert node.on_request(request, GetHomography.Response()).found
    finally:
        node.destroy_node()


def test_redactor_refuses_a_bad_redactions_file_and_no_cameras(ros: None,
                                                               tmp_path: Path) -> None:
    from i24_msgs_py.errors import ConfigError
    from i24_msgs_py.nodes.node_tools import ParameterError
    from i24_redact.nodes.redactor_node import RedactorNode

    with pytest.raises(ParameterError, match="parameter 'cameras' is required"):
        RedactorNode("redactor_no_cameras")
    (tmp_path / "r.json").write_text('{"format": "i24-redactions", "masks": '
                                     '{"P01C01": [[[0, 0], [1, 1]]]}}')
    with pytest.raises(ConfigError, match=r"r\.json: masks\.P01C01\[0\]: a polygon needs"):
        RedactorNode("redactor_bad_file", parameter_overrides=[
            Parameter("cameras", value=["P01C01"]),
            Parameter("redactions", value=str(tmp_path / "r.json"))])


def test_redactor_waits_for_lookahead_frames_of_boxes(ros: None) -> None:
    """An image goes out once the boxes of its stamp and of ``lookahead_frames`` later
    stamps are in, in stamp order."""
    from i24_redact.nodes.redactor_node import _Camera

    cam = _Camera()
    empty = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
    for stamp in (10, 20, 30):
        cam.images[stamp] = (0.0, None)  # type: ignore[assignment]
    cam.add_boxes(10, empty)
    assert cam.ready(0) == [10] and cam.ready(1) == []
    cam.add_boxes(20, empty)
    assert cam.ready(1) == [10] and cam.ready(2) == []
    cam.add_boxes(30, empty)
    assert cam.ready(2) == [10] and cam.ready(1) == [10, 20]
    del cam.boxes[20]
    assert cam.ready(1) == [10]          # 20's own boxes missing: 30 waits behind it
