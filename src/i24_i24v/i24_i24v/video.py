"""The I24V release's videos: ``video/PXXCXX_<ts>.mkv``, one file per camera (ROS-free).

Every frame of a file carries a millisecond timestamp in the container (the first frame is
0.000 s in every file); ``<ts>`` in the file name is a nanosecond offset that puts the file
on the release's global clock.  A frame's stamp is therefore::

    stamp_ns = offset_ns (from the name) + pts_ms (from the container) * 1_000_000

Timestamps always come from the container (frame pts x time base), never from a frame count
and a frame rate, which would drift wherever a camera dropped or delayed a frame.

* :func:`write_video` writes such a file from ``(pts_ms, BGR image)`` pairs, keeping every
  timestamp exactly (irregular ones too), e.g. for tests and the simulator's release layout;
* :func:`read_video` decodes a file into :class:`VideoFrame` objects (stamp, pts, BGR image);
  :func:`video_stamps` lists the stamps from the packets alone (no decoding);
* :func:`release_videos` lists the files of a ``video/`` folder, :func:`merge_videos` plays
  several files as one stream in stamp order (a heap over their readers).

Every problem with a file raises :class:`VideoError`, whose message names the file.
"""

from __future__ import annotations

import heapq
import re
from collections.abc import Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from i24_msgs_py.errors import I24Error

__all__ = [
    "DEFAULT_CODEC",
    "DEFAULT_JPEG_QUALITY",
    "VideoError",
    "VideoFrame",
    "encode_jpeg",
    "merge_videos",
    "parse_video_name",
    "read_video",
    "release_videos",
    "video_name",
    "video_stamps",
    "write_video",
]

DEFAULT_CODEC = "libx264"
DEFAULT_JPEG_QUALITY = 90
_NS_PER_MS = 1_000_000
_MS = Fraction(1, 1000)
_NAME = re.compile(r"^(P\d\dC\d\d)_(\d+)\.mkv$")
_CAMERA = re.compile(r"^P\d\dC\d\d$")
# pixel format written per codec; others take the codec's first format
_PIX_FMT = {"libx264": "yuv420p", "h264": "yuv420p", "mpeg4": "yuv420p", "mjpeg": "yuvj420p",
            "ffv1": "bgr0"}


class VideoError(I24Error):
    """A release video (or its folder) is missing, misnamed, unreadable or has no timestamps;
    the message names the file or folder."""


@dataclass(frozen=True, eq=False)
class VideoFrame:
    """One decoded frame of a release video.

    Attributes:
        stamp_ns: capture time on the release's global clock (ns): the file name's offset
            plus ``pts_ms`` * 1,000,000.
        pts_ms: the frame's timestamp in its container (ms since the file's first frame).
        image: the frame, H x W x 3 uint8, BGR (OpenCV order).
    """

    stamp_ns: int
    pts_ms: int
    image: np.ndarray


def video_name(camera_id: str, offset_ns: int) -> str:
    """The release's file name of a camera's video, e.g. ``P01C01_1623877200000000000.mkv``.

    Args:
        camera_id: ``PXXCXX`` (pole and camera, two digits each).
        offset_ns: the file's offset on the global clock (ns, >= 0).
    """
    if not _CAMERA.match(camera_id):
        raise VideoError(f"camera id {camera_id!r} is not of the release's form PXXCXX "
                         "(e.g. P01C01)")
    if isinstance(offset_ns, bool) or not isinstance(offset_ns, int | np.integer) \
            or offset_ns < 0:
        raise VideoError(f"video offset {offset_ns!r} is not a non-negative integer (ns)")
    return f"{camera_id}_{int(offset_ns)}.mkv"


def parse_video_name(path: str | Path) -> tuple[str, int]:
    """``(camera_id, offset_ns)`` from a release video's file name ``PXXCXX_<ns>.mkv``.

    Raises:
        VideoError: the name is not of that form (the message names the file).
    """
    match = _NAME.match(Path(path).name)
    if match is None:
        raise VideoError(f"{path}: not a release video name; expected PXXCXX_<offset ns>.mkv "
                         "(e.g. P01C01_1623877200000000000.mkv)")
    return match.group(1), int(match.group(2))


def write_video(path: str | Path, frames: Iterable[tuple[int, np.ndarray]], *,
                fps: float = 10.0, codec: str = DEFAULT_CODEC,
                options: Mapping[str, str] | None = None) -> int:
    """Write a Matroska video whose frames carry exactly the given millisecond timestamps.

    Args:
        path: the ``.mkv`` file to write (replaced if it exists; removed again on error).
        frames: ``(pts_ms, image)`` pairs: strictly increasing integer timestamps (ms, >= 0;
            irregular spacing is kept) and H x W x 3 uint8 BGR images, all of one size
            (even width and height for the 4:2:0 codecs libx264, h264, mpeg4, mjpeg).
        fps: nominal frame rate (frames/s) written as the stream's rate; a hint only, the
            timestamps decide the timing.
        codec: an encoder of the av wheel: ``libx264`` (default: H.264, as camera video is;
            compact, lossy), ``ffv1`` (lossless), ``mjpeg``, ``mpeg4``.
        options: encoder options, e.g. ``{"crf": "18"}`` for libx264.

    Returns:
        The number of frames written.

    Raises:
        VideoError: no frames, non-increasing or negative timestamps, a bad image, an unknown
            codec or a failing encoder (the message names the file).
    """
    path = Path(path)
    if not fps > 0:
        raise VideoError(f"{path}: fps must be > 0, got {fps}")
    try:
        with av.open(str(path), "w", format="matroska") as container:
            return _encode_all(container, path, frames, fps, codec, options or {})
    except (av.FFmpegError, OSError) as exc:
        path.unlink(missing_ok=True)
        raise VideoError(f"{path}: cannot write the video ({exc})") from None
    except BaseException:
        path.unlink(missing_ok=True)
        raise


def _encode_all(container: av.container.OutputContainer, path: Path,
                frames: Iterable[tuple[int, np.ndarray]], fps: float, codec: str,
                options: Mapping[str, str]) -> int:
    stream = None
    last_pts, shape, count = -1, None, 0
    for pts_ms, image in frames:
        pts_ms = _check_pts(path, count, pts_ms, last_pts)
        image = _check_image(path, count, image, shape)
        if stream is None:
            shape = image.shape
            stream = _add_stream(container, path, codec, shape, fps, options)
        frame = av.VideoFrame.from_ndarray(image, format="bgr24")
        frame.pts, frame.time_base = pts_ms, _MS
        container.mux(stream.encode(frame))
        last_pts, count = pts_ms, count + 1
    if stream is None:
        raise VideoError(f"{path}: no frames to write")
    container.mux(stream.encode(None))  # flush the encoder's delayed frames
    return count


def _check_pts(path: Path, index: int, pts_ms: object, last_pts: int) -> int:
    if isinstance(pts_ms, bool) or not isinstance(pts_ms, int | np.integer):
        raise VideoError(f"{path}: frame {index}: pts {pts_ms!r} is not an integer (ms)")
    if pts_ms < 0:
        raise VideoError(f"{path}: frame {index}: pts {pts_ms} ms is negative")
    if pts_ms <= last_pts:
        raise VideoError(f"{path}: frame {index}: pts {pts_ms} ms does not increase (the "
                         f"previous frame is at {last_pts} ms)")
    return int(pts_ms)


def _check_image(path: Path, index: int, image: object,
                 shape: tuple[int, ...] | None) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 \
            or image.shape[2] != 3:
        what = (f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray)
                else type(image).__name__)
        raise VideoError(f"{path}: frame {index}: expected an H x W x 3 uint8 BGR image, "
                         f"got {what}")
    if shape is not None and image.shape != shape:
        raise VideoError(f"{path}: frame {index}: image size {image.shape[1]}x"
                         f"{image.shape[0]} differs from the first frame's "
                         f"{shape[1]}x{shape[0]}")
    return np.ascontiguousarray(image)


def _add_stream(container: av.container.OutputContainer, path: Path, codec: str,
                shape: tuple[int, ...], fps: float,
                options: Mapping[str, str]) -> av.video.stream.VideoStream:
    try:
        pix_fmt = _PIX_FMT.get(codec) or (av.codec.Codec(codec, "w").video_formats or [])[0].name
    except (av.codec.codec.UnknownCodecError, TypeError, IndexError):
        raise VideoError(f"{path}: {codec!r} is not a video encoder of this av build "
                         "(try libx264, ffv1, mjpeg or mpeg4)") from None
    height, width = shape[:2]
    if pix_fmt.endswith("420p") and (width % 2 or height % 2):
        raise VideoError(f"{path}: {codec} ({pix_fmt}) needs an even width and height, got "
                         f"{width}x{height}")
    stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1001),
                                  options=dict(options))
    if not isinstance(stream, av.video.stream.VideoStream):
        raise VideoError(f"{path}: {codec!r} is not a video encoder")
    stream.width, stream.height, stream.pix_fmt = width, height, pix_fmt
    # both time bases in ms: with only the stream's, the encoder re-times frames to `rate`
    stream.time_base = _MS
    stream.codec_context.time_base = _MS
    return stream


def _open(path: Path) -> av.container.InputContainer:
    try:
        return av.open(str(path))
    except (av.FFmpegError, OSError) as exc:
        raise VideoError(f"{path}: not a readable video file ({_reason(exc)})") from None


def _reason(exc: Exception) -> str:
    return getattr(exc, "strerror", None) or str(exc)


def _video_stream(container: av.container.InputContainer,
                  path: Path) -> av.video.stream.VideoStream:
    if not container.streams.video:
        kinds = ", ".join(s.type for s in container.streams) or "none"
        raise VideoError(f"{path}: the file holds no video stream (streams: {kinds})")
    return container.streams.video[0]


def _pts_ms(path: Path, pts: int | None, time_base: Fraction | None) -> int:
    if pts is None or time_base is None:
        raise VideoError(f"{path}: a frame carries no timestamp (pts); release videos must "
                         "store one per frame (Matroska does)")
    return round(pts * time_base / _MS)


def read_video(path: str | Path, *, offset_ns: int | None = None
               ) -> Generator[VideoFrame, None, None]:
    """Decode a release video frame by frame, in presentation order.

    Args:
        path: a ``PXXCXX_<ns>.mkv`` file.
        offset_ns: the file's clock offset (ns); default: the one in its name.

    Yields:
        :class:`VideoFrame` objects; ``stamp_ns = offset_ns + pts_ms * 1_000_000``.

    Raises:
        VideoError: the name (when ``offset_ns`` is not given), the file, its stream or a
            frame's timestamp is bad (the message names the file).
    """
    path = Path(path)
    offset = parse_video_name(path)[1] if offset_ns is None else int(offset_ns)
    with _open(path) as container:
        stream = _video_stream(container, path)
        try:
            for frame in container.decode(stream):
                pts_ms = _pts_ms(path, frame.pts, frame.time_base or stream.time_base)
                yield VideoFrame(offset + pts_ms * _NS_PER_MS, pts_ms,
                                 frame.to_ndarray(format="bgr24"))
        except av.FFmpegError as exc:
            raise VideoError(f"{path}: cannot decode the video ({_reason(exc)})") from None


def video_stamps(path: str | Path, *, offset_ns: int | None = None) -> np.ndarray:
    """Every frame's stamp (int64 ns, ascending) from the container's packets, without
    decoding: a cheap frame count and time span.  Arguments and errors as :func:`read_video`.
    """
    path = Path(path)
    offset = parse_video_name(path)[1] if offset_ns is None else int(offset_ns)
    with _open(path) as container:
        stream = _video_stream(container, path)
        try:
            pts = [_pts_ms(path, p.pts, p.time_base or stream.time_base)
                   for p in container.demux(stream) if p.size]
        except av.FFmpegError as exc:
            raise VideoError(f"{path}: cannot read the video ({_reason(exc)})") from None
    return offset + np.sort(np.array(pts, dtype=np.int64)) * _NS_PER_MS


def release_videos(video_dir: str | Path, cameras: Sequence[str] | None = None) -> list[Path]:
    """The ``PXXCXX_<ns>.mkv`` files of a release's ``video/`` folder, by camera and offset.

    Args:
        video_dir: the folder.
        cameras: only these camera ids (None or empty: all).

    Raises:
        VideoError: the folder is missing or holds no video (of the cameras asked for), an
            ``.mkv`` file in it is misnamed, or a camera asked for has no file.
    """
    folder = Path(video_dir)
    if not folder.is_dir():
        raise VideoError(f"{folder}: no such video folder")
    named = sorted((parse_video_name(p), p) for p in folder.glob("*.mkv") if p.is_file())
    if not named:
        raise VideoError(f"{folder}: no PXXCXX_<offset ns>.mkv videos in the folder")
    if not cameras:
        return [p for _, p in named]
    missing = sorted(set(cameras) - {cam for (cam, _), _ in named})
    if missing:
        raise VideoError(f"{folder}: no video for camera {', '.join(missing)}")
    wanted = set(cameras)
    return [p for (cam, _), p in named if cam in wanted]


def merge_videos(paths: Iterable[str | Path]) -> Iterator[tuple[str, VideoFrame]]:
    """The frames of several release videos as one stream in stamp order.

    A heap holds the next frame of each file (one decoded frame per file in memory, 6 MB at
    1080p); ties go to the file given first.  Every file is opened, and its first frame
    decoded, on the first ``next()``, so a bad file fails before anything is yielded.

    Yields:
        ``(camera_id, frame)`` pairs, ``frame.stamp_ns`` non-decreasing.

    Raises:
        VideoError: as :func:`read_video`, for any of the files.
    """
    readers = [(parse_video_name(p)[0], read_video(p)) for p in paths]
    heap: list[tuple[int, int, VideoFrame]] = []
    try:
        for index, (_, reader) in enumerate(readers):
            _push_next(heap, index, reader)
        while heap:
            _, index, frame = heapq.heappop(heap)
            yield readers[index][0], frame
            _push_next(heap, index, readers[index][1])
    finally:
        for _, reader in readers:
            reader.close()


def _push_next(heap: list[tuple[int, int, VideoFrame]], index: int,
               reader: Iterator[VideoFrame]) -> None:
    frame = next(reader, None)
    if frame is not None:
        heapq.heappush(heap, (frame.stamp_ns, index, frame))


def encode_jpeg(image: np.ndarray, quality: int = DEFAULT_JPEG_QUALITY) -> bytes:
    """A BGR image as JPEG bytes (``quality`` 1 .. 100), what ``CompressedImage`` carries."""
    if not 1 <= int(quality) <= 100:
        raise VideoError(f"JPEG quality must be in 1 .. 100, got {quality}")
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise VideoError(f"cannot JPEG-encode an image of shape {image.shape}")
    return buf.tobytes()
