"""Every command line on a list of bad inputs: exit code 2, one ``error:`` line that names the
file, field or option, no traceback, and nothing already there lost or overwritten.

The commands run in this process (their ``main(argv)``, exactly what the entry points call)
so that the ~70 cases cost seconds; the ROS tools' own cases are in tests/i24_msgs_py.
"""

from __future__ import annotations

import json
import pickle
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from i24_calib.cli import main as calib_main
from i24_deploy.cli import main as deploy_main
from i24_detect.detect_bag import main as detect_main
from i24_detect.evaluate import main as eval_detector_main
from i24_detect.train import main as train_main
from i24_i24v.cli import main as i24v_main
from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.topics import TRACKS_TOPIC
from i24_redact.cli import main as redact_main
from i24_sim.cli import main as sim_main
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.cli import main_bench, main_eval, main_track
from i24_web.label_cli import main as label_main

SMALL = {"duration_s": 3.0, "road": {"poles": 1, "cameras_per_pole": 2, "length_ft": 3000.0},
         "traffic": {"warmup_s": 40.0, "bottleneck_x_ft": 2000.0, "bottleneck_start_s": -30.0,
                     "bottleneck_duration_s": 30.0}, "render": {"enabled": False}}


@dataclass(frozen=True)
class World:
    """Files the cases point at: a scenario, its tracks, a release, crafted bad files."""

    root: Path
    bag: Path
    tracks: Path


def _tracks_bag(path: Path, frames: list[TracksArray]) -> Path:
    with BagWriter(path) as writer:
        for f in frames:
            writer.write(TRACKS_TOPIC, f.stamp_ns, f)
    return path


def _frame(stamp: int, **change: object) -> TracksArray:
    base = {"stamp_ns": stamp, "ids": [1], "x": [1000.0], "y": [6.0], "length": [15.0],
            "width": [6.0], "height": [5.0], "speed": [80.0], "direction": [1],
            "classes": [0], "confidences": [1.0], "status": [1]}
    return TracksArray(**{**base, **change})


def _write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


class _Evil:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        import os
        return (os.system, ("exit 0",))


def _files(w: Path, bag: Path, tracks: Path) -> None:
    """The crafted inputs the cases name (paths under ``w``)."""
    s = w / "scen"
    _write(s / "list.yaml", "- 1\n- 2\n")
    _write(s / "inf.yaml", "duration_s: .inf\n")
    _write(s / "nan.yaml", "fps: .nan\n")
    _write(s / "class.yaml", "traffic:\n  class_mix: {sedan: 0.5, spaceship: 0.5}\n")
    _write(s / "zero.yaml", "traffic:\n  class_mix: {sedan: 0, van: 0}\n")
    _write(s / "empty.yaml", "")
    _write(s / "binary.yaml", b"\x00\xff\xfe")
    _write(s / "key.yaml", "seed: 3\n")
    _write(s / "type.yaml", "road: {poles: three}\n")
    _write(s / "neg.yaml", "duration_s: -4\n")
    _write(s / "fps.yaml", "fps: 7\n")
    _write(s / "yaml.yaml", "road: [unclosed\n")
    _write(s / "poly.yaml", "artifacts: {masked_regions: {P01C01: [[1, 2], [3, 4]]}}\n")
    _write(s / "long.yaml", "duration_s: 1e9\n")
    _write(s / "day.yaml", "duration_s: 1.0e+9\n")
    _write(s / "poles.yaml", "artifacts: {missing_poles: [1, 2, 3, 4]}\n")
    _write(s / "mask.yaml", "artifacts: {privacy_masks: {P99C99: [[0, 0], [1, 0], [1, 1]]}}\n")
    t = w / "tracks"
    _tracks_bag(t / "nan", [_frame(10**9, x=[np.nan])])
    _tracks_bag(t / "inf", [_frame(10**9, speed=[np.inf])])
    _tracks_bag(t / "negative", [_frame(10**9, height=[-1.0])])
    _tracks_bag(t / "late", [_frame(10**12)])
    shutil.copytree(tracks, t / "cut")
    mcap = next((t / "cut").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    shutil.copytree(bag, w / "cutbag")
    mcap = next((w / "cutbag").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 2 // 3])
    shutil.copytree(tracks, t / "other")
    (t / "other" / "source.json").write_text(json.dumps({"scenario": "other/seed 9"}))
    r = w / "rel" / "annotations"
    _write(r / "final_gps.csv", "id,Roadway X (ft),Timestamp (s)\n1,2,3\n")
    _write(r / "final_manual.csv", "id,Roadway X (ft),Roadway Y (ft),Timestamp (s),Length,"
                                   "Width,Height\n1,2,3,x,5,6,7\n")
    (r / "hg" / "reference").mkdir(parents=True)
    np.save(r / "hg" / "reference" / "H_P01C01_EB.npy", np.eye(3))
    np.save(r / "hg" / "reference" / "P_P01C01_EB.npy", np.ones((4, 4)))
    np.save(r / "final_detections.npy", np.zeros((5, 7)))
    _write(r / "final_redactions.cpkl", pickle.dumps(_Evil()))
    _write(r / "track" / "GPS.cpkl", pickle.dumps([1, 2, 3]))
    _write(r / "track" / "SORT_results.cpkl", pickle.dumps([np.zeros((3, 4))]))
    _write(w / "rel_text" / "annotations" / "final_manual.csv", b"\x93\x00\xff")
    d = w / "rel_classes" / "annotations"
    det = np.column_stack([np.arange(3) / 10, np.ones((3, 5)), np.full(3, 300.0),
                           np.ones(3)])
    d.mkdir(parents=True)
    np.save(d / "final_detections.npy", det)
    _write(w / "notnpy.npy", "hello")
    _bad_calibrations(w, bag / "calibration")
    _bad_metadata(w, bag)
    _write(w / "existing" / "keep.txt", "precious")
    _write(w / "deploy_bad.yaml",
           "graph: {calibration: c, detector_mode: none}\nhosts: [cam1]\n")
    _write(w / "deploy_tab.yaml", "hosts:\n\tcam1: {}\n")
    _write(w / "deploy_ok.yaml", "graph: {calibration: c, detector_mode: none}\n"
           "hosts: {cam1: {cameras: [P01C01], shards: [road]}}\n")
    _write(w / "cams.list", "name|host\n")


def _bad_calibrations(w: Path, good: Path) -> None:
    """Copies of the scenario's calibration, each broken one way (``cal_*``)."""
    doc = json.loads((good / "calibration.json").read_text())
    text = json.dumps(doc)
    for name, change in [("trunc", None), ("key", "eb_side"), ("shape", "h")]:
        folder = w / f"cal_{name}"
        shutil.copytree(good, folder)
        bad = json.loads(text)
        if change == "eb_side":
            del bad["eb_side"]
        elif change == "h":
            bad["sides"]["P01C01_EB"]["h"] = bad["sides"]["P01C01_EB"]["h"][:2]
        (folder / "calibration.json").write_text(text[: len(text) // 2] if change is None
                                                 else json.dumps(bad))


def _bad_metadata(w: Path, bag: Path) -> None:
    """Copies of the bag whose metadata.yaml is not valid YAML / lacks a key."""
    meta = (bag / "metadata.yaml").read_text()
    for name, text in [("yamlbag", meta.replace("relative_file_paths:", "relative_file_paths: [")),
                       ("keybag", meta.replace("relative_file_paths:", "other_paths:"))]:
        shutil.copytree(bag, w / name)
        (w / name / "metadata.yaml").write_text(text)


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> World:
    root = tmp_path_factory.mktemp("bad")
    bag = root / "bag"
    generate(load_scenario(**SMALL), 1, bag, progress=False)
    assert main_track([str(bag), "--tracker", "sort", "--out", str(root / "tracks0"),
                       "--quiet"]) == 0
    _files(root, bag, root / "tracks0")
    return World(root, bag, root / "tracks0")


Main = Callable[[list[str] | None], int]
# (id, command, argv with {w} = the world's root, {bag}, {tracks}; expected text)
CASES: list[tuple[str, Main, str, str]] = [
    # i24-sim: scenario files and options
    ("sim-missing", sim_main, "{w}/scen/none.yaml --out {w}/o1", "no such scenario file"),
    ("sim-folder", sim_main, "{w}/scen --out {w}/o1", "is a folder"),
    ("sim-list", sim_main, "{w}/scen/list.yaml --out {w}/o1", "must be a mapping"),
    ("sim-inf", sim_main, "{w}/scen/inf.yaml --out {w}/o1", "duration_s: must be a finite"),
    ("sim-nan", sim_main, "{w}/scen/nan.yaml --out {w}/o1", "fps"),
    ("sim-class", sim_main, "{w}/scen/class.yaml --out {w}/o1", "class_mix.spaceship"),
    ("sim-zero-mix", sim_main, "{w}/scen/zero.yaml --out {w}/o1", "every share is 0"),
    ("sim-empty", sim_main, "{w}/scen/empty.yaml --out {w}/o1", "empty scenario file"),
    ("sim-binary", sim_main, "{w}/scen/binary.yaml --out {w}/o1", "not a text"),
    ("sim-key", sim_main, "{w}/scen/key.yaml --out {w}/o1", "seed: unknown key"),
    ("sim-type", sim_main, "{w}/scen/type.yaml --out {w}/o1", "road.poles: expected int"),
    ("sim-negative", sim_main, "{w}/scen/neg.yaml --out {w}/o1", "duration_s: must be > 0"),
    ("sim-fps", sim_main, "{w}/scen/fps.yaml --out {w}/o1", "fps: must be one of"),
    ("sim-yaml", sim_main, "{w}/scen/yaml.yaml --out {w}/o1", "not valid YAML"),
    ("sim-polygon", sim_main, "{w}/scen/poly.yaml --out {w}/o1", "masked_regions.P01C01"),
    ("sim-yaml-number", sim_main, "{w}/scen/long.yaml --out {w}/o1", "YAML reads 1e9 as text"),
    ("sim-too-long", sim_main, "{w}/scen/day.yaml --out {w}/o1", "at most 86400 s"),
    ("sim-no-camera", sim_main, "{w}/scen/poles.yaml --out {w}/o1 --no-render",
     "missing_poles: [1, 2, 3, 4] removes every camera"),
    ("sim-mask-camera", sim_main, "{w}/scen/mask.yaml --out {w}/o1 --no-render",
     "privacy_masks.P99C99: no such camera"),
    ("sim-out-exists", sim_main, "--out {w}/existing --no-render", "exists already"),
    ("sim-export-exists", sim_main, "--out {w}/o2 --export-i24v {w}/existing", "exists already"),
    ("sim-seed", sim_main, "--out {w}/o1 --seed -3", "argument --seed: must be >= 0"),
    ("sim-duration", sim_main, "--out {w}/o1 --duration 0", "argument --duration: must be > 0"),
    ("sim-duration-text", sim_main, "--out {w}/o1 --duration soon", "not a number"),
    # i24-track
    ("track-no-bag", main_track, "{w}/nothing --out {w}/o1", "no such file or folder"),
    ("track-out-exists", main_track, "{bag} --out {w}/existing --quiet", "exists"),
    ("track-step", main_track, "{bag} --out {w}/o1 --step-s 5", "--step-s must be in [0, 1]"),
    ("track-strict", main_track, "{w}/cutbag --out {w}/o1 --quiet --strict", "truncated"),
    ("bench-cut-truth", main_bench, "{w}/cutbag --out {w}/o1 --quiet", "the truth must be whole"),
    ("track-tracker", main_track, "{bag} --out {w}/o1 --tracker best", "invalid choice"),
    ("track-calibration", main_track, "{bag} --out {w}/o1 --calibration {w}/scen",
     "not a calibration folder"),
    ("track-series", main_track, "{bag} --out {w}/o1 --homographies {w}/nothing --quiet",
     "no such file or folder"),
    ("track-not-a-bag", main_track, "{w}/scen --out {w}/o1 --quiet", "not a rosbag2 folder"),
    # i24-eval
    ("eval-no-tracks", main_eval, "{w}/nothing --truth {bag}", "no such file or folder"),
    ("eval-not-tracks", main_eval, "{bag} --truth {bag}", "no tracks on /i24/tracks"),
    ("eval-no-truth", main_eval, "{tracks} --truth {tracks}", "no truth on /i24/truth/tracks"),
    ("eval-no-gps", main_eval, "{tracks} --gps {tracks}", "no GPS truth"),
    ("eval-truncated", main_eval, "{w}/tracks/cut --truth {bag}", "file ends early"),
    ("eval-nan", main_eval, "{w}/tracks/nan --truth {bag}", "non-finite x"),
    ("eval-inf", main_eval, "{w}/tracks/inf --truth {bag}", "non-finite speed"),
    ("eval-negative", main_eval, "{w}/tracks/negative --truth {bag}", "negative height"),
    ("eval-other-scenario", main_eval, "{w}/tracks/other --truth {bag}", "another scenario"),
    ("eval-x-range", main_eval, "{tracks} --truth {bag} --x-range 10 5",
     "LO must be below HI"),
    ("eval-x-range-inf", main_eval, "{tracks} --truth {bag} --x-range 0 inf", "must be finite"),
    ("eval-both-truths", main_eval, "{tracks} --truth {bag} --gps {bag}", "not allowed with"),
    ("eval-json-folder", main_eval, "{tracks} --truth {bag} --json {w}/nowhere/s.json",
     "--json: folder"),
    ("eval-detections", main_eval, "{tracks} --truth {bag} --detections {tracks}",
     "no detections"),
    # i24-bench-trackers
    ("bench-no-bag", main_bench, "{w}/nothing --out {w}/o1", "no such file or folder"),
    ("bench-step", main_bench, "{bag} --out {w}/o1 --step-s -1", "--step-s must be in"),
    ("bench-no-gps", main_bench, "{bag} --out {w}/o1 --gps {tracks}", "no GPS truth"),
    ("bench-no-truth", main_bench, "{bag} --out {w}/o1 --truth {tracks}", "no truth"),
    ("bench-tracker", main_bench, "{bag} --out {w}/o1 --trackers nope", "invalid choice"),
    # i24-i24v
    ("i24v-missing", i24v_main, "import {w}/nowhere --out {w}/o1", "no such release folder"),
    ("i24v-out-exists", i24v_main, "import {w}/rel --out {w}/existing", "exists already"),
    ("i24v-part", i24v_main, "import {w}/rel --out {w}/o1 --only gps,bogus", "bogus"),
    ("i24v-columns", i24v_main, "import {w}/rel --out {w}/o3 --only gps",
     "final_gps.csv: missing column(s) roadway y"),
    ("i24v-value", i24v_main, "import {w}/rel --out {w}/o4 --only manual",
     "final_manual.csv: line 2: column 'timestamp'"),
    ("i24v-not-text", i24v_main, "import {w}/rel_text --out {w}/o13 --only manual",
     "final_manual.csv: not a text (UTF-8) CSV file"),
    ("i24v-shape", i24v_main, "import {w}/rel --out {w}/o5 --only homographies --roadway "
     "{bag}/calibration", "P_P01C01_EB.npy: shape (4, 4) is not 3 x 4"),
    ("i24v-no-roadway", i24v_main, "import {w}/rel --out {w}/o6 --only homographies",
     "need --roadway"),
    ("i24v-detections", i24v_main, "import {w}/rel --out {w}/o7 --only detections",
     "final_detections.npy: shape (5, 7)"),
    ("i24v-classes", i24v_main, "import {w}/rel_classes --out {w}/o8 --only detections",
     "not class ids 0..255"),
    ("i24v-hostile", i24v_main, "import {w}/rel --out {w}/o9 --only redactions",
     "refused global posix.system"),
    ("i24v-gps-pickle", i24v_main, "import {w}/rel_classes --out {w}/o10 --only gps",
     "missing"),
    ("i24v-results", i24v_main, "import {w}/rel --out {w}/o11 --only tracks",
     "SORT_results.cpkl: tracklet 0: shape (3, 4)"),
    ("i24v-origin", i24v_main, "import {w}/rel --out {w}/o12 --time-origin-ns -5",
     "--time-origin-ns must be >= 0"),
    ("i24v-export-suffix", i24v_main, "export {tracks} --out {w}/t.csv", "unknown export"),
    ("i24v-export-exists", i24v_main, "export {tracks} --out {w}/existing/keep.txt",
     "exists already"),
    ("i24v-export-truncated", i24v_main, "export {w}/tracks/cut --out {w}/t.npy",
     "file ends early"),
    ("i24v-export-nan", i24v_main, "export {w}/tracks/nan --out {w}/t2.npy", "non-finite x"),
    # i24-calib
    ("calib-missing", calib_main, "report {w}/nowhere", "no such calibration folder"),
    ("calib-not-calib", calib_main, "report {w}/scen", "not a calibration folder"),
    ("calib-truncated", calib_main, "report {w}/cal_trunc",
     "cal_trunc/calibration.json: not valid JSON"),
    ("calib-key", calib_main, "report {w}/cal_key", "cal_key/calibration.json: eb_side: missing"),
    ("calib-shape", calib_main, "fit {w}/cal_shape --out {w}/o1",
     "cal_shape/calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3"),
    ("calib-convert-key", calib_main, "convert {w}/cal_key {w}/existing/keep.txt {w}/o1.csv "
     "--from state --to roadway", "cal_key/calibration.json: eb_side: missing"),
    ("track-calibration-key", main_track, "{bag} --out {w}/o1 --calibration {w}/cal_key",
     "cal_key/calibration.json: eb_side: missing"),
    ("track-calibration-shape", main_track, "{bag} --out {w}/o1 --calibration {w}/cal_shape",
     "calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3"),
    # bag metadata.yaml: bad YAML, a missing key
    ("eval-bad-yaml", main_eval, "{w}/yamlbag --truth {bag}",
     "yamlbag/metadata.yaml: not valid YAML (line "),
    ("track-bad-yaml", main_track, "{w}/yamlbag --out {w}/o1 --quiet",
     "yamlbag/metadata.yaml: not valid YAML (line "),
    ("eval-yaml-key", main_eval, "{w}/keybag --truth {bag}",
     "keybag/metadata.yaml: rosbag2_bagfile_information.relative_file_paths: missing"),
    # i24-detect, i24-train, i24-eval-detector (options checked before any model loads)
    ("detect-score", detect_main, "{bag} --out {w}/o1 --score 1.5", "--score must be in"),
    ("detect-batch", detect_main, "{bag} --out {w}/o1 --batch 0", "--batch must be >= 1"),
    ("train-minutes", train_main, "{bag} --out {w}/m.pt --minutes 0",
     "argument --minutes: must be > 0"),
    ("train-batch", train_main, "{bag} --out {w}/m.pt --batch 0", "argument --batch"),
    ("train-lr", train_main, "{bag} --out {w}/m.pt --lr nan", "must be finite"),
    ("train-size", train_main, "{bag} --out {w}/m.pt --size 0 10", "argument --size"),
    ("eval-detector-every", eval_detector_main, "{w}/m.pt {bag} --every 0",
     "argument --every: must be >= 1"),
    # i24-redact
    ("redact-no-images", redact_main, "{bag} --out {w}/o1 --quiet",
     "has no /i24/<cam>/image/compressed topics to redact"),
    ("redact-no-bag", redact_main, "{w}/nothing --out {w}/o1", "nothing"),
    ("redact-out-exists", redact_main, "{bag} --out {w}/existing", "exists already"),
    ("redact-margin", redact_main, "{bag} --out {w}/o1 --margin-px -1",
     "bad option: margin_px: must be in [0, 50], got -1.0"),
    ("redact-polygons-missing", redact_main, "{bag} --out {w}/o1 --polygons {w}/none.json",
     "none.json: cannot read"),
    # i24-deploy
    ("deploy-missing", deploy_main, "{w}/nothing.yaml", "nothing.yaml"),
    ("deploy-not-yaml", deploy_main, "{w}/deploy_tab.yaml", "deploy_tab.yaml: not valid YAML"),
    ("deploy-hosts-list", deploy_main, "{w}/deploy_bad.yaml",
     "deploy_bad.yaml: hosts: must be a mapping, got list"),
    ("deploy-unknown-host", deploy_main, "{w}/deploy_ok.yaml --host cam7",
     "no host 'cam7' (hosts: cam1)"),
    ("deploy-start-no-host", deploy_main, "{w}/deploy_ok.yaml --start", "--start needs --host"),
    ("deploy-list-header", deploy_main, "--from-assignment {w}/cams.list --calibration "
     "{bag}/calibration", "cams.list: line 1: expected the header"),
    ("deploy-list-no-calibration", deploy_main, "--from-assignment {w}/cams.list",
     "--from-assignment needs --calibration DIR"),
    # i24-label
    ("label-no-frame", label_main, "{bag}/calibration --camera P01C01 --frame {w}/none.jpg "
     "--out {w}/o1", "none.jpg: no such frame file"),
    ("label-out-exists", label_main, "{bag}/calibration --camera P01C01 --frame "
     "{w}/notnpy.npy --out {w}/existing", "exists already: give a new folder"),
    ("label-camera", label_main, "{bag}/calibration --camera P09C09 --frame {w}/notnpy.npy "
     "--out {w}/o1", "no camera-side P09C09_EB in the calibration"),
]


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_there_are_enough_cases() -> None:
    assert len(CASES) >= 60
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(world: World, case: tuple[str, Main, str, str],
                   capsys: pytest.CaptureFixture[str]) -> None:
    name, main, argv, expected = case
    args = argv.format(w=world.root, bag=world.bag, tracks=world.tracks).split()
    before = _snapshot(world.root)
    try:
        code = main(args)
    except SystemExit as exc:             # argparse refuses before the command runs
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2, f"{name}: exit code {code}\n{out}\n{err}"
    assert "Traceback" not in err + out
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, f"{name}: {err}"
    assert expected in errors[0], f"{name}: {errors[0]!r} lacks {expected!r}"
    after = _snapshot(world.root)
    lost = [p for p, data in before.items() if after.get(p) != data]
    assert not lost, f"{name}: changed or lost {lost[:3]}"
    for out_dir in ("o1", "o2"):
        assert not (world.root / out_dir).exists(), f"{name}: left {out_dir}"


#: the cases of loader failures: the whole of stderr is the one error line
ONE_LINE = ["calib-truncated", "calib-key", "calib-shape", "calib-convert-key",
            "track-calibration-key", "track-calibration-shape", "eval-bad-yaml",
            "track-bad-yaml", "eval-yaml-key", "sim-yaml"]


@pytest.mark.parametrize("case", [c for c in CASES if c[0] in ONE_LINE],
                         ids=[c[0] for c in CASES if c[0] in ONE_LINE])
def test_a_loader_failure_is_exactly_one_stderr_line(world: World,
                                                     case: tuple[str, Main, str, str],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    name, main, argv, expected = case
    code = main(argv.format(w=world.root, bag=world.bag, tracks=world.tracks).split())
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1, f"{name}: {err!r}"
    assert "error: " in err and expected in err


def test_a_truncated_detection_bag_is_tracked_with_a_warning(world: World, tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]
                                                             ) -> None:
    assert main_track([str(world.root / "cutbag"), "--out", str(tmp_path / "t"),
                       "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "ends early" in err and "--strict refuses it" in err
