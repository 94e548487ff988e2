"""Release videos: container timestamps kept exactly, clear errors, and the video source
(``i24-video-source`` and ``i24-play --video``) publishing every frame with its stamp."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from i24_i24v.video import (
    VideoError,
    encode_jpeg,
    merge_videos,
    parse_video_name,
    read_video,
    release_videos,
    video_name,
    video_stamps,
    write_video,
)
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import image_topic

BIN = Path(sys.executable).parent
OFFSET = 1_623_877_200_123_456_789            # ns: epoch-like, below float64 resolution
PTS = [0, 100, 203, 301, 333, 1000, 1001]     # ms: irregular, as a camera that drops frames
# two cameras of a release: (camera, file offset ns, frame pts ms)
CAMERAS = [("P01C01", OFFSET, [0, 100, 203, 301]),
           ("P01C02", OFFSET + 27_000_001, [0, 50, 151, 260, 333])]


def _image(k: int, width: int = 64, height: int = 48) -> np.ndarray:
    """A smooth frame with a square that moves with ``k`` (codecs keep it well)."""
    y, x = np.mgrid[0:height, 0:width]
    image = np.stack([x * 255 // width, y * 255 // height, np.full_like(x, 128)], axis=-1)
    image[10:26, 4 + 6 * k:20 + 6 * k] = (20, 220, 60)
    return image.astype(np.uint8)


def _stamps(pts: list[int], offset: int) -> list[int]:
    return [offset + p * 1_000_000 for p in pts]


def _write_release(folder: Path) -> dict[str, list[int]]:
    """The two cameras' videos in ``folder``; ``{topic: stamps ns}``."""
    folder.mkdir(parents=True, exist_ok=True)
    expected = {}
    for camera, offset, pts in CAMERAS:
        frames = [(p, _image(k)) for k, p in enumerate(pts)]
        assert write_video(folder / video_name(camera, offset), frames) == len(pts)
        expected[image_topic(camera)] = _stamps(pts, offset)
    return expected


# -- names and files ---------------------------------------------------------------------

def test_video_name_round_trips() -> None:
    name = video_name("P01C01", 1_623_877_200_000_000_000)
    assert name == "P01C01_1623877200000000000.mkv"
    assert parse_video_name(Path("/release/video") / name) == ("P01C01", 1_623_877_200_000_000_000)
    assert parse_video_name(f"P40C06_{OFFSET}.mkv") == ("P40C06", OFFSET)


@pytest.mark.parametrize("name", ["P1C01_0.mkv", "P01C01.mkv", "P01C01_12.5.mkv",
                                  "P01C01_-5.mkv", "P01C01_0.mp4", "p01c01_0.mkv",
                                  "P01C01_0.mkv.bak", "camera_0.mkv"])
def test_bad_video_names_are_refused(name: str) -> None:
    with pytest.raises(VideoError, match=re.escape(name)):
        parse_video_name(name)


def test_video_name_refuses_bad_parts() -> None:
    with pytest.raises(VideoError, match="PXXCXX"):
        video_name("cam1", 0)
    with pytest.raises(VideoError, match="non-negative"):
        video_name("P01C01", -1)


# -- write / read ------------------------------------------------------------------------

@pytest.mark.parametrize(("codec", "max_mean_error"), [("libx264", 3.0), ("ffv1", 0.0),
                                                       ("mjpeg", 3.0)])
def test_irregular_timestamps_and_images_round_trip(tmp_path: Path, codec: str,
                                                    max_mean_error: float) -> None:
    path = tmp_path / video_name("P03C02", OFFSET)
    images = [_image(k, 160, 90) for k in range(len(PTS))]
    assert write_video(path, zip(PTS, images, strict=True), codec=codec) == len(PTS)
    frames = list(read_video(path))
    assert [f.pts_ms for f in frames] == PTS                      # 203 stays 203, 1001 1001
    assert [f.stamp_ns for f in frames] == _stamps(PTS, OFFSET)   # integer ns, exact
    for frame, image in zip(frames, images, strict=True):
        assert frame.image.shape == (90, 160, 3) and frame.image.dtype == np.uint8
        assert np.abs(frame.image.astype(int) - image).mean() <= max_mean_error
    assert video_stamps(path).tolist() == _stamps(PTS, OFFSET)    # packets only, same stamps


def test_container_holds_millisecond_timestamps(tmp_path: Path) -> None:
    """What another tool reads from the file: pts x time base, not frame count / fps."""
    path = tmp_path / video_name("P01C01", 0)
    write_video(path, [(p, _image(0)) for p in PTS], fps=30.0)
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        seconds = sorted(p.pts * stream.time_base for p in container.demux(stream) if p.size)
    assert seconds == [Fraction(p, 1000) for p in PTS]


def test_offset_override_and_video_stamps_without_a_release_name(tmp_path: Path) -> None:
    path = tmp_path / "clip.mkv"
    write_video(path, [(p, _image(0)) for p in (0, 40, 90)])
    assert [f.stamp_ns for f in read_video(path, offset_ns=5)] == [5, 40_000_005, 90_000_005]
    assert video_stamps(path, offset_ns=0).tolist() == [0, 40_000_000, 90_000_000]
    with pytest.raises(VideoError, match="clip.mkv: not a release video name"):
        next(read_video(path))


def test_merge_plays_cameras_in_stamp_order(tmp_path: Path) -> None:
    expected = _write_release(tmp_path)
    merged = list(merge_videos(release_videos(tmp_path)))
    stamps = [f.stamp_ns for _, f in merged]
    assert stamps == sorted(stamps)
    for camera, _, _ in CAMERAS:
        assert [f.stamp_ns for c, f in merged if c == camera] == expected[image_topic(camera)]


def test_release_videos_sorts_and_filters(tmp_path: Path) -> None:
    _write_release(tmp_path)
    (tmp_path / "notes.txt").write_text("not a video")
    names = [p.name for p in release_videos(tmp_path)]
    assert names == [video_name(c, o) for c, o, _ in CAMERAS]
    assert [p.name for p in release_videos(tmp_path, ["P01C02"])] == names[1:]
    with pytest.raises(VideoError, match="no video for camera P09C09"):
        release_videos(tmp_path, ["P01C01", "P09C09"])


# -- bad inputs: VideoError naming the file ---------------------------------------------

def test_missing_and_empty_folders(tmp_path: Path) -> None:
    missing = tmp_path / "video"
    with pytest.raises(VideoError, match=re.escape(f"{missing}: no such video folder")):
        release_videos(missing)
    with pytest.raises(VideoError, match=re.escape(f"{tmp_path}: no PXXCXX")):
        release_videos(tmp_path)
    (tmp_path / "P01C01 copy.mkv").write_bytes(b"")
    with pytest.raises(VideoError, match="P01C01 copy.mkv: not a release video name"):
        release_videos(tmp_path)


def test_a_text_file_named_mkv(tmp_path: Path) -> None:
    path = tmp_path / video_name("P01C01", 0)
    path.write_text("this is not a video\n")
    for read in (lambda: next(read_video(path)), lambda: video_stamps(path)):
        with pytest.raises(VideoError, match=f"{path.name}: not a readable video file"):
            read()


def test_a_file_without_a_video_stream(tmp_path: Path) -> None:
    path = tmp_path / video_name("P01C01", 0)
    with av.open(str(path), "w", format="matroska") as container:
        stream = container.add_stream("flac", rate=8000)
        frame = av.AudioFrame.from_ndarray(np.zeros((1, 800), np.int16), format="s16",
                                           layout="mono")
        frame.sample_rate, frame.pts = 8000, 0
        container.mux(stream.encode(frame))
        container.mux(stream.encode(None))
    with pytest.raises(VideoError, match=f"{path.name}: the file holds no video stream"):
        next(read_video(path))


def test_frames_without_timestamps(tmp_path: Path) -> None:
    """A raw H.264 stream (here named .mkv) carries no pts: refused, not numbered by fps."""
    path = tmp_path / video_name("P01C01", 0)
    with av.open(str(path), "w", format="h264") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        for k in range(3):
            frame = av.VideoFrame.from_ndarray(_image(k), format="bgr24")
            frame.pts = k
            container.mux(stream.encode(frame))
        container.mux(stream.encode(None))
    for read in (lambda: list(read_video(path)), lambda: video_stamps(path)):
        with pytest.raises(VideoError, match=f"{path.name}: a frame carries no timestamp"):
            read()


@pytest.mark.parametrize(("frames", "message"), [
    ([(0, "img"), (100, "img"), (100, "img")], "frame 2: pts 100 ms does not increase"),
    ([(0, "img"), (203, "img"), (200, "img")], "frame 2: pts 200 ms does not increase"),
    ([(-1, "img")], "frame 0: pts -1 ms is negative"),
    ([(0.5, "img")], "pts 0.5 is not an integer"),
    ([(0, "img"), (1, "small")], "frame 1: image size 32x24 differs"),
    ([(0, "odd")], "needs an even width and height, got 63x47"),
    ([(0, "gray")], "expected an H x W x 3 uint8 BGR image"),
    ([], "no frames to write"),
])
def test_write_refuses_bad_frames(tmp_path: Path, frames: list, message: str) -> None:
    images = {"img": _image(0), "small": _image(0, 32, 24), "odd": _image(0, 63, 47),
              "gray": np.zeros((48, 64), np.uint8)}
    path = tmp_path / video_name("P01C01", 0)
    with pytest.raises(VideoError, match=f"{re.escape(path.name)}: .*{re.escape(message)}"):
        write_video(path, [(p, images[i]) for p, i in frames])
    assert not path.exists()  # no half-written file is left behind


def test_write_refuses_an_unknown_codec(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match="'nope' is not a video encoder"):
        write_video(tmp_path / "x.mkv", [(0, _image(0))], codec="nope")


def test_encode_jpeg() -> None:
    image = _image(2)
    decoded = cv2.imdecode(np.frombuffer(encode_jpeg(image, 95), np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == image.shape
    assert np.abs(decoded.astype(int) - image).mean() < 3.0
    with pytest.raises(VideoError, match="1 .. 100"):
        encode_jpeg(image, 0)


# -- the node in-process -----------------------------------------------------------------

@pytest.fixture
def ros(ros_domain: int):
    rclpy = pytest.importorskip("rclpy")
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _spin_until_finished(node, timeout_s: float = 120.0) -> None:
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + timeout_s
    while not node.finished and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)
    assert node.finished


@pytest.mark.ros
@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_node_keeps_the_container_timing(ros: None, tmp_path: Path, rate: float) -> None:
    """Each frame goes out no earlier than its stamp says (scaled by ``rate``)."""
    from rclpy.parameter import Parameter

    from i24_i24v.nodes.video_source import VideoSource

    expected = _write_release(tmp_path)
    node = VideoSource("video_source_timing", parameter_overrides=[
        Parameter("video_dir", value=str(tmp_path)), Parameter("rate", value=rate)])
    sent: list[tuple[float, str]] = []
    for topic, pub in node.pubs.items():
        pub.publish = lambda data, t=topic: sent.append((time.monotonic(), t))
    try:
        _spin_until_finished(node)
    finally:
        node.destroy_node()
    merged = sorted((s, topic) for topic, stamps in expected.items() for s in stamps)
    assert [topic for _, topic in sent] == [topic for _, topic in merged]  # stamp order
    assert node.diag.counts["frames_out"] == len(merged)
    stamps = [s for s, _ in merged]
    wall = np.array([t for t, _ in sent]) - sent[0][0]
    assert np.all(wall >= (np.array(stamps) - stamps[0]) / 1e9 / rate - 0.005)


@pytest.mark.ros
def test_node_refuses_bad_parameters(ros: None, tmp_path: Path) -> None:
    from rclpy.parameter import Parameter

    from i24_i24v.nodes.video_source import VideoSource
    from i24_msgs_py.nodes.node_tools import ParameterError

    _write_release(tmp_path)
    folder = Parameter("video_dir", value=str(tmp_path))
    for overrides, message in [([folder, Parameter("rate", value=-1.0)], "'rate' is invalid"),
                               ([folder, Parameter("jpeg_quality", value=101)],
                                "'jpeg_quality' is invalid"),
                               ([], "'video_dir' is required")]:
        with pytest.raises(ParameterError, match=message):
            VideoSource("video_source_bad", parameter_overrides=overrides)
    with pytest.raises(VideoError, match="no video for camera P09C09"):
        VideoSource("video_source_cam", parameter_overrides=[
            folder, Parameter("cameras", value=["P09C09"])])


# -- across processes: i24-video-source / i24-play --video -> i24-record ----------------

def _record_while(cmd: list[str], out: Path) -> subprocess.CompletedProcess[str]:
    """Run ``cmd`` (which waits for subscribers itself) while ``i24-record`` records."""
    recorder = subprocess.Popen([str(BIN / "i24-record"), "-e", "^/i24/", "-o", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=180,
                                env=os.environ)
    finally:
        recorder.send_signal(signal.SIGINT)
        stdout, stderr = recorder.communicate(timeout=60)
    assert recorder.returncode == 0, stderr
    assert result.returncode == 0, result.stderr
    return result


def _check_bag(out: Path, expected: dict[str, list[int]]) -> None:
    got: dict[str, list[int]] = {topic: [] for topic in expected}
    for raw, msg in BagReader(out).read():
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        got[raw.topic].append(stamp)
        assert raw.msgtype == "sensor_msgs/msg/CompressedImage"
        assert msg.format == "jpeg"
        assert image_topic(msg.header.frame_id) == raw.topic
        image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        k = expected[raw.topic].index(stamp)
        assert np.abs(image.astype(int) - _image(k)).mean() < 6.0  # H.264 then JPEG
    assert got == expected   # every frame, in order, with the exact container stamps


@pytest.mark.ros
def test_video_source_publishes_every_frame(tmp_path: Path, ros_domain: int) -> None:
    expected = _write_release(tmp_path / "video")
    result = _record_while([str(BIN / "i24-video-source"), "--ros-args",
                            "-p", f"video_dir:={tmp_path / 'video'}", "-p", "rate:=0.0",
                            "-p", "wait_for_subscribers_s:=120.0"], tmp_path / "rec")
    assert "not every topic has a subscriber" not in result.stderr
    _check_bag(tmp_path / "rec", expected)


@pytest.mark.ros
def test_play_video_publishes_every_frame(tmp_path: Path, ros_domain: int) -> None:
    expected = _write_release(tmp_path / "video")
    result = _record_while([str(BIN / "i24-play"), "--video", str(tmp_path / "video"),
                            "--rate", "4", "--wait-for-subscribers", "120"], tmp_path / "rec")
    assert "published 9 messages" in result.stdout
    assert "not every topic has a subscriber" not in result.stderr
    _check_bag(tmp_path / "rec", expected)


@pytest.mark.ros
def test_play_video_selects_cameras_by_topic(tmp_path: Path, ros_domain: int) -> None:
    _write_release(tmp_path / "video")
    result = subprocess.run([str(BIN / "i24-play"), "--video", str(tmp_path / "video"),
                             "--rate", "10", "--topics", image_topic("P01C02")],
                            capture_output=True, text=True, timeout=120, env=os.environ)
    assert result.returncode == 0, result.stderr
    assert "published 5 messages" in result.stdout


@pytest.mark.ros
@pytest.mark.parametrize(("args", "message"), [
    (["i24-video-source", "--ros-args", "-p", "video_dir:={video}", "-p", "rate:=-2.0"],
     "'rate' is invalid"),
    (["i24-video-source", "--ros-args", "-p", "video_dir:={tmp}/nope"], "no such video folder"),
    (["i24-video-source", "--ros-args", "-p", "video_dir:={bad}"],
     "P01C01_0.mkv: not a readable video file"),
    (["i24-play", "--video", "{tmp}/nope"], "nope: no such video folder"),
    (["i24-play", "--video", "{bad}"], "P01C01_0.mkv: not a readable video file"),
    (["i24-play", "--video", "{video}", "--topics", "/i24/P09C09/image/compressed"],
     "no topic /i24/P09C09/image/compressed"),
    (["i24-play"], "give either a BAG or --video DIR"),
])
def test_cli_errors_are_one_line(tmp_path: Path, ros_domain: int, args: list[str],
                                 message: str) -> None:
    _write_release(tmp_path / "video")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "P01C01_0.mkv").write_text("not a video")
    cmd = [str(BIN / args[0])] + [a.format(tmp=tmp_path, video=tmp_path / "video",
                                           bad=tmp_path / "bad") for a in args[1:]]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=os.environ)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.stderr
