"""``i24-redact`` on simulated 1080p frames with readable plates: what stays legible."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import image_topic
from i24_redact.legibility import score_plates
from i24_redact.polygons import CameraRedactions, RedactionPlan, TimedPolygon, write_redactions
from i24_redact.redact_bag import redact_bag
from i24_redact.redactor import Redactor

from .test_redactor import _inside

BIN = Path(sys.executable).parent
NS = 1_000_000_000
HOUSE = np.array([[1400, 100], [1900, 100], [1900, 400], [1400, 400]], float)
PERSON = np.array([[100, 900], [300, 900], [300, 1070], [100, 1070]], float)


def _start_ns(bag: Path) -> int:
    with np.load(bag / "truth.npz") as truth:
        return int(truth["start_ns"])


def _images(bag: Path, camera: str) -> list[tuple[int, np.ndarray]]:
    reader = BagReader(bag)
    return [(raw.log_time_ns, cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR))
            for raw, msg in reader.read([image_topic(camera)])]


def test_on_truth_boxes_no_legible_plate_survives(privacy_bag: Path, tmp_path: Path) -> None:
    redact_bag(privacy_bag, tmp_path / "out", Redactor(), boxes="truth", progress=False)
    score = score_plates(privacy_bag, tmp_path / "out")
    assert score.legible >= 300                          # enough plates to say 99 %
    assert score.legible >= 0.99 * score.visible         # unredacted: legible, as drawn
    assert score.redacted_fraction >= 0.99


def test_on_detections_bridging_covers_more(privacy_bag: Path, tmp_path: Path) -> None:
    """The simulated detector misses vehicles (3 % near, more far and hidden) and confuses
    classes (5 %): their plates stay, unless a neighbouring frame's boxes bridge the miss."""
    redact_bag(privacy_bag, tmp_path / "plain", Redactor(), bridge=None, progress=False)
    done = redact_bag(privacy_bag, tmp_path / "bridged", Redactor(), progress=False)
    plain = score_plates(privacy_bag, tmp_path / "plain")
    bridged = score_plates(privacy_bag, tmp_path / "bridged")
    assert done.totals()["boxes_bridged"] > 0
    assert bridged.still_legible < plain.still_legible
    # pins on this seeded piece (measured 2026-12-21: 4 and 13 of 324 legible plates left)
    assert bridged.redacted_fraction == pytest.approx(0.988, abs=0.006)
    assert plain.redacted_fraction == pytest.approx(0.960, abs=0.01)


def test_masks_and_timed_polygons_on_every_frame(privacy_bag: Path, tmp_path: Path) -> None:
    start = _start_ns(privacy_bag)
    plan = RedactionPlan({"P01C01": CameraRedactions(
        masks=(HOUSE,), polygons=(TimedPolygon(PERSON, 0.5, 1.0, "fill"),),
        time_origin_ns=start)})
    write_redactions(plan, tmp_path / "redactions.json")
    result = subprocess.run([str(BIN / "i24-redact"), str(privacy_bag), "--out",
                             str(tmp_path / "out"), "--polygons",
                             str(tmp_path / "redactions.json"), "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    frames = _images(tmp_path / "out", "P01C01")
    assert len(frames) == 20
    house = _inside(HOUSE, frames[0][1].shape)
    # a fill polygon is filled exactly (not to whole blocks): JPEG rings near its edge
    person = cv2.erode(_inside(PERSON, frames[0][1].shape).astype(np.uint8),
                       np.ones((33, 33), np.uint8)).astype(bool)
    for stamp, image in frames:
        assert image[house].max() == 0                   # exactly 0, after JPEG
        inside = 0.5 <= (stamp - start) / NS <= 1.0
        assert (image[person].max() == 0) == inside, (stamp - start) / NS
    report = json.loads((tmp_path / "out" / "redaction_report.json").read_text())
    assert report["per_camera"]["P01C01"]["masks"] == 20
    assert report["per_camera"]["P01C01"]["polygons_filled"] == 6        # 0.5, 0.6 .. 1.0 s
    assert json.loads((tmp_path / "out" / "redactions.json").read_text())["masks"]["P01C01"]
    others = BagReader(tmp_path / "out").message_counts()
    assert others == BagReader(privacy_bag).message_counts()            # nothing lost
    for sidecar in ("calibration", "truth.npz", "manifest.json"):      # a stand-in folder
        assert (tmp_path / "out" / sidecar).exists()


@pytest.mark.parametrize(("doc", "message"), [
    ({"masks": {"P01C01": [[[0, 0], [5, 5]]]}},
     r"redactions\.json: masks\.P01C01\[0\]: a polygon needs >= 3 points, got 2"),
    ({"cameras": {"P01C01": [{"points": [[0, 0], [9, 0], [9, 9]], "start_s": 3,
                              "end_s": 2}]}},
     r"redactions\.json: cameras\.P01C01\[0\]: end_s \(2\.0 s\) is before start_s"),
    ({"masks": {"camera_one": [[[0, 0], [9, 0], [9, 9]]]}},
     r"masks\.camera_one: 'camera_one' is not a camera name"),
])
def test_bad_polygons_files_are_one_line_errors(privacy_bag: Path, tmp_path: Path,
                                                doc: dict, message: str) -> None:
    (tmp_path / "redactions.json").write_text(json.dumps({"format": "i24-redactions", **doc}))
    result = subprocess.run([str(BIN / "i24-redact"), str(privacy_bag), "--out",
                             str(tmp_path / "out"), "--polygons",
                             str(tmp_path / "redactions.json")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("i24-redact: error: ")
    assert __import__("re").search(message, lines[0]), lines[0]
    assert not (tmp_path / "out").exists()


def test_the_scenarios_redactions_hide_its_house_and_walkers(house_bag: Path,
                                                              tmp_path: Path) -> None:
    """The simulator writes the truth of what to hide as a redactions file: the house as a
    virtual mask, each walker's swept region as a blur polygon over the frames it is in."""
    from i24_redact.polygons import read_redactions

    whole = read_redactions(house_bag / "redactions.json")
    plan = whole.for_camera("P01C02")
    assert whole.cameras() == ["P01C02"]
    assert len(plan.masks) == 1 and len(plan.polygons) == 3        # the house, 3 walkers
    redact_bag(house_bag, tmp_path / "out", Redactor(plan=whole), progress=False)
    start = _start_ns(house_bag)
    raw, out = _images(house_bag, "P01C02"), _images(tmp_path / "out", "P01C02")
    house = _inside(plan.masks[0], raw[0][1].shape)
    assert house.sum() > 5_000 and raw[0][1][house].mean() > 30     # the house is in view
    blurred = 0
    for (stamp, before), (_, after) in zip(raw, out, strict=True):
        assert after[house].max() == 0
        for poly in plan.polygons:
            region = _inside(poly.points, before.shape)
            t = (stamp - start) / NS
            if not region.any():
                continue                                           # walked out of view
            want = cv2.blur(before, (41, 41)) if poly.start_s <= t <= poly.end_s else before
            diff = np.abs(after[region].astype(int) - want[region].astype(int)).mean()
            assert diff < 4.0, (t, diff)                          # JPEG's re-encoding only
            blurred += poly.start_s <= t <= poly.end_s
    assert blurred >= 10                                           # walker-frames blurred


def test_a_release_video_folder_is_redacted_frame_by_frame(privacy_bag: Path,
                                                           tmp_path: Path) -> None:
    """``i24-redact VIDEO_DIR --boxes-bag BAG``: the release's mkv files, redacted under the
    same names and timestamps; plates from the bag's boxes, the mask at its place."""
    from i24_i24v.release_writer import write_release
    from i24_i24v.video import read_video, release_videos, video_stamps
    from i24_redact.legibility import LEGIBLE_EDGE_ENERGY, MIN_PLATE_PX2, edge_energy, quad_areas

    write_release(privacy_bag, tmp_path / "release", progress=False)
    plan = RedactionPlan({"P01C01": CameraRedactions(masks=(HOUSE,))})
    write_redactions(plan, tmp_path / "redactions.json")
    result = subprocess.run([str(BIN / "i24-redact"), str(tmp_path / "release" / "video"),
                             "--out", str(tmp_path / "out"), "--boxes-bag", str(privacy_bag),
                             "--polygons", str(tmp_path / "redactions.json"), "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    raw = release_videos(tmp_path / "release" / "video")
    done = release_videos(tmp_path / "out")
    assert [p.name for p in done] == [p.name for p in raw]
    for a, b in zip(raw, done, strict=True):
        np.testing.assert_array_equal(video_stamps(a), video_stamps(b))
    with np.load(privacy_bag / "truth.npz") as truth:
        cam = [str(c) for c in truth["camera_ids"]].index("P01C01")
        rows = (truth["plate_camera"] == cam) & (truth["plate_visible"] >= 0.9) \
            & (quad_areas(truth["plate_quads"]) >= MIN_PLATE_PX2)
        quads, frame_of = truth["plate_quads"][rows], truth["plate_frame"][rows]
    house = _inside(HOUSE, (1080, 1920))
    legible = [0, 0]
    for k, (before, after) in enumerate(zip(read_video(raw[0]), read_video(done[0]),
                                            strict=True)):
        assert after.image[house].max() <= 12            # H.264 keeps black near black
        mine = quads[frame_of == k]
        legible[0] += int((edge_energy(before.image, mine) > LEGIBLE_EDGE_ENERGY).sum())
        legible[1] += int((edge_energy(after.image, mine) > LEGIBLE_EDGE_ENERGY).sum())
    assert legible[0] >= 100 and legible[1] <= 0.03 * legible[0], legible
    report = json.loads((tmp_path / "out" / "redaction_report.json").read_text())
    assert report["totals"]["images"] == 40 and report["totals"]["plates"] > 0
