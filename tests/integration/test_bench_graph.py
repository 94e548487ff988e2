"""``bench/bench_graph.py`` at a tiny size, so the benchmark cannot break unnoticed (its
figures stay in the benchmark): both modes run, every frame reaches the tracker, and every
stamp gives one track step (with a 3 s reorder window: a loaded machine may stall a node,
and this test is about the benchmark, not the latency).  Loss counts from after the
benchmark's handshake and until the generator's frames are acknowledged: a loaded CI
machine once lost the first frame (links not yet matched) and the last (the generator
gone before delivery)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_graph.py"


def test_bench_graph_runs_both_modes_without_loss(tmp_path: Path, ros_domain: int) -> None:
    out = tmp_path / "graph.json"
    proc = subprocess.run(
        [sys.executable, str(BENCH), "--cameras", "3", "--seconds", "2", "--warmup", "1",
         "--modes", "processes", "compose", "--window", "3", "--json", str(out), "--plot",
         str(tmp_path / "graph.png")], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads(out.read_text())
    assert [(r["mode"], r["cameras"]) for r in rows] == [("processes", 3), ("compose", 3)]
    for r in rows:
        assert r["frames"] == 20 and r["sent"] == 3 * 30          # warm-up frames included
        losses = (r["lost"], r["lost_upstream"], r["late"], r["steps_missing"])
        assert losses == (0, 0, 0, 0), (r["mode"], r["diagnostics"])
        assert 0 < r["p50_ms"] <= r["p99_ms"]
        assert r["generator_cpu"] >= 0
    assert rows[0]["cpu"].keys() >= {"i24-roadway-projector", "i24-tracker"}
    assert "i24-launch" in rows[1]["cpu"]
    assert (tmp_path / "graph.png").stat().st_size > 0


def test_bench_graph_runs_multi_camera_batches_without_loss(tmp_path: Path,
                                                            ros_domain: int) -> None:
    out = tmp_path / "graph.json"
    proc = subprocess.run(
        [sys.executable, str(BENCH), "--cameras", "5", "--seconds", "2", "--warmup", "1",
         "--modes", "processes", "--batch-cameras", "2", "--window", "3", "--json", str(out)],
        capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (r,) = json.loads(out.read_text())
    assert r["sent"] == 5 * 30                   # camera frames, in 3 batches a frame
    losses = (r["lost"], r["lost_upstream"], r["late"], r["steps_missing"])
    assert losses == (0, 0, 0, 0), r["diagnostics"]
