"""The graph across four hosts: network namespaces of the test's own (two camera hosts, two
tracker hosts, a road seam between the trackers), DDS discovery over the namespaces' bridge,
the merged tracks scored against the single-process offline run; then a link down."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from i24_calib.calibration import Calibration
from i24_deploy.deployment import Deployment, load_deployment
from i24_deploy.netns import NamespaceNetwork, unavailable_reason
from i24_deploy.plan import host_environment, play_command
from i24_msgs_py.bag import BagReader
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps
from i24_track.evaluate import evaluate_tracks, roadway_sequence
from i24_track.sharded import seam_crossings
from i24_track.trackers import make_tracker

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(unavailable_reason() is not None,
                                 reason=f"no network namespaces: {unavailable_reason()}")]
REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
HOSTS = ["cam1", "cam2", "trk1", "trk2"]
CAMERAS = {"cam1": ["P01C01", "P01C02", "P01C03", "P02C01", "P02C02", "P02C03"],
           "cam2": ["P03C01", "P03C02", "P03C03", "P04C01", "P04C02", "P04C03"]}
WAIT = """
import sys
from i24_msgs_py.nodes.node_tools import wait_for_subscriptions as w
ok = (w(["/i24/roadway/boxes"], 60, 0.0, subscribers=3, publishers=2)
      and w(["/i24/tracks/shards/lo", "/i24/tracks/shards/hi"], 60, 0.0, subscribers=2)
      and w(["/i24/tracks"], 60, 2.0))
sys.exit(0 if ok else 1)
"""


@pytest.fixture(scope="module")
def default_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default scenario (seed 0), its detection sets without frames."""
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", render={"enabled": False})
    path = tmp_path_factory.mktemp("multihost") / "default"
    generate(scenario, 0, path, progress=False)
    return path


def _deployment(bag: Path, out: Path, domain: int, seam: float) -> Deployment:
    net = NamespaceNetwork(HOSTS)      # only for the addresses
    doc: dict[str, Any] = {
        "format": "i24-deployment", "name": "test-4-hosts",
        "ros": {"domain_id": domain, "discovery": "subnet",
                "environment": {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}},
        "graph": {"calibration": str(bag / "calibration"), "detector_mode": "none"},
        "tracking": {"shards": {"lo": {"x_ft": [None, seam]}, "hi": {"x_ft": [seam, None]}}},
        "hosts": {"cam1": {"cameras": CAMERAS["cam1"]}, "cam2": {"cameras": CAMERAS["cam2"]},
                  "trk1": {"shards": ["lo"]},
                  "trk2": {"shards": ["hi"], "merger": True, "record": str(out)}}}
    for host in HOSTS:
        doc["hosts"][host]["address"] = net.addresses[host]
    path = out.parent / "deployment.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_deployment(path)


@dataclass
class Run:
    net: NamespaceNetwork
    dep: Deployment
    bag: Path
    out: Path
    procs: dict[str, subprocess.Popen[str]]

    def env(self, host: str) -> dict[str, str]:
        return {**os.environ, **host_environment(self.dep, host)}

    def play(self, *extra: str) -> list[subprocess.Popen[str]]:
        return [self.net.popen(h, [*play_command(self.dep, h, str(self.bag), BIN),
                                   "--wait-for-subscribers", "30", *extra], self.env(h),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                for h in ("cam1", "cam2")]

    def stop(self) -> dict[str, tuple[int | None, str]]:
        """SIGINT every host's i24-deploy (the recorder closes its bag); their exit codes
        and stderr."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        done = {}
        for host, proc in self.procs.items():
            err = proc.communicate(timeout=60)[1] if proc.returncode is None else ""
            done[host] = (proc.returncode, err)
        return done


@pytest.fixture
def run(default_bag: Path, tmp_path: Path, ros_domain: int) -> Iterator[Run]:
    manifest = json.loads((default_bag / "manifest.json").read_text())
    lo, hi = manifest["covered_x_ft"]
    out = tmp_path / "tracks"
    dep = _deployment(default_bag, out, ros_domain, (lo + hi) / 2)
    deployment_file = str(tmp_path / "deployment.yaml")
    with NamespaceNetwork(HOSTS) as net:
        procs = {h: net.popen(h, [str(BIN / "i24-deploy"), deployment_file, "--host", h,
                                  "--start"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for h in HOSTS}
        run = Run(net, dep, default_bag, out, procs)
        try:
            for host, proc in procs.items():
                _wait_up(host, proc)
            waited = subprocess.run(net.command("trk2", [sys.executable, "-c", WAIT]),
                                    env=run.env("trk2"), capture_output=True, text=True,
                                    timeout=200)
            assert waited.returncode == 0, f"graph not connected across hosts: {waited}"
            yield run
        finally:
            run.stop()
            for proc in procs.values():
                if proc.poll() is None:
                    proc.kill()


def _wait_up(host: str, proc: subprocess.Popen[str], timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "nodes up" in line:
            return
        if proc.poll() is not None:
            raise AssertionError(f"{host}: i24-deploy exited: "
                                 f"{proc.stderr.read() if proc.stderr else ''}")
    raise AssertionError(f"{host}: not up in time")


def _finish(run: Run, players: list[subprocess.Popen[str]]) -> int:
    """Wait for the players, let the trackers and the merger release their windows, stop
    the hosts (every one exits 0); the messages the players published."""
    published = 0
    for p in players:
        out, err = p.communicate(timeout=200)
        assert p.returncode == 0, err
        published += int(re.search(r"published (\d+) messages", out).group(1))  # type: ignore
    time.sleep(2.0)
    for host, (code, err) in run.stop().items():
        assert code == 0, f"{host} exited {code}: {err}"
    return published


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
    tx0 = run.net.traffic("cam1")[1]
    published = _finish(run, run.play())
    sent = run.net.traffic("cam1")[1] - tx0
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
    seam = seam_crossings(truth, merged, run.dep.shards)
    alone = seam_crossings(truth, single, run.dep.shards)
    print(f"HOTA merged {h_merged:.4f} single {h_single:.4f}; seam: {seam}; single: {alone}")
    assert seam.tracked >= 100
    assert seam.broken_at <= alone.broken_at    # every id the one tracker keeps is kept
    diag = _diagnostics(run.out)
    assert int(diag["track_merger"]["links"]) >= seam.tracked // 2
    assert diag["track_merger"].get("dropped_late", "0") == "0"


def test_a_link_down_loses_nothing_reliable_and_is_reported(run: Run) -> None:
    players = run.play("--duration", "20")
    time.sleep(8.0)
    run.net.link_down("cam1")
    time.sleep(2.0)
    run.net.link_up("cam1")
    published = _finish(run, players)
    counts = _counts(run.out)                 # the recording reads to its end
    assert published >= 190 * 12
    assert counts["/i24/roadway/boxes"] == published, counts   # reliable: nothing lost
    assert counts["/i24/tracks"] >= published // 12 - 5
    diag = _diagnostics(run.out)
    gap = {n: (int(d.get("steps_incomplete", 0)), int(d.get("dropped_late", 0)))
           for n, d in diag.items() if n.startswith("tracker_")}
    print(f"trackers (steps_incomplete, dropped_late) after a 2 s link down: {gap}")
    assert all(inc > 0 and late > 0 for inc, late in gap.values()), gap
