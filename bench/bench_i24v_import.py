"""Benchmark: importing a synthetic ``final_detections.npy`` (figures, not a test).

Writes an (n, 8) float64 file in the release's layout, ``--per-stamp`` boxes at each 0.1 s
stamp (the real set: ~500 vehicles in view at once), then imports it ``--runs`` times, each
in a fresh process so its peak RSS (VmHWM) is its own.  Prints rows/s (median), messages/s and
peak RSS per run, for a sorted file and (``--unsorted``) one that must be sorted on the way.
Target (issue 14): >= 5 M rows/s at 2 x 10^7 rows, memory independent of the length
(< 1.5 GB).

    .venv/bin/python bench/bench_i24v_import.py [--rows 2e7] [--per-stamp 555] [--runs 3]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_CHILD = """
import json, sys, time
from pathlib import Path
from i24_i24v.detections import import_detections
t0 = time.perf_counter()
r = import_detections(Path(sys.argv[1]), Path(sys.argv[2]), progress=False)
dt = time.perf_counter() - t0
print(json.dumps({"rows": r.rows, "messages": r.messages, "seconds": dt,
                  "sorted": r.sorted_on_the_way,
                  # VmHWM: this process image's peak (ru_maxrss also holds the parent's peak
                  # from before exec, here the synthetic file written through a memory map)
                  "peak_rss_mb": int(open("/proc/self/status").read().split("VmHWM:")[1]
                                     .split()[0]) / 1024}))
"""


def make_file(path: Path, rows: int, per_stamp: int, shuffled: bool) -> None:
    out = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(rows, 8))
    rng = np.random.default_rng(0)
    block = 1_000_000
    for a in range(0, rows, block):
        b = min(rows, a + block)
        k = np.arange(a, b)
        out[a:b, 0] = (k // per_stamp) * 0.1
        out[a:b, 1] = rng.uniform(0, 23_000, b - a)
        out[a:b, 2] = rng.choice([-1, 1], b - a) * rng.uniform(12, 60, b - a)
        out[a:b, 3:6] = (15.0, 6.0, 5.0)
        out[a:b, 6] = rng.integers(0, 8, b - a)
        out[a:b, 7] = rng.uniform(0.3, 1.0, b - a)
        if shuffled:                      # out of order within each block
            out[a:b] = out[a:b][rng.permutation(b - a)]
    out.flush()


def run(path: Path, runs: int, tmp: Path) -> list[dict[str, float]]:
    results = []
    for k in range(runs):
        bag = tmp / f"bag{k}"
        out = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(bag)],
                             capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout))
        shutil.rmtree(bag)
    return results


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rows", type=float, default=2e7)
    p.add_argument("--per-stamp", type=int, default=555)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--unsorted", action="store_true", help="also a file out of time order")
    args = p.parse_args()
    rows = int(args.rows)
    with tempfile.TemporaryDirectory(prefix="bench-i24v-") as d:
        tmp = Path(d)
        cases = [("sorted", False)] + ([("unsorted", True)] if args.unsorted else [])
        for name, shuffled in cases:
            path = tmp / f"{name}.npy"
            make_file(path, rows, args.per_stamp, shuffled)
            res = run(path, args.runs, tmp)
            rate = statistics.median(r["rows"] / r["seconds"] for r in res)
            msgs = statistics.median(r["messages"] / r["seconds"] for r in res)
            rss = max(r["peak_rss_mb"] for r in res)
            secs = ", ".join(f"{r['seconds']:.1f}" for r in res)
            print(f"{name}: {rows:,} rows ({path.stat().st_size / 1e9:.2f} GB), "
                  f"{res[0]['messages']:,} messages: median {rate / 1e6:.2f} M rows/s, "
                  f"{msgs:,.0f} messages/s, peak RSS {rss:,.0f} MB over {args.runs} runs "
                  f"(seconds: {secs})")
            path.unlink()


if __name__ == "__main__":
    main()
