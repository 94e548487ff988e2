"""The graph across four hosts: network namespaces of the test's own (two camera hosts, two
tracker hosts, a road seam between the trackers), DDS discovery over the namespaces' bridge,
the merged tracks scored against the single-process offline run; then a link down."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from i24_calib.calibration import Calibration
from i24_deploy.netns import NamespaceNetwork, unavailable_reason
from i24_deploy.rehearsal import Rehearsal, with_addresses
from i24_msgs_py.bag import BagReader
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps
from i24_track.evaluate import evaluate_tracks, roadway_sequence
from i24_track.sharded import seam_crossings
from i24_track.trackers import make_tracker

_NO_NETNS = unavailable_reason()
pytestmark = [pytest.mark.ros, pytest.mark.skipif(_NO_NETNS is not None,
                                                  reason=f"no network namespaces: {_NO_NETNS}")]
REPO = Path(__file__).resolve().parents[2]
HOSTS = ["cam1", "cam2", "trk1", "trk2"]
CAMERAS = {"cam1": ["P01C01", "P01C02", "P01C03", "P02C01", "P02C02", "P02C03"],
           "cam2": ["P03C01", "P03C02", "P03C03", "P04C01", "P04C02", "P04C03"]}


@pytest.fixture(scope="module")
def default_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default scenario (seed 0), its detection sets without frames."""
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", render={"enabled": False})
    path = tmp_path_factory.mktemp("multihost") / "default"
    generate(scenario, 0, path, progress=False)
    return path


def _deployment(bag: Path, out: Path, domain: int, seam: float,
                net: NamespaceNetwork) -> Path:
    doc: dict[str, Any] = {
        "format": "i24-deployment", "name": "test-4-hosts",
        "ros": {"domain_id": domain, "discovery": "subnet",
                "environment": {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}},
        "graph": {"calibration": str(bag / "calibration"), "detector_mode": "none"},
        "tracking": {"shards": {"lo": {"x_ft": [None, seam]}, "hi": {"x_ft": [seam, None]}}},
        "hosts": {"cam1": {"cameras": CAMERAS["cam1"]}, "cam2": {"cameras": CAMERAS["cam2"]},
                  "trk1": {"shards": ["lo"]},
                  "trk2": {"shards": ["hi"], "merger": True, "record": str(out)}}}
    path = out.parent / "deployment.yaml"
    path.write_text(yaml.safe_dump(with_addresses(doc, net), sort_keys=False))
    return path


@dataclass
class Run:
    rehearsal: Rehearsal
    bag: Path
    out: Path

    def finish(self, players: list[subprocess.Popen[str]]) -> int:
        """Players done, windows released, hosts stopped (each exits 0): the messages
        published."""
        published = self.rehearsal.finish(players)
        for host, (code, err) in self.rehearsal.stop().items():
            assert code == 0, f"{host} exited {code}: {err}"
        return published


@pytest.fixture
def run(default_bag: Path, tmp_path: Path, ros_domain: int) -> Iterator[Run]:
    manifest = json.loads((default_bag / "manifest.json").read_text())
    lo, hi = manifest["covered_x_ft"]
    out = tmp_path / "tracks"
    with NamespaceNetwork(HOSTS) as net:
        rehearsal = Rehearsal(_deployment(default_bag, out, ros_domain, (lo + hi) / 2, net),
                              net)
        try:
            rehearsal.start()
            yield Run(rehearsal, default_bag, out)
        finally:
            rehearsal.stop()


def _diagnostics(out: Path) -> dict[str, dict[str, str]]:
    """The last values each node reported on /diagnostics."""
    last: dict[str, dict[str, str]] = {}
    for _, d in BagReader(out).read(["/diagnostics"]):
        for s in d.status:
            last[s.name] = {kv.key: kv.value for kv in s.values}
    return last


def _counts(out: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for raw in BagReader(out).messages():
        counts[raw.topic] = counts.get(raw.topic, 0) + 1
    return counts


def test_four_hosts_score_as_one_process_and_keep_ids_across_the_seam(run: Run) -> None:
    net = run.rehearsal.net
    tx0 = net.traffic("cam1")[1]
    published = run.finish(run.rehearsal.play(run.bag))
    sent = net.traffic("cam1")[1] - tx0
    frames = sum(1 for _ in BagReader(run.bag).messages(["/i24/truth/tracks"]))
    counts = _counts(run.out)
    assert published == frames * 12
    assert counts["/i24/roadway/boxes"] == published      # zero lost across hosts
    assert counts["/i24/tracks"] == counts["/i24/tracks/shards/lo"] == frames
    assert sent > 1_000_000, f"cam1 sent {sent} bytes: the boxes did not cross the network"
    reader = BagReader(run.out)
    merged = [t for _, t in reader.arrays(["/i24/tracks"])]
    cal = Calibration.load(run.bag / "calibration")
    tracker = make_tracker("bytetrack_l2", record=False)
    single = [tracker.update(s) for s in roadway_steps(run.bag, cal)]
    truth = [t for _, t in BagReader(run.bag).arrays(["/i24/truth/tracks"])]
    covered = tuple(json.loads((run.bag / "manifest.json").read_text())["covered_x_ft"])
    h_merged = evaluate_tracks(roadway_sequence(truth, merged, covered)).hota  # type: ignore
    h_single = evaluate_tracks(roadway_sequence(truth, single, covered)).hota  # type: ignore
    assert abs(h_merged - h_single) <= 0.01, (h_merged, h_single)
    shards = run.rehearsal.dep.shards
    seam = seam_crossings(truth, merged, shards)
    alone = seam_crossings(truth, single, shards)
    print(f"HOTA merged {h_merged:.4f} single {h_single:.4f}; seam: {seam}; single: {alone}")
    assert seam.tracked >= 100
    assert seam.broken_at <= alone.broken_at    # every id the one tracker keeps is kept
    diag = _diagnostics(run.out)
    assert int(diag["track_merger"]["links"]) >= seam.tracked // 2
    assert diag["track_merger"].get("dropped_late", "0") == "0"


def test_a_link_down_loses_nothing_reliable_and_is_reported(run: Run) -> None:
    players = run.rehearsal.play(run.bag, "--duration", "20")
    time.sleep(8.0)
    run.rehearsal.net.link_down("cam1")
    time.sleep(2.0)
    run.rehearsal.net.link_up("cam1")
    published = run.finish(players)
    counts = _counts(run.out)                 # the recording reads to its end
    assert published >= 190 * 12
    assert counts["/i24/roadway/boxes"] == published, counts   # reliable: nothing lost
    assert counts["/i24/tracks"] >= published // 12 - 5
    diag = _diagnostics(run.out)
    gap = {n: (int(d.get("steps_incomplete", 0)), int(d.get("dropped_late", 0)))
           for n, d in diag.items() if n.startswith("tracker_")}
    print(f"trackers (steps_incomplete, dropped_late) after a 2 s link down: {gap}")
    assert all(inc > 0 and late > 0 for inc, late in gap.values()), gap
