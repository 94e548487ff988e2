"""Redact an I24V release's ``video/`` folder (``i24-redact VIDEO_DIR``).

Each ``PXXCXX_<ns>.mkv`` file is decoded frame by frame, redacted (virtual masks and the
polygons active at the frame's stamp; plates from the boxes of the same camera and stamp in
``boxes_bag``, for instance the detection set ``i24-detect`` writes, with the bridging of
:mod:`i24_redact.bridging`) and written under the same name, with the same millisecond
timestamps, into the output folder, beside ``redactions.json`` and
``redaction_report.json``.  Without boxes only the masks and polygons apply (the report
counts ``images_without_boxes``).  The video core is ``i24_i24v.video`` (PyAV), loaded only
here: i24_i24v's video source uses this package for its masks.
"""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import BagError
from i24_redact.bridging import BridgeConfig
from i24_redact.redact_bag import DEFAULT_BRIDGE, BagRedaction, BoxIndex, write_report
from i24_redact.redactor import Redactor

__all__ = ["is_video_folder", "redact_videos"]


def is_video_folder(path: Path) -> bool:
    """Whether ``path`` is a folder of ``.mkv`` files (and not a bag)."""
    return (path.is_dir() and any(path.glob("*.mkv")) and not any(path.glob("*.mcap"))
            and not (path / "metadata.yaml").exists())


def redact_videos(video_dir: str | Path, out: str | Path, redactor: Redactor,
                  boxes_bag: str | Path | None = None, boxes: str = "detections",
                  bridge: BridgeConfig | None = DEFAULT_BRIDGE,
                  progress: bool = True) -> BagRedaction:
    """Write the redacted videos of ``video_dir`` into the new folder ``out``."""
    from i24_i24v.video import parse_video_name, read_video, release_videos, write_video

    out = Path(out)
    if out.exists():
        raise BagError(out, "exists already; not overwriting")
    files = release_videos(video_dir)
    cams = sorted({parse_video_name(f)[0] for f in files})
    index = BoxIndex(BagReader(boxes_bag), cams, boxes) if boxes_bag else None
    result = BagRedaction(out)
    out.mkdir(parents=True)
    for path in tqdm(files, desc="videos", unit="file", disable=not progress):
        cam = parse_video_name(path)[0]

        def frames(path: Path = path, cam: str = cam):
            for frame in read_video(path):
                found, bridged = (index.frame(cam, frame.stamp_ns, bridge) if index
                                  else (None, 0))
                corners, classes = found if found is not None else (None, None)
                image, done = redactor.redact(cam, frame.stamp_ns, frame.image, corners,
                                              classes)
                result.count(cam, done, found, bridged)
                yield frame.pts_ms, image

        result.images += write_video(out / path.name, frames())
    write_report(result, redactor, video_dir, boxes if boxes_bag else "none", cams)
    return result
