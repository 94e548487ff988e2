"""``i24-bag reindex BAG``: reopen a bag whose recorder died (stands in for ``ros2 bag reindex``).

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
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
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
