"""Command lines of i24_track.

    i24-track BAG --tracker NAME --out TRACKS [--calibration DIR] [--homographies SERIES]
              [--step-s SECONDS] [--link [--link-config FILE] [--no-smooth]] [--quiet]
              [--strict]
    i24-eval TRACKS (--truth BAG | --gps BAG) [--detections BAG] [--x-range LO HI]
             [--json FILE] [--plots DIR] [--why] [--allow-truncated] [--drop-nonfinite]
             [--force]
    i24-bench-trackers BAG --out DIR [--trackers NAME ...] [--truth BAG] [--quiet]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cli import run_cli
from i24_msgs_py.cli_args import number
from i24_msgs_py.errors import I24Error
from i24_msgs_py.time_space import TimeSpaceRaster
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC, TRUTH_TOPIC
from i24_track.batch import (
    TrackRun,
    has_roadway_detections,
    stream_roadway_detection_steps,
    stream_roadway_steps,
    track_to_bags,
)
from i24_track.eval_inputs import (
    check_same_scenario,
    detections_time_range,
    gps_topic_or_truth,
    load_tracks,
    load_truth,
    write_source,
)
from i24_track.eval_stream import stream_frames
from i24_track.linking.bags import LinkRun, link_bag
from i24_track.linking.cli import add_link_arguments, link_config, report
from i24_track.linking.linker import LinkConfig
from i24_track.plots import error_plot, time_space_plot, why_plot
from i24_track.projection import ProjectionStats
from i24_track.scored_pairs import first_state_stamp
from i24_track.scoring import ScoreOptions, score_bags
from i24_track.step import Step
from i24_track.trackers import TRACKER_NAMES, KalmanTracker, make_tracker
from i24_track.why import CAUSES, CameraEdges, explain_switches

__all__ = ["main_bench", "main_eval", "main_track"]


def _covered(bag: Path, override: Sequence[float] | None) -> tuple[float, float]:
    if override:
        return float(override[0]), float(override[1])
    manifest = bag / "manifest.json"
    covered = json.loads(manifest.read_text()).get("covered_x_ft") if manifest.is_file() \
        else None
    if covered:
        return float(covered[0]), float(covered[1])
    return 0.0, 23_000.0  # the seed's evaluation range


def _calibration(bag: Path, path: Path | None) -> Calibration | None:
    """The calibration that projects the bag's image boxes (``path``, else the bag's);
    None for a bag of roadway detections without ``path``."""
    if path is None and has_roadway_detections(bag):
        return None
    return Calibration.load(path or bag / "calibration")


def _class_sizes(cal: Calibration | None) -> dict[int, tuple[float, float, float]] | None:
    """The calibration's fitted class sizes, the tracker's size priors (None: the
    tracker's defaults)."""
    return None if cal is None else {int(c): size for c, size in cal.class_sizes.items()}


def _steps(bag: Path, cal: Calibration | None, homographies: Sequence[Path] = (),
           step_s: float = 0.0, progress: bool = True, strict: bool = False,
           stats: ProjectionStats | None = None) -> Iterator[Step]:
    """The bag's detections as a stream of roadway steps (what every tracker then runs on):
    per-camera image boxes projected with the calibration, or fused roadway boxes as they
    are.  A truncated bag or a bad chunk is a warning once the stream ends (``strict``: an
    error)."""
    stats = stats if stats is not None else ProjectionStats()
    if cal is None:
        if homographies:
            raise I24Error(f"{bag}: holds roadway detections already; --homographies applies "
                           "to per-camera image boxes only")
        yield from stream_roadway_detection_steps(bag, step_s, progress, strict, stats)
    else:
        records = [r for path in homographies
                   for _, r in BagReader(path, strict=strict).arrays([HOMOGRAPHY_TOPIC])]
        yield from stream_roadway_steps(bag, cal, stats, records, step_s, progress, strict)
    for problem in stats.problems:
        print(f"warning: {problem} (--strict refuses it)", file=sys.stderr)


def _rasters(bag: Path, names: Sequence[str]) -> dict[str, TimeSpaceRaster]:
    """Empty time-space rasters over the bag's time range and covered x range."""
    span = BagReader(bag).time_range()
    if span is None:
        raise I24Error(f"{bag}: no metadata.yaml, so no time range for --plots")
    duration = max((span[1] - span[0]) / 1e9, 1.0)
    x_range = _covered(bag, None)
    return {n: TimeSpaceRaster(span[0], duration, x_range) for n in names}


def _save_rasters(rasters: dict[str, TimeSpaceRaster], folder: Path, title: str
                  ) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    return [r.save_png(folder / f"time_space_{name}.png",
                       f"{title}: {name}" + (" (speed)" if name != "detections" else ""),
                       colour="count" if name == "detections" else "value")
            for name, r in rasters.items()]


def _check_out(path: Path) -> None:
    if path.exists():
        raise I24Error(f"{path}: exists already; not overwriting (remove it or choose "
                       "another)")


def _cmd_track(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-track", description="offline batch tracking of a "
                                "bag's detections")
    p.add_argument("bag", type=Path)
    p.add_argument("--tracker", default="bytetrack_l2", choices=TRACKER_NAMES)
    p.add_argument("--out", type=Path, required=True, help="tracks bag to create")
    p.add_argument("--calibration", type=Path, help="default: BAG/calibration")
    p.add_argument("--homographies", type=Path, action="append", default=[], metavar="SERIES",
                   help="homography series bag (i24-calib reestimate), used where it covers a "
                        "stamp (repeatable)")
    p.add_argument("--step-s", type=float, default=0.0, metavar="SECONDS",
                   help="tracker step for unsynchronized cameras: the boxes of each interval "
                        "form one step, each compared at its own stamp (default 0: one step "
                        "per stamp)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--strict", action="store_true",
                   help="refuse a truncated bag or a chunk that fails its CRC (default: warn)")
    p.add_argument("--plots", type=Path, metavar="DIR", help="time-space diagrams of the "
                   "detections and of the tracks (seed Fig. 15/16), rasterized")
    p.add_argument("--link", action="store_true", help="then link the tracklets into "
                   "trajectories and smooth them (i24-link): OUT holds the linked tracks")
    add_link_arguments(p)
    args = p.parse_args(argv)
    if not 0.0 <= args.step_s <= 1.0:
        raise I24Error(f"--step-s must be in [0, 1] s, got {args.step_s}")
    _check_out(args.out)
    linking = link_config(args) if args.link else None   # a bad file fails before tracking
    rasters = _rasters(args.bag, ["detections", args.tracker]) if args.plots else {}
    stats = ProjectionStats()
    cal = _calibration(args.bag, args.calibration)
    steps = _steps(args.bag, cal, args.homographies, args.step_s,
                   progress=not args.quiet, strict=args.strict, stats=stats)
    truth = load_truth(args.bag) if args.tracker == "oracle" else None
    tracker = make_tracker(args.tracker, truth=truth, class_sizes=_class_sizes(cal))
    run, linked = _track_and_link(args, tracker, steps, rasters, linking)
    print(f"i24-track: {args.tracker}: {run.boxes} boxes ({stats.dropped or 'none'} dropped "
          f"in projection) -> {run.ids} tracks in {run.seconds:.1f} s "
          f"({run.boxes_per_s:,.0f} boxes/s in the tracker)"
          + ("" if linking else f"; wrote {args.out}"))
    if linked is not None:
        print(report("i24-track --link", linked, args.out))
    if args.plots:
        for path in _save_rasters(rasters, args.plots, args.bag.name):
            print(f"plot: {path}")
    return 0


def _track_and_link(args: argparse.Namespace, tracker: KalmanTracker, steps: Iterator[Step],
                    rasters: dict[str, TimeSpaceRaster], linking: LinkConfig | None
                    ) -> tuple[TrackRun, LinkRun | None]:
    """Track into ``args.out``, or with ``linking`` into a temporary bag beside it that is
    then linked into ``args.out`` (and removed)."""
    args.out.parent.mkdir(parents=True, exist_ok=True)
    online = Path(tempfile.mkdtemp(prefix=f".{args.out.name}.", dir=args.out.parent)) \
        / "online" if linking else args.out
    try:
        run = track_to_bags({args.tracker: tracker}, steps, {args.tracker: online},
                            progress=not args.quiet, rasters=rasters)[args.tracker]
        write_source(online, args.bag, {"tracker": args.tracker})
        if linking is None:
            return run, None
        return run, link_bag(online, args.out, linking, smooth=not args.no_smooth,
                             progress=not args.quiet)
    finally:
        if linking:
            shutil.rmtree(online.parent, ignore_errors=True)


def _eval_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-eval", description="tracks vs truth: HOTA, CLEAR, "
                                "IDF1, ID switches, trajectory errors")
    p.add_argument("tracks", type=Path)
    truth = p.add_mutually_exclusive_group(required=True)
    truth.add_argument("--truth", type=Path, help="scenario bag with the exact truth")
    truth.add_argument("--gps", type=Path, help="bag with GPS truth on /i24/gps/tracks (a "
                       "simulated scenario, or i24-i24v import's gps/): the seed's App. 6.1 "
                       "protocol (0.1 s grid, interpolation, unlabeled states not scored)")
    p.add_argument("--detections", type=Path, help="bag of the detections the tracks were "
                   "made from (the scored time range is the truth's within theirs; default: "
                   "the truth bag)")
    p.add_argument("--x-range", type=number(), nargs=2, metavar=("LO", "HI"))
    p.add_argument("--json", type=Path)
    p.add_argument("--plots", type=Path, help="folder for time_space.png and errors.png "
                   "(and why.png with --why)")
    p.add_argument("--why", action="store_true", help="attribute every ID switch and "
                   "fragmentation to a cause (merge, gap, camera hand-off, stop-and-go; "
                   "exact truth only; holds the frames in memory)")
    p.add_argument("--no-median-size", action="store_true",
                   help="keep each step's sizes (default: one median l, w, h per track)")
    p.add_argument("--allow-truncated", action="store_true",
                   help="score a tracks bag that was cut short (default: refused)")
    p.add_argument("--drop-nonfinite", action="store_true",
                   help="drop (and count) NaN / inf track states instead of refusing the bag")
    p.add_argument("--force", action="store_true",
                   help="score against truth of another scenario than the tracks' detections")
    return p


def _strict_json(doc: dict[str, object]) -> str:
    """JSON without NaN / inf (as null), so any JSON parser reads it."""
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in doc.items()}
    return json.dumps(clean, indent=1, allow_nan=False)


def _cmd_eval(argv: Sequence[str] | None) -> int:
    args = _eval_parser().parse_args(argv)
    if args.json and not args.json.parent.is_dir():
        raise I24Error(f"--json: folder {args.json.parent} does not exist")
    if args.x_range and not args.x_range[0] < args.x_range[1]:
        raise I24Error(f"--x-range: LO must be below HI, got {args.x_range[0]} "
                       f"{args.x_range[1]}")
    if args.why and not args.truth:
        raise I24Error("--why needs --truth (the exact truth of every vehicle)")
    truth_bag = args.truth or args.gps
    check_same_scenario(args.tracks, truth_bag, args.force)
    gps_topic = gps_topic_or_truth(args.gps) if args.gps else None
    if args.truth and first_state_stamp(stream_frames(args.truth, TRUTH_TOPIC,
                                                      check=False)) is None:
        raise I24Error(f"{args.truth}: no truth on {TRUTH_TOPIC}")
    det_range = detections_time_range(args.detections or truth_bag)
    x_range = _covered(truth_bag, args.x_range)
    options = ScoreOptions(gps=bool(args.gps), truth_topic=gps_topic or TRUTH_TOPIC,
                           median_size=not args.no_median_size, per_vehicle=bool(args.plots),
                           keep_frames=bool(args.plots), allow_truncated=args.allow_truncated,
                           drop_nonfinite=args.drop_nonfinite)
    run = score_bags(args.tracks, truth_bag, det_range, x_range, options)
    n_steps, n_dropped, problems = run.steps, run.dropped_nonfinite, run.problems
    scores, errors, per_vehicle = (run.evaluation.scores, run.evaluation.errors,
                                   run.evaluation.per_vehicle)
    truth, tracks = run.truth_frames, run.track_frames
    for problem in problems:
        print(f"i24-eval: warning: {problem}", file=sys.stderr)
    dropped = f", {n_dropped} non-finite states dropped" if n_dropped else ""
    print(f"x in {x_range} ft, {n_steps} steps{dropped}: {scores.row()}")
    print(f"matched pairs {errors.pairs}: mean |x| {errors.x:.2f} ft, |y| {errors.y:.2f} ft, "
          f"|speed| {errors.speed:.2f} ft/s")
    if run.span is not None and (args.plots or args.why):   # exact truth: read again
        lo, hi = run.span
        truth = [t for t in load_truth(truth_bag) if lo <= t.stamp_ns <= hi]
        tracks = load_tracks(args.tracks, allow_truncated=True,
                             drop_nonfinite=args.drop_nonfinite).frames
    why = _why(truth, tracks, truth_bag, x_range, args.plots) if args.why else None
    if args.json:
        args.json.write_text(_strict_json({
            **scores.__dict__, "x_error_ft": errors.x, "y_error_ft": errors.y,
            "speed_error_ft_s": errors.speed, "steps": n_steps,
            "protocol": "gps" if args.gps else "truth",
            "dropped_nonfinite": n_dropped, "truncated": bool(problems),
            **({"why": why} if why else {})}))
    if args.plots:   # the time-space figure holds the frames (small runs)
        args.plots.mkdir(parents=True, exist_ok=True)
        time_space_plot(truth, tracks, x_range, args.plots / "time_space.png",
                        args.tracks.name)
        error_plot(per_vehicle, args.plots / "errors.png")
        print(f"plots: {args.plots / 'time_space.png'}, {args.plots / 'errors.png'}")
    return 0


def _why(truth: list[TracksArray], tracks: list[TracksArray], truth_bag: Path,
         x_range: tuple[float, float], plots: Path | None) -> dict[str, object]:
    """Print (and plot) the causes of the ID switches and fragmentations; their counts."""
    cal = truth_bag / "calibration"
    edges = CameraEdges.from_calibration(Calibration.load(cal)) if cal.is_dir() else None
    events = explain_switches(truth, tracks, x_range, edges)
    counts = {kind: events.counts(kind) for kind in ("switch", "fragment")}
    print(f"{'cause':<12} {'switches':>8} {'fragments':>9}")
    for cause in CAUSES:
        print(f"{cause:<12} {counts['switch'][cause]:>8} {counts['fragment'][cause]:>9}")
    sides = events.by_side()
    if sides:
        print("most hand-off switches: " + ", ".join(f"{n} {k}" for n, k in sides))
    elif edges is None:
        print(f"(no {cal}: hand-offs not told apart)")
    if plots:
        plots.mkdir(parents=True, exist_ok=True)
        why_plot(events, x_range, plots / "why.png")
        print(f"plot: {plots / 'why.png'}")
    return {"switches": counts["switch"], "fragments": counts["fragment"],
            "hand_off_switches_by_side": dict(sides)}


def _cmd_bench(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-bench-trackers", description="all trackers on one "
                                "scenario, as a Markdown table (one median size per track, "
                                "as i24-eval)")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--trackers", nargs="+", default=list(TRACKER_NAMES), choices=TRACKER_NAMES)
    truth_arg = p.add_mutually_exclusive_group()
    truth_arg.add_argument("--truth", type=Path, help="scenario bag with the truth, where BAG "
                           "holds only detections (i24-detect's output); default: BAG")
    truth_arg.add_argument("--gps", type=Path, help="GPS truth bag (i24-i24v import's gps/, "
                           "or a scenario): scored with the seed's App. 6.1 protocol")
    p.add_argument("--step-s", type=float, default=0.0, metavar="SECONDS",
                   help="tracker step for unsynchronized detections (as i24-track)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--strict", action="store_true",
                   help="refuse a truncated bag or a chunk that fails its CRC (default: warn)")
    args = p.parse_args(argv)
    if not 0.0 <= args.step_s <= 1.0:
        raise I24Error(f"--step-s must be in [0, 1] s, got {args.step_s}")
    truth_bag = args.gps or args.truth or args.bag
    truth = load_truth(truth_bag, gps_topic_or_truth(truth_bag) if args.gps else TRUTH_TOPIC)
    x_range = _covered(truth_bag, None)
    det_range = detections_time_range(args.bag)
    options = ScoreOptions(gps=bool(args.gps),
                           truth_topic=gps_topic_or_truth(truth_bag) if args.gps
                           else TRUTH_TOPIC)
    args.out.mkdir(parents=True, exist_ok=True)
    lines = ["| tracker | HOTA | DetA | AssA | MOTA | IDF1 | Recall | IDs/GT | IDsw | det/s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    results = {}
    outs = {name: args.out / "tracks" / name for name in args.trackers}
    for out in outs.values():
        _check_out(out)
    (args.out / "tracks").mkdir(exist_ok=True)
    cal = _calibration(args.bag, None)
    trackers = {name: make_tracker(name, truth=truth, class_sizes=_class_sizes(cal))
                for name in args.trackers}
    steps = _steps(args.bag, cal, step_s=args.step_s, progress=not args.quiet,
                   strict=args.strict)   # made once, each step given to every tracker
    rasters = _rasters(args.bag, ["detections", *args.trackers])
    runs = track_to_bags(trackers, steps, outs, progress=not args.quiet, rasters=rasters)
    figures = _save_rasters(rasters, args.out / "figures", args.bag.name)
    for name in args.trackers:
        s = score_bags(outs[name], truth_bag, det_range, x_range, options).evaluation.scores
        rate = runs[name].boxes_per_s
        results[name] = {**s.__dict__, "det_per_s": rate}
        lines.append(f"| {name} | {s.hota:.3f} | {s.det_a:.3f} | {s.ass_a:.3f} | "
                     f"{s.mota:.3f} | {s.idf1:.3f} | {s.recall:.3f} | {s.ids_per_gt:.2f} | "
                     f"{s.idsw} | {rate:,.0f} |")
    table = "\n".join(lines)
    (args.out / "trackers.md").write_text(table + "\n")
    (args.out / "trackers.json").write_text(json.dumps(results, indent=1))
    print(table)
    print(f"wrote {args.out / 'trackers.md'}, trackers.json and {len(figures)} figures in "
          f"{args.out / 'figures'}")
    return 0


def main_track(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-track``."""
    return run_cli("i24-track", _cmd_track, argv)


def main_eval(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-eval``."""
    return run_cli("i24-eval", _cmd_eval, argv)


def main_bench(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-bench-trackers``."""
    return run_cli("i24-bench-trackers", _cmd_bench, argv)


if __name__ == "__main__":
    sys.exit(main_track())
