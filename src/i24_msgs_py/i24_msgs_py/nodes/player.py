"""The player node of ``i24-play``: a bag's (or a video folder's) messages with their timing.

Messages go out as the raw CDR bytes stored in the bag, in file order, each at its recorded
log time scaled by the rate; optionally the bag time on ``/clock``.  :class:`VideoFolder` reads
an I24V release's ``video/`` folder like a bag of its cameras'
``/i24/<cam>/image/compressed`` topics.
"""

from __future__ import annotations

import array
import time
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CompressedImage

from i24_msgs_py.bag import BagReader, RawMessage
from i24_msgs_py.convert import RCLPY
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.ros_types import message_class
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC, camera_of_topic, image_topic

__all__ = ["MaskedBag", "PlayOptions", "Player", "VideoFolder"]

_NS = 1_000_000_000
_LATCHED_TOPICS = {HOMOGRAPHY_TOPIC}
_IMAGE_TYPE = "sensor_msgs/msg/CompressedImage"


@dataclass(frozen=True)
class PlayOptions:
    """What to play and how fast.

    Attributes:
        rate: playback speed factor (> 0); 1 = original timing.
        start_offset: seconds after the first message to start at (>= 0).
        duration: seconds of bag time to play (0 = to the end).
        loop: start over at the end.
        clock_hz: publish ``/clock`` at this rate (0 = not at all).
        topics: only these topics (empty = all).
        wait_for_subscribers: before playing, wait up to this many seconds until every topic
            has ``subscribers`` matched subscribers (0 = do not wait).
        subscribers: how many (a topic several nodes take: a detector, the redactor, ...).
        start_at: wall-clock time (s since the epoch) to start at, after the wait for
            subscribers (0 = at once): players of several hosts start together, as the
            instrument's clock-synchronized cameras do.
    """

    rate: float = 1.0
    start_offset: float = 0.0
    duration: float = 0.0
    loop: bool = False
    clock_hz: float = 0.0
    topics: tuple[str, ...] = ()
    wait_for_subscribers: float = 0.0
    subscribers: int = 1
    start_at: float = 0.0

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise I24Error(f"--rate must be > 0, got {self.rate}")
        for name in ("start_offset", "duration", "clock_hz", "wait_for_subscribers",
                     "start_at"):
            if getattr(self, name) < 0:
                raise I24Error(f"--{name.replace('_', '-')} must be >= 0, got "
                               f"{getattr(self, name)}")
        if self.subscribers < 1:
            raise I24Error(f"--subscribers must be >= 1, got {self.subscribers}")


class Player(Node):
    """Publishes the messages of a :class:`BagReader` (or a :class:`VideoFolder`) on their
    topics with bag timing."""

    def __init__(self, reader: BagReader | VideoFolder | MaskedBag, options: PlayOptions,
                 stop: Callable[[], bool] | None = None) -> None:
        super().__init__("i24_player")
        self.reader, self.options = reader, options
        self.published = 0
        self._stop = stop or (lambda: False)
        topics = reader.topics()
        missing = [t for t in options.topics if t not in topics]
        if missing:
            raise I24Error(f"{reader.path}: no topic {', '.join(missing)} in the bag "
                           f"(has: {', '.join(sorted(topics))})")
        self._pubs = {}
        for topic, msgtype in topics.items():
            if options.topics and topic not in options.topics:
                continue
            durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic in _LATCHED_TOPICS
                          else DurabilityPolicy.VOLATILE)
            qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=durability,
                             history=HistoryPolicy.KEEP_LAST, depth=1000)
            self._pubs[topic] = self.create_publisher(message_class(msgtype), topic, qos)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if options.clock_hz else None

    @property
    def stopped(self) -> bool:
        """Whether to stop (the ``stop`` callable said so)."""
        return self._stop()

    def wait_for_subscribers(self) -> bool:
        """Wait (at most ``options.wait_for_subscribers`` s) until every topic is subscribed."""
        deadline = time.monotonic() + self.options.wait_for_subscribers
        while time.monotonic() < deadline and not self.stopped:
            if all(p.get_subscription_count() >= self.options.subscribers
                   for p in self._pubs.values()):
                return True
            time.sleep(0.02)
        return False

    def _window(self) -> Iterator[RawMessage]:
        first: int | None = None
        start = int(self.options.start_offset * _NS)
        end = int(self.options.duration * _NS) if self.options.duration else None
        for msg in self.reader.messages(self._pubs):
            if first is None:
                first = msg.log_time_ns
            offset = msg.log_time_ns - first
            if offset < start:
                continue
            if end is not None and offset - start > end:
                return
            yield msg

    def play_once(self) -> None:
        """Publish the window once with the bag's timing."""
        t0_bag: int | None = None
        t0_wall = time.monotonic()
        for msg in self._window():
            if self.stopped:
                return
            if t0_bag is None:
                t0_bag, t0_wall = msg.log_time_ns, time.monotonic()
            target = t0_wall + (msg.log_time_ns - t0_bag) / _NS / self.options.rate
            self._sleep_until(target, t0_bag, t0_wall)
            self._pubs[msg.topic].publish(msg.data)
            self.published += 1

    def _sleep_until(self, target: float, t0_bag: int, t0_wall: float) -> None:
        step = 1.0 / self.options.clock_hz if self._clock_pub else 0.05
        while not self.stopped:
            now = time.monotonic()
            if self._clock_pub is not None:
                bag_ns = t0_bag + int((now - t0_wall) * self.options.rate * _NS)
                self._clock_pub.publish(Clock(clock=_ros_time(bag_ns)))
            if now >= target:
                return
            time.sleep(min(step, target - now))

    def wait_for_acks(self, timeout_s: float) -> bool:
        """Block until reliable subscribers acknowledged everything (at most ``timeout_s`` in
        all, in short waits so that signals are handled at once)."""
        deadline = time.monotonic() + timeout_s
        slice_ = Duration(nanoseconds=_NS // 10)
        waiting = list(self._pubs.values())
        while waiting and time.monotonic() < deadline:
            waiting = [pub for pub in waiting if not pub.wait_for_all_acked(slice_)]
        return not waiting

    def play(self) -> None:
        """Play the window, again and again if ``loop``, until done or stopped."""
        while not self.stopped:
            self.play_once()
            if not self.options.loop:
                return


class VideoFolder:
    """An I24V release ``video/`` folder (``PXXCXX_<ns>.mkv``) read like a :class:`BagReader`.

    One ``sensor_msgs/msg/CompressedImage`` topic per camera (``/i24/<cam>/image/compressed``);
    the frames of all files merged in stamp order, each JPEG-encoded on the fly, with the
    frame's container stamp (``i24_i24v.video``) as log time and ``header.stamp`` and the camera
    id as ``header.frame_id``.

    Args:
        path: the folder.
        cameras: only these cameras (None: all).
        jpeg_quality: JPEG quality of the images (1 .. 100).
        at_source: applied to every decoded frame ``(camera, stamp ns, image) -> image``
            before it is encoded (the virtual masks: no pixel of them reaches a topic).
    """

    def __init__(self, path: str | Path, cameras: Sequence[str] | None = None,
                 jpeg_quality: int = 90,
                 at_source: Callable[[str, int, np.ndarray], np.ndarray] | None = None
                 ) -> None:
        # i24_msgs_py is the base package: it needs the video core (av, cv2) only here
        from i24_i24v.video import parse_video_name, release_videos

        self.path, self.jpeg_quality, self.at_source = Path(path), jpeg_quality, at_source
        self.problems: list[str] = []
        self._files = {image_topic(parse_video_name(f)[0]): f
                       for f in release_videos(path, cameras)}

    def topics(self) -> dict[str, str]:
        """``{topic: msgtype}`` of the folder's cameras."""
        return dict.fromkeys(self._files, _IMAGE_TYPE)

    def messages(self, topics: Iterable[str] | None = None
                 ) -> Generator[RawMessage, None, None]:
        """Yield the frames (of ``topics`` if given) as serialized messages, in stamp order."""
        from i24_i24v.video import encode_jpeg, merge_videos

        wanted = set(self._files if topics is None else topics)
        for camera, frame in merge_videos(f for t, f in self._files.items() if t in wanted):
            image = (frame.image if self.at_source is None
                     else self.at_source(camera, frame.stamp_ns, frame.image))
            msg = CompressedImage(format="jpeg", data=array.array(
                "B", encode_jpeg(image, self.jpeg_quality)))
            msg.header.stamp, msg.header.frame_id = _ros_time(frame.stamp_ns), camera
            yield RawMessage(image_topic(camera), _IMAGE_TYPE, frame.stamp_ns,
                             serialize_message(msg))


class MaskedBag:
    """A :class:`BagReader` whose camera images of ``cameras`` pass through ``at_source``
    before they are played (the virtual masks of an i24_redact plan: no unmasked pixel
    reaches a topic) and are re-encoded as JPEG of ``jpeg_quality``; the other cameras'
    images keep their bytes, undecoded.
    """

    def __init__(self, reader: BagReader,
                 at_source: Callable[[str, int, np.ndarray], np.ndarray],
                 cameras: Iterable[str], jpeg_quality: int = 90) -> None:
        self.reader, self.at_source, self.jpeg_quality = reader, at_source, jpeg_quality
        self.cameras = set(cameras)
        self.path, self.problems = reader.path, reader.problems

    def topics(self) -> dict[str, str]:
        return self.reader.topics()

    def messages(self, topics: Iterable[str] | None = None
                 ) -> Generator[RawMessage, None, None]:
        from i24_i24v.video import encode_jpeg

        for raw in self.reader.messages(topics):
            camera = camera_of_topic(raw.topic)
            if (raw.msgtype != _IMAGE_TYPE or camera not in self.cameras
                    or raw.topic != image_topic(camera)):
                yield raw
                continue
            msg = deserialize_message(raw.data, CompressedImage)
            image = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                raise I24Error(f"{self.path}: {raw.topic}: an image that is not a readable "
                               "JPEG")
            masked = self.at_source(camera, raw.log_time_ns, image)
            msg.data = array.array("B", encode_jpeg(masked, self.jpeg_quality))
            yield RawMessage(raw.topic, raw.msgtype, raw.log_time_ns, serialize_message(msg))


def _ros_time(stamp_ns: int):
    return RCLPY.new("builtin_interfaces/msg/Time", sec=stamp_ns // _NS, nanosec=stamp_ns % _NS)
