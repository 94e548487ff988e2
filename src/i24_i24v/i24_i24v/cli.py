"""``i24-i24v``: the I-24 Video release in and out.

    i24-i24v import RELEASE --out DIR [--only PART,...] [--roadway CALIB]
                    [--time-origin-ns NS] [--quiet]
    i24-i24v export TRACKS --out FILE.npy|FILE.json|FILE.jsonl [--time-origin-ns NS]

``import`` writes into DIR (each part alone; a part that fails is reported and the others
still import; the exit code is 2 if any failed):

    calibration/    the reference homographies with the roadway of CALIB (own format)
    homographies/   static + dynamic series bag (i24-homography-server, i24-track
                    --homographies)
    detections/     roadway detection-set bag (i24-track, i24-bench-trackers)
    gps/, manual/   truth bags on /i24/gps/tracks (i24-eval --gps)
    tracks/<run>/   the authors' published runs as tracks bags (i24-eval)
    redactions.json polygons with start / end times per camera
    import.json     what was imported, counts, the pixel scale found, every problem
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from i24_calib.calibration import Calibration
from i24_calib.reestimate.series import write_series
from i24_i24v.detections import import_detections
from i24_i24v.export import export_tracks
from i24_i24v.homographies import import_homographies
from i24_i24v.layout import PARTS, Release
from i24_i24v.redactions import import_redactions
from i24_i24v.trajectories import (
    MANUAL_COLUMNS,
    frames_from_rows,
    read_gps_csv,
    read_gps_pickle,
    read_results_pickle,
    write_frames,
)
from i24_msgs_py.cli import EXIT_USER_ERROR, one_line, run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import GPS_TOPIC, TRACKS_TOPIC
from i24_track.eval_inputs import load_tracks

__all__ = ["main"]


def _manifest(folder: Path, release_id: str, extra: dict[str, Any] | None = None) -> None:
    (folder / "manifest.json").write_text(json.dumps({"id": release_id, **(extra or {})},
                                                     indent=1))


class _Importer:
    """One import run: each part a method returning a one-line summary."""

    def __init__(self, release: Release, out: Path, roadway: Path | None, origin_ns: int,
                 progress: bool) -> None:
        self.release, self.out, self.roadway = release, out, roadway
        self.origin_ns, self.progress = origin_ns, progress
        self.id = f"i24v:{release.root.resolve().name}"
        self.report: dict[str, Any] = {"release": str(release.root), "id": self.id,
                                       "time_origin_ns": origin_ns, "parts": {}}
        self.det_range: tuple[int, int] | None = None

    def homographies(self) -> str:
        if self.roadway is None:
            raise I24Error("homographies need --roadway CALIB: the calibration folder whose "
                           "median spline defines the roadway coordinates (e.g. "
                           "../shared/data/i24/calibration_P01_P40)")
        result = import_homographies(self.release, Calibration.load(self.roadway),
                                     self.origin_ns)
        result.calibration.save(self.out / "calibration")
        n = write_series(self.out / "homographies", result.records) if result.records else 0
        self.report["parts"]["homographies"] = {
            "pixels_found": result.found, "sides": len(result.calibration.sides),
            "undefined_sides": result.undefined, "series_records": n,
            "problems": result.problems,
            "median_field_of_view_reach": (sorted(result.reach.values())[len(result.reach)
                                                                         // 2]
                                           if result.reach else None)}
        undefined = f"; undefined (NaN, never used): {', '.join(result.undefined)}" \
            if result.undefined else ""
        if result.problems:    # the good sides are written; the part still counts as failed
            for problem in result.problems[1:]:
                print(f"i24-i24v: homographies: warning: {problem}", file=sys.stderr)
            raise I24Error(f"{len(result.problems)} file(s) not imported (the other "
                           f"{len(result.calibration.sides)} sides are): {result.problems[0]}")
        return (f"{len(result.calibration.sides)} sides, matrices in {result.found} pixels "
                f"(imported as 1080p video pixels), {n} series records{undefined}")

    def detections(self) -> str:
        folder = self.out / "detections"
        r = import_detections(self.release.detections, folder, self.origin_ns, self.progress)
        self.det_range = (r.first_ns, r.last_ns)
        _manifest(folder, self.id, {"detections_range_ns": [r.first_ns, r.last_ns]})
        self.report["parts"]["detections"] = r.__dict__
        return (f"{r.rows:,} rows -> {r.messages:,} messages"
                f"{', sorted by time on the way' if r.sorted_on_the_way else ''}"
                f"{f', {r.dropped} non-finite rows dropped' if r.dropped else ''}")

    def _truth(self, name: str, rows: dict[str, Any], source: Path) -> str:
        frames = frames_from_rows(rows, self.origin_ns, str(source))
        folder = self.out / name
        write_frames(folder, GPS_TOPIC, frames)
        extra: dict[str, Any] = {"source": str(source)}
        if self.det_range is not None:
            extra["detections_range_ns"] = list(self.det_range)
        _manifest(folder, self.id, extra)
        vehicles = len({int(i) for f in frames for i in f.ids})
        self.report["parts"][name] = {"rows": len(rows["t"]), "objects": vehicles}
        return f"{len(rows['t']):,} states of {vehicles} objects from {source.name}"

    def gps(self) -> str:
        csv_path = self.release.gps_csv
        rows = read_gps_csv(csv_path) if csv_path.is_file() else \
            read_gps_pickle(self.release.gps_pickle)
        return self._truth("gps", rows, csv_path if csv_path.is_file()
                           else self.release.gps_pickle)

    def manual(self) -> str:
        path = self.release.manual_csv
        return self._truth("manual", read_gps_csv(path, MANUAL_COLUMNS), path)

    def tracks(self) -> str:
        done = []
        for path in self.release.results:
            run = path.name.removesuffix("_results.cpkl")
            frames = frames_from_rows(read_results_pickle(path), self.origin_ns, str(path))
            folder = self.out / "tracks" / run
            folder.parent.mkdir(parents=True, exist_ok=True)
            write_frames(folder, TRACKS_TOPIC, frames)
            (folder / "source.json").write_text(json.dumps(
                {"detections": str(self.release.detections), "scenario": self.id,
                 "tracker": run}, indent=1))
            done.append(run)
        self.report["parts"]["tracks"] = {"runs": done}
        return f"{len(done)} runs: {', '.join(done)}"

    def redactions(self) -> str:
        n = import_redactions(self.release.redactions, self.out / "redactions.json",
                              self.origin_ns)
        self.report["parts"]["redactions"] = {"polygons": n}
        return f"{n} polygons"


def _parts(text: str | None) -> list[str]:
    if not text:
        return list(PARTS)
    chosen = [p.strip() for p in text.split(",") if p.strip()]
    bad = [p for p in chosen if p not in PARTS]
    if bad:
        raise I24Error(f"--only: unknown part(s) {', '.join(bad)} (parts: {', '.join(PARTS)})")
    return [p for p in PARTS if p in chosen]      # detections before the truth that cites it


def _cmd_import(args: argparse.Namespace) -> int:
    release = Release.open(args.release)
    if args.out.exists():
        raise I24Error(f"{args.out}: exists already; not overwriting")
    parts = _parts(args.only)
    args.out.mkdir(parents=True)
    importer = _Importer(release, args.out, args.roadway, args.time_origin_ns, not args.quiet)
    failed, done = [], []
    for part in parts:
        why = release.missing(part)
        if why:
            if args.only:
                failed.append(part)
                print(f"i24-i24v: {part}: error: {why}", file=sys.stderr)
            else:
                print(f"i24-i24v: {part}: skipped ({why})")
            importer.report["parts"][part] = {"skipped": why}
            continue
        t0 = time.perf_counter()
        step: Callable[[], str] = getattr(importer, part)
        try:
            summary = step()
        except (I24Error, OSError, ValueError) as exc:
            failed.append(part)
            importer.report["parts"][part] = {"error": str(exc)}
            print(f"i24-i24v: {part}: error: {one_line(exc)}", file=sys.stderr)
            continue
        done.append(part)
        print(f"i24-i24v: {part}: {summary} ({time.perf_counter() - t0:.1f} s)")
    (args.out / "import.json").write_text(json.dumps(importer.report, indent=1, default=str))
    print(f"i24-i24v: wrote {args.out}: imported {', '.join(done) or 'nothing'}"
          f"{'; failed ' + ', '.join(failed) if failed else ''}")
    return EXIT_USER_ERROR if failed else 0


def _cmd_export(args: argparse.Namespace) -> int:
    if args.out.exists():
        raise I24Error(f"{args.out}: exists already; not overwriting")
    frames = load_tracks(args.tracks).frames
    n = export_tracks(frames, args.out, args.time_origin_ns)
    what = "state rows" if args.out.suffix == ".npy" else "trajectory documents"
    print(f"i24-i24v: wrote {n:,} {what} to {args.out}")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-i24v", description="the I-24 Video release: import "
                                "into the project's bags, export tracks to its formats")
    sub = p.add_subparsers(dest="command", required=True)
    imp = sub.add_parser("import", help="import a release folder")
    imp.add_argument("release", type=Path)
    imp.add_argument("--out", type=Path, required=True, help="folder to create")
    imp.add_argument("--only", help=f"comma-separated parts ({', '.join(PARTS)})")
    imp.add_argument("--roadway", type=Path, help="calibration folder whose median spline "
                     "defines the roadway (needed for the homographies)")
    imp.add_argument("--time-origin-ns", type=int, default=0, metavar="NS",
                     help="added to every release time (s) to make a stamp (default 0)")
    imp.add_argument("--quiet", action="store_true", help="no progress bars")
    exp = sub.add_parser("export", help="export a tracks bag")
    exp.add_argument("tracks", type=Path)
    exp.add_argument("--out", type=Path, required=True,
                     help=".npy (state rows) or .json / .jsonl (trajectory documents)")
    exp.add_argument("--time-origin-ns", type=int, default=0, metavar="NS",
                     help="subtracted from every stamp to make the times (s)")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    if args.time_origin_ns < 0:
        raise I24Error(f"--time-origin-ns must be >= 0, got {args.time_origin_ns}")
    return _cmd_import(args) if args.command == "import" else _cmd_export(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-i24v``."""
    return run_cli("i24-i24v", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
