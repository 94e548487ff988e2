"""Benchmark: the six trackers on the default scenario's two detection sets (issue 5) -- the
simulated detector's (what the tests pin) and the shipped RetinaNet's on the rendered frames
(what the graph's ``i24-detector`` publishes in model mode).

Generates the rendered scenario into ``--bag`` and runs ``i24-detect`` into ``<bag>_model``
where they are missing (about 5 + 5 minutes on 2 cores), tracks each set with every tracker
under the reference homographies, and prints HOTA, DetA, AssA, MOTA, IDF1, Recall, IDs/GT
(one median size per track, the seed's protocol) with the orderings of the issue; writes
``trackers_model.md``, ``.json`` and a bar chart PNG to ``--out``.

    .venv/bin/python bench/bench_trackers_model.py [--seed 0] [--bag bags/default_render_s0]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration
from i24_detect.detect_bag import detect_bag
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import TRUTH_TOPIC
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps, run_tracker
from i24_track.eval_inputs import detections_time_range
from i24_track.evaluate import TrackScores
from i24_track.scoring import score_frames
from i24_track.trackers import TRACKER_NAMES, make_tracker
from i24_track.trajectories import to_frames

REPO = Path(__file__).resolve().parents[1]
COLUMNS = ("hota", "det_a", "ass_a", "mota", "idf1", "recall", "ids_per_gt")


def score_set(detections: Path, truth: list, x_range: tuple[float, float]
              ) -> dict[str, TrackScores]:
    """Every tracker on one detection bag (its calibration: the reference homographies)."""
    steps = roadway_steps(detections, Calibration.load(detections / "calibration"))
    stamps = [t.stamp_ns for t in truth]
    det_range = detections_time_range(detections)
    out = {}
    for name in TRACKER_NAMES:
        tracks = to_frames(run_tracker(make_tracker(name, truth=truth), steps), stamps)
        out[name] = score_frames(truth, tracks, det_range, x_range)   # i24-eval's protocol
    return out


def _orderings(s: dict[str, TrackScores]) -> str:
    l2 = s["bytetrack_l2"].hota
    beats = all(l2 >= s[n].hota for n in ("sort", "kiou", "iout"))
    bound = all(s["oracle"].hota >= v.hota for v in s.values())
    margin = l2 - max(s[n].hota for n in ("sort", "kiou"))
    return (f"ByteTrack-L2 >= SORT, KIOU, IOUT on HOTA: {beats} (L2 - best of SORT/KIOU: "
            f"{margin:+.4f}); Oracle >= every tracker: {bound}")


def _plot(results: dict[str, dict[str, TrackScores]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(results)
    x = np.arange(len(TRACKER_NAMES))
    for k, (label, scores) in enumerate(results.items()):
        ax.bar(x + k * width, [scores[n].hota for n in TRACKER_NAMES], width, label=label)
    ax.set_xticks(x + width * (len(results) - 1) / 2, TRACKER_NAMES)
    ax.set_ylabel("HOTA")
    ax.set_title("Default scenario, reference homographies")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="0 is held out (the model "
                        "was trained on seed 1)")
    parser.add_argument("--bag", type=Path)
    parser.add_argument("--out", type=Path, default=REPO / "out" / "trackers_model")
    args = parser.parse_args()
    bag = args.bag or REPO / "bags" / f"default_render_s{args.seed}"
    model = bag.with_name(bag.name + "_model")
    if not (bag / "truth.npz").is_file():
        generate(load_scenario(REPO / "scenarios" / "default.yaml"), args.seed, bag)
    if not (model / "calibration").is_dir():
        detect_bag(bag, model)
    truth = [t for _, t in BagReader(bag).arrays([TRUTH_TOPIC])]
    x_range = tuple(json.loads((bag / "manifest.json").read_text())["covered_x_ft"])
    results = {"simulated detector": score_set(bag, truth, x_range),
               "RetinaNet (i24-detect)": score_set(model, truth, x_range)}
    args.out.mkdir(parents=True, exist_ok=True)
    lines = []
    for label, scores in results.items():
        lines += [f"### {label} (seed {args.seed})", "",
                  "| tracker | HOTA | DetA | AssA | MOTA | IDF1 | Recall | IDs/GT |",
                  "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {n} | " + " | ".join(f"{getattr(s, c):.4f}" for c in COLUMNS) + " |"
                  for n, s in scores.items()]
        lines += ["", _orderings(scores), ""]
    text = "\n".join(lines)
    (args.out / "trackers_model.md").write_text(text)
    (args.out / "trackers_model.json").write_text(json.dumps(
        {label: {n: s.__dict__ for n, s in scores.items()} for label, scores in results.items()},
        indent=1))
    _plot(results, args.out / "trackers_model.png")
    print(text)
    print(f"wrote {args.out / 'trackers_model.md'}, .json, .png")


if __name__ == "__main__":
    main()
