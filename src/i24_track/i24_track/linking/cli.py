"""``i24-link TRACKS --out LINKED [--config FILE.yaml] [--no-smooth] [--quiet]``: link a
tracks bag's tracklets into trajectories and smooth them (the offline stage after any online
tracker; ``i24-track --link`` runs it on the tracker's output)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli
from i24_msgs_py.settings import load_settings
from i24_track.linking.bags import LinkRun, link_bag
from i24_track.linking.linker import LinkConfig

__all__ = ["add_link_arguments", "link_config", "main_link", "report"]


def add_link_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the linking stage (shared with ``i24-track --link``)."""
    p.add_argument("--link-config", type=Path, metavar="FILE.yaml",
                   help="linking costs (keys: the fields of i24_track.linking.linker."
                        "LinkConfig; default: its defaults)")
    p.add_argument("--no-smooth", action="store_true",
                   help="interpolate the linked gaps linearly instead of the RTS smoother")


def link_config(args: argparse.Namespace) -> LinkConfig:
    """The parsed options' :class:`LinkConfig`."""
    if args.link_config is None:
        return LinkConfig()
    return load_settings(LinkConfig, args.link_config, what="link config")


def report(prog: str, run: LinkRun, out: Path) -> str:
    """One line saying what a linking run did."""
    r = run.result
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in r.seconds.items())
    return (f"{prog}: {r.tracklets} tracklets, {len(r.links)} links -> {r.trajectories} "
            f"trajectories ({r.dropped} dropped as too short); read {run.read_s:.1f} s, "
            f"linked {run.link_s:.1f} s ({parts}), wrote {run.write_s:.1f} s; wrote {out}")


def _cmd_link(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-link", description="link a tracks bag's tracklets "
                                "into trajectories (min-cost matching of tracklet ends) and "
                                "smooth them (RTS of the trackers' Kalman model)")
    p.add_argument("tracks", type=Path, help="tracks bag (i24-track, i24-record)")
    p.add_argument("--out", type=Path, required=True, help="linked tracks bag to create")
    add_link_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    config = link_config(args)
    run = link_bag(args.tracks, args.out, config, smooth=not args.no_smooth,
                   progress=not args.quiet)
    print(report("i24-link", run, args.out))
    return 0


def main_link(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-link``."""
    return run_cli("i24-link", _cmd_link, argv)


if __name__ == "__main__":
    sys.exit(main_link())
