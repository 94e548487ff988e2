"""``i24-bag reindex BAG``: reopen a bag whose recorder died (stands in for ``ros2 bag reindex``).
``i24-bag extract BAG --topics T ... --out OUT``: a new bag of some topics' messages, as
they are (e.g. an instrument hour's truth, 1/200 of its messages, which i24-eval then reads
in seconds instead of scanning 12 GB), with the scenario's ``manifest.json`` and
``calibration/`` copied beside them.

Rewrites the bag's MCAP summary / footer (and chunk CRCs) and its ``metadata.yaml`` from the
messages in the file, so rosbags' ``AnyReader``, ``mcap`` and ``mcap_ros2`` open it again
(:mod:`i24_msgs_py.reindex`).  It prints what it kept and, as warnings, what it could not
(a cut, a chunk that failed its CRC); the exit code is 0 when the bag was rewritten.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli

__all__ = ["main"]

PROG = "i24-bag"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    reindex = sub.add_parser("reindex", help="rewrite the MCAP summary and metadata.yaml of "
                             "a bag whose writer died")
    reindex.add_argument("bag", type=Path, help="the bag folder")
    extract = sub.add_parser("extract", help="copy some topics' messages into a new bag")
    extract.add_argument("bag", type=Path, help="the bag folder")
    extract.add_argument("--topics", nargs="+", required=True, metavar="TOPIC")
    extract.add_argument("--out", type=Path, required=True, help="the new bag folder")
    return p


def _extract(bag: Path, topics: Sequence[str], out: Path) -> int:
    import shutil

    from i24_msgs_py.bag import BagReader, BagWriter
    from i24_msgs_py.errors import I24Error

    reader = BagReader(bag)
    known = reader.topics()
    missing = [t for t in topics if t not in known]
    if missing:
        raise I24Error(f"{bag}: no topic {', '.join(missing)} (topics: "
                       f"{', '.join(sorted(known)[:8])}{', ...' if len(known) > 8 else ''})")
    n = 0
    with BagWriter(out) as writer:
        for t in topics:
            writer.add_topic(t, known[t])
        for raw in reader.messages(topics):
            writer.write_raw(raw.topic, raw.log_time_ns, raw.data)
            n += 1
    for extra in ("manifest.json", "truth.npz"):
        if (bag / extra).is_file():
            shutil.copy2(bag / extra, out / extra)
    if (bag / "calibration").is_dir():
        shutil.copytree(bag / "calibration", out / "calibration")
    for problem in reader.problems:
        print(f"{PROG}: warning: {problem}", file=sys.stderr)
    print(f"{PROG}: extracted {n} messages on {len(topics)} topics into {out}", flush=True)
    return 0


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "extract":
        return _extract(args.bag, args.topics, args.out)
    from i24_msgs_py.reindex import reindex

    result = reindex(args.bag)
    for problem in result.problems:
        print(f"{PROG}: warning: {problem}", file=sys.stderr)
    print(f"{PROG}: reindexed {result.path}: {result.messages} messages on "
          f"{len(result.counts)} topics in {result.file.name}", flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-bag``."""
    return run_cli(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
