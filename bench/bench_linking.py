"""Benchmark: the trackers online and after offline linking on issue #19's evaluation set.

The set (none of it seeds 0-99): the default scenario with seeds 100-102, a denser and
noisier variant (``scenarios/eval/dense.yaml``), one whose poles drift ten times as much,
tracked with the reference homographies (``eval/drift.yaml``), and the real I-24 geometry
of poles 10-14 (``eval/real.yaml``), each with seed 100 unless ``--seeds`` says otherwise;
simulated detections (frames not rendered).  Scenarios are generated into ``--bags`` where
missing (~15-60 s each).  For every tracker: HOTA, AssA, ID switches and IDs per truth
vehicle online and linked (``i24_track.linking``, its default costs, RTS-smoothed), the
ratio of each HOTA to the Oracle's, the issue's acceptance checks, and the linking time.
Writes ``linking.md``, ``linking.json`` and ``linking.png`` to ``--out``.

    .venv/bin/python bench/bench_linking.py [--trackers sort bytetrack_l2] [--out bench/out]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import matplotlib
import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import TRUTH_TOPIC
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps, run_tracker
from i24_track.eval_inputs import detections_time_range
from i24_track.evaluate import TrackScores
from i24_track.linking.relink import link_frames
from i24_track.scoring import score_frames
from i24_track.trackers import TRACKER_NAMES, make_tracker
from i24_track.trajectories import to_frames

matplotlib.use("Agg")
import matplotlib.pyplot as plt

REPO = Path(__file__).resolve().parents[1]
#: (name, scenario file, seed) of the evaluation set
SET = [("default s100", "default.yaml", 100), ("default s101", "default.yaml", 101),
       ("default s102", "default.yaml", 102), ("dense s100", "eval/dense.yaml", 100),
       ("drift s100", "eval/drift.yaml", 100), ("real s100", "eval/real.yaml", 100)]
#: the stage's ablation: smoothing alone, linking alone (gaps linear), both (the default)
VARIANTS = {"rts_only_": {"link": False}, "link_only_": {"link": True, "smooth": False},
            "linked_": {}}


def scenario_bag(folder: Path, scenario: str, seed: int) -> Path:
    """The scenario's bag in ``folder``, generated without frames if missing."""
    bag = folder / f"{Path(scenario).stem}_s{seed}"
    if not (bag / "metadata.yaml").is_file():
        generate(load_scenario(REPO / "scenarios" / scenario, render={"enabled": False}),
                 seed, bag, progress=False)
    return bag


def run_scenario(bag: Path, trackers: list[str]) -> dict[str, dict[str, float]]:
    """Every tracker online and linked on one scenario bag: its scores."""
    cal = Calibration.load(bag / "calibration")
    truth = [t for _, t in BagReader(bag).arrays([TRUTH_TOPIC])]
    stamps = [t.stamp_ns for t in truth]
    x_range = tuple(json.loads((bag / "manifest.json").read_text())["covered_x_ft"])
    det_range = detections_time_range(bag)
    steps = roadway_steps(bag, cal)
    sizes = {int(c): s for c, s in cal.class_sizes.items()}
    lo, hi = det_range
    vehicles = len({int(i) for t in truth if lo <= t.stamp_ns <= hi
                    for i in t.ids[(t.x >= x_range[0]) & (t.x <= x_range[1])]})
    out: dict[str, dict[str, float]] = {"truth": {"vehicles": vehicles}}
    for name in ["oracle", *trackers]:
        frames = to_frames(run_tracker(make_tracker(name, truth=truth, class_sizes=sizes),
                                       steps), stamps)
        row = _scores("", score_frames(truth, frames, det_range, x_range))  # type: ignore[arg-type]
        variants = {"rts_only_": {"link": False}} if name == "oracle" else VARIANTS
        for prefix, options in variants.items():
            t0 = time.perf_counter()
            changed, result = link_frames(frames, **options)
            if prefix == "linked_":
                row.update(link_s=time.perf_counter() - t0, tracklets=result.tracklets,
                           links=len(result.links))
            row.update(_scores(prefix, score_frames(truth, changed, det_range,  # type: ignore[arg-type]
                                                    x_range)))
        out[name] = row
    return out


def _scores(prefix: str, s: TrackScores) -> dict[str, float]:
    return {f"{prefix}{k}": float(getattr(s, k)) for k in ("hota", "det_a", "ass_a", "idsw",
                                                           "ids_per_gt")}


def table(results: dict[str, dict[str, dict[str, float]]], trackers: list[str]) -> str:
    """HOTA (and its ratio to the Oracle's) online, smoothed only, linked only, both; AssA,
    IDsw and IDs/GT online and with both."""
    lines = ["| scenario | tracker | HOTA | x Oracle | + RTS | + link | + link + RTS | "
             "x Oracle | AssA | IDsw | IDs/GT | AssA linked | IDsw | IDs/GT |",
             "|---" * 14 + "|"]
    for scen, rows in results.items():
        o = rows["oracle"]["hota"]
        r = rows["oracle"]
        lines.append(f"| {scen} | oracle | {o:.3f} | 1.000 | {r['rts_only_hota']:.3f} | | | | "
                     f"{r['ass_a']:.3f} | {r['idsw']:.0f} | {r['ids_per_gt']:.2f} | | | |")
        for name in trackers:
            r = rows[name]
            lines.append(
                f"| {scen} | {name} | {r['hota']:.3f} | {r['hota'] / o:.3f} | "
                f"{r['rts_only_hota']:.3f} | {r['link_only_hota']:.3f} | "
                f"{r['linked_hota']:.3f} | {r['linked_hota'] / o:.3f} | "
                f"{r['ass_a']:.3f} | {r['idsw']:.0f} | {r['ids_per_gt']:.2f} | "
                f"{r['linked_ass_a']:.3f} | {r['linked_idsw']:.0f} | "
                f"{r['linked_ids_per_gt']:.2f} |")
    return "\n".join(lines)


def checks(results: dict[str, dict[str, dict[str, float]]], trackers: list[str]) -> list[str]:
    """The issue's acceptance, per scenario."""
    out = []
    for scen, rows in results.items():
        o = rows["oracle"]["hota"]
        best = max(trackers, key=lambda n: rows[n]["hota"])
        best_l = max(trackers, key=lambda n: rows[n]["linked_hota"])
        l2, sort = rows.get("bytetrack_l2"), rows.get("sort")
        parts = [f"best online {best} {rows[best]['hota'] / o:.3f} x Oracle (>= 0.90: "
                 f"{rows[best]['hota'] / o >= 0.90})",
                 f"best linked {best_l} {rows[best_l]['linked_hota'] / o:.3f} (>= 0.95: "
                 f"{rows[best_l]['linked_hota'] / o >= 0.95})"]
        if l2 and sort:
            parts.append(f"L2 >= SORT online {l2['hota'] >= sort['hota']}, linked "
                         f"{l2['linked_hota'] >= sort['linked_hota']}")
        n = rows["truth"]["vehicles"]
        parts.append(f"ids per truth vehicle online {rows[best]['ids_per_gt']:.2f} (<= 1.2: "
                     f"{rows[best]['ids_per_gt'] <= 1.2}), linked "
                     f"{rows[best_l]['linked_ids_per_gt']:.2f} (<= 1.05: "
                     f"{rows[best_l]['linked_ids_per_gt'] <= 1.05}); ID switches per truth "
                     f"vehicle online {rows[best]['idsw'] / n:.2f}, linked "
                     f"{rows[best_l]['linked_idsw'] / n:.2f} ({n} vehicles)")
        out.append(f"{scen}: " + "; ".join(parts))
    return out


def plot(results: dict[str, dict[str, dict[str, float]]], trackers: list[str], path: Path
         ) -> None:
    scen = list(results)
    fig, ax = plt.subplots(figsize=(12, 4))
    width = 0.8 / (2 * len(trackers))
    for k, name in enumerate(trackers):
        on = [results[s][name]["hota"] / results[s]["oracle"]["hota"] for s in scen]
        li = [results[s][name]["linked_hota"] / results[s]["oracle"]["hota"] for s in scen]
        x = np.arange(len(scen)) + (2 * k - len(trackers)) * width
        ax.bar(x, on, width, label=f"{name} online")
        ax.bar(x + width, li, width, label=f"{name} linked")
    ax.axhline(0.95, color="k", lw=0.8, ls="--")
    ax.axhline(0.90, color="k", lw=0.8, ls=":")
    ax.set_xticks(np.arange(len(scen)), scen)
    ax.set_ylim(0.6, 1.05)
    ax.set_ylabel("HOTA / Oracle HOTA")
    ax.set_title("issue #19 evaluation set: online and linked (dashed 0.95, dotted 0.90)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trackers", nargs="+", default=[n for n in TRACKER_NAMES
                                                     if n != "oracle"])
    p.add_argument("--bags", type=Path, default=REPO / "bags" / "eval")
    p.add_argument("--out", type=Path, default=REPO / "bench" / "out")
    p.add_argument("--only", nargs="+", help="scenario names of the set to run")
    args = p.parse_args()
    args.bags.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    results = {}
    for name, scenario, seed in SET:
        if args.only and name not in args.only:
            continue
        t0 = time.perf_counter()
        results[name] = run_scenario(scenario_bag(args.bags, scenario, seed), args.trackers)
        print(f"{name}: {time.perf_counter() - t0:.0f} s", flush=True)
    text = table(results, args.trackers)
    lines = checks(results, args.trackers)
    link_s = [r[n]["link_s"] for r in results.values() for n in args.trackers]
    timing = (f"linking: median {statistics.median(link_s):.2f} s per run "
              f"(max {max(link_s):.2f} s)")
    print(text, *lines, timing, sep="\n")
    (args.out / "linking.md").write_text("\n".join([text, "", *lines, "", timing]) + "\n")
    (args.out / "linking.json").write_text(json.dumps(results, indent=1))
    plot(results, args.trackers, args.out / "linking.png")
    print(f"wrote {args.out / 'linking.md'}, linking.json, linking.png")


if __name__ == "__main__":
    main()
