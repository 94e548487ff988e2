"""``i24-deploy``: the graph of a deployment file, host by host.

    i24-deploy DEPLOYMENT.yaml                      # every host's part, in one table
    i24-deploy DEPLOYMENT.yaml --host trk2          # that host's environment and commands
    i24-deploy DEPLOYMENT.yaml --host trk2 --start  # start them (as i24-launch does)
    i24-deploy --from-assignment cam_assignment_294cams.list --calibration DIR \\
        [--segments 2] [-o deployment.yaml]         # a deployment of the instrument

``--start`` sets the host's ROS variables (:mod:`i24_deploy.plan`) for its processes and
supervises them like ``i24-launch``: it prints ``nodes up`` once they are on the graph,
forwards SIGINT / SIGTERM, and exits non-zero when a node dies.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from i24_deploy.assignment import deployment_document, read_assignment
from i24_deploy.deployment import Deployment, load_deployment, parse_deployment
from i24_deploy.plan import host_plan, play_command
from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.signals import install_stop_signals

__all__ = ["main", "summary"]

BIN = Path(sys.executable).parent


def summary(dep: Deployment) -> list[str]:
    """One line per host: address, cameras, shards, merger, recorder, node count."""
    rows = [("host", "address", "cameras", "shards", "merger", "record", "nodes")]
    for h in dep.hosts:
        plan = host_plan(dep, h.name)
        rows.append((h.name, h.address or "-", str(len(h.cameras)),
                     ",".join(h.shards) or "-", "yes" if h.merger else "-",
                     h.record or "-", str(len(plan.nodes))))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
             for r in rows]
    shards = ", ".join(f"{s.spec}" for s in dep.shards)
    return [f"deployment {dep.name}: {len(dep.hosts)} hosts, {len(dep.cameras)} cameras, "
            f"{len(dep.shards)} tracker shard(s) [{shards}], discovery "
            f"{dep.ros.discovery}", *lines]


def _from_assignment(args: argparse.Namespace) -> int:
    from i24_calib.calibration import Calibration

    if args.calibration is None:
        raise I24Error("--from-assignment needs --calibration DIR")
    assignment = read_assignment(args.from_assignment)
    calibration = Calibration.load(args.calibration)
    doc, left_out = deployment_document(assignment, calibration, str(args.calibration),
                                        args.segments, detections_bag=args.detections_bag)
    dep = parse_deployment(doc, str(args.out or "generated deployment"))
    print(f"{len(assignment.cameras)} cameras on {len(assignment.host_names())} hosts in "
          f"{args.from_assignment}")
    print(f"cameras without a valid homography in {args.calibration} (left out, "
          f"{len(left_out)}): {' '.join(left_out) or 'none'}")
    print("\n".join(summary(dep)))
    if args.out:
        args.out.write_text("# written by i24-deploy --from-assignment\n"
                            + yaml.safe_dump(doc, sort_keys=False))
        print(f"wrote {args.out}")
    return 0


def _main(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-deploy", description=__doc__.split("\n\n")[0])
    p.add_argument("deployment", type=Path, nargs="?", help="deployment file (YAML)")
    p.add_argument("--host", help="print (or --start) this host's part")
    p.add_argument("--start", action="store_true", help="start the host's nodes")
    p.add_argument("--from-assignment", type=Path, metavar="LIST",
                   help="build a deployment from a host assignment list")
    p.add_argument("--calibration", type=Path, help="with --from-assignment: the calibration")
    p.add_argument("--segments", type=int, default=2,
                   help="with --from-assignment: road segments per direction (shards)")
    p.add_argument("--detections-bag", default="",
                   help="with --from-assignment: replay the detections of this bag")
    p.add_argument("-o", "--out", type=Path, help="with --from-assignment: write it here")
    args = p.parse_args(argv)
    if args.from_assignment is not None:
        return _from_assignment(args)
    if args.deployment is None:
        p.error("give a deployment file or --from-assignment LIST")
    dep = load_deployment(args.deployment)
    if args.host is None:
        if args.start:
            p.error("--start needs --host NAME")
        print("\n".join(summary(dep)))
        return 0
    plan = host_plan(dep, args.host)
    if not args.start:
        print("\n".join(plan.shell(BIN)))
        if plan.host.cameras:
            print("# the cameras' source when replaying a scenario bag: "
                  + shlex.join(play_command(dep, args.host, "BAG", BIN)))
        return 0
    from i24_msgs_py.nodes.launch import Launcher

    os.environ.update(plan.environment)
    return Launcher(plan.nodes).run()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: the stop-signal handlers go in before anything else (``--start``)."""
    install_stop_signals(hard_second=False)
    return run_cli("i24-deploy", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
