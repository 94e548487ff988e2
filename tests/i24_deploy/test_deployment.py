"""Deployment files: parsing and its refusals, host plans, the environment, i24-deploy."""

from __future__ import annotations

import copy
import math
import re
import shlex
from pathlib import Path
from typing import Any

import pytest
import yaml

from i24_deploy.cli import main
from i24_deploy.deployment import load_deployment, parse_deployment
from i24_deploy.plan import host_environment, host_plan, play_command
from i24_msgs_py.errors import ConfigError
from i24_msgs_py.launch_file import NodeSpec
from i24_track.shards import parse_shard

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "deploy" / "default-4-hosts.yaml"


def _doc() -> dict[str, Any]:
    return yaml.safe_load(EXAMPLE.read_text())


def test_the_shipped_example_plans_four_hosts() -> None:
    dep = load_deployment(EXAMPLE)
    assert [h.name for h in dep.hosts] == ["cam1", "cam2", "trk1", "trk2"]
    assert len(dep.cameras) == 12 and dep.sharded
    assert [s.spec for s in dep.shards] == ["lo:0:both:-inf:2992.5:800",
                                            "hi:1:both:2992.5:inf:800"]
    cam1 = host_plan(dep, "cam1")
    assert [n.name for n in cam1.nodes] == ["homography_server_cam1", "roadway_projector_cam1"]
    assert cam1.nodes[1].parameters["cameras"] == list(dep.host("cam1").cameras)
    trk2 = host_plan(dep, "trk2")
    assert [n.executable for n in trk2.nodes] == ["i24-tracker", "i24-track-merger",
                                                 "i24-record"]
    assert parse_shard(str(trk2.nodes[0].parameters["shard"])) == dep.shards[1]
    assert trk2.nodes[2].args[:3] == ("/i24/tracks", "/i24/tracks/shards/lo",
                                      "/i24/tracks/shards/hi")
    names = [n.name for h in dep.hosts for n in host_plan(dep, h.name).nodes]
    assert len(names) == len(set(names))            # one DDS graph: names unique


def test_each_host_discovers_the_others_by_subnet_and_static_peers() -> None:
    dep = load_deployment(EXAMPLE)
    env = host_environment(dep, "trk1")
    assert env == {"ROS_DOMAIN_ID": "24", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                   "ROS_STATIC_PEERS": "192.168.24.11;192.168.24.12;192.168.24.22"}
    doc = _doc()
    del doc["ros"]
    local = parse_deployment(doc)
    assert host_environment(local, "trk1") == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def test_list_parameters_with_colons_reach_rcl_quoted() -> None:
    spec = NodeSpec("i24-track-merger", "m", {"shards": ["a:0:eb:-inf:5:800", "it's"],
                                               "shard": "a:0:eb:-inf:5:800", "n": 3})
    cmd = spec.command(Path("/bin"))
    assert cmd[-6:] == ["-p", "shards:=['a:0:eb:-inf:5:800','it''s']",
                        "-p", "shard:='a:0:eb:-inf:5:800'", "-p", "n:=3"]
    assert yaml.safe_load(cmd[-5].split(":=", 1)[1]) == ["a:0:eb:-inf:5:800", "it's"]


def _edit(path: str, value: Any) -> dict[str, Any]:
    doc = copy.deepcopy(_doc())
    *parents, last = path.split(".")
    node = doc
    for key in parents:
        node = node[key]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return doc


@pytest.mark.parametrize(("path", "value", "message"), [
    ("hosts.cam2.cameras", ["P01C01"], "camera(s) on more than one host: P01C01"),
    ("hosts.trk1.shards", [], "shard(s) on no host: lo"),
    ("hosts.trk1.shards", ["lo", "mid"], "shard(s) not in tracking.shards: mid"),
    ("hosts.trk2.merger", None, "2 shards need exactly one host with merger: true"),
    ("hosts.trk1.speed", 3, "hosts.trk1.speed: unknown key"),
    ("tracking.shards.hi", {"x_ft": [3000.0, None]},
     "a gap between 'lo' (ends 2992.5 ft) and 'hi' (starts 3000.0 ft)"),
    ("tracking.shards.lo", {"direction": "north"}, "tracking.shards.lo.direction: must be eb"),
    ("tracking.shards.lo", {"x_ft": [0]}, "tracking.shards.lo.x_ft: expected [x_min, x_max]"),
    ("tracking.tracker", "oracle", "'oracle' is not a streaming tracker"),
    ("tracking.overlap_ft", "wide", "tracking.overlap_ft: expected float, got 'wide'"),
    ("ros.domain_id", 300, "ros.domain_id: must be in [0, 232], got 300"),
    ("ros.discovery", "everywhere", "ros.discovery: must be localhost or subnet"),
    ("graph.calibration", None, "graph.calibration: required"),
    ("graph.detector_mode", "replay", "graph.detections_bag: required in replay mode"),
    ("hosts.cam1.cameras", ["P01 C01"], "not a valid ROS name token"),
])
def test_a_bad_deployment_is_refused_naming_the_entry(path: str, value: Any,
                                                      message: str) -> None:
    with pytest.raises(ConfigError, match=r"^deploy\.yaml: .*" + re.escape(message)):
        parse_deployment(_edit(path, value), "deploy.yaml")


def test_one_tracker_for_the_whole_road_publishes_the_tracks_itself() -> None:
    doc = _edit("tracking.shards", None)
    doc["hosts"]["trk1"]["shards"] = ["road"]
    doc["hosts"]["trk2"] = {"record": "out/x"}
    dep = parse_deployment(doc)
    assert not dep.sharded and dep.shards[0].x_min_ft == -math.inf
    tracker = host_plan(dep, "trk1").nodes[0]
    assert "shard" not in tracker.parameters
    assert host_plan(dep, "trk2").nodes[0].args[:2] == ("/i24/tracks", "/i24/roadway/boxes")


def test_i24_deploy_prints_a_host_and_refuses_an_unknown_one(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(EXAMPLE), "--host", "cam2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[:3] == ["export ROS_DOMAIN_ID=24", "export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET",
                       "export ROS_STATIC_PEERS='192.168.24.11;192.168.24.21;192.168.24.22'"]
    argv = shlex.split(out[4])
    assert argv[0].endswith("i24-roadway-projector") and "__node:=roadway_projector_cam2" in argv
    assert out[-1].startswith("# the cameras' source when replaying a scenario bag: ")
    assert out[-1].split()[-3:] == ["/i24/P04C01/boxes_image", "/i24/P04C02/boxes_image",
                                    "/i24/P04C03/boxes_image"]
    assert main([str(EXAMPLE), "--host", "cam9"]) == 2
    err = capsys.readouterr().err
    assert "no host 'cam9' (hosts: cam1, cam2, trk1, trk2)" in err and "Traceback" not in err


def test_the_players_topics_follow_the_detector_mode() -> None:
    dep = load_deployment(EXAMPLE)
    assert play_command(dep, "cam1", "bags/default", Path("/b"))[3] == "/i24/P01C01/boxes_image"
    replay = parse_deployment({**_doc(), "graph": {"calibration": "c", "detections_bag": "b"}})
    assert play_command(replay, "cam1", "b", Path("/b"))[3] == "/i24/P01C01/image/compressed"
    assert [n.name for n in host_plan(replay, "cam1").nodes][1] == "detector_P01C01"
