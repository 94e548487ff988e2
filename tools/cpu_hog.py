"""Keep one core busy for a bounded time (``make test-stress`` runs the tests beside it).

    python tools/cpu_hog.py [--seconds 3600] [--cores 1]

Pure arithmetic in a loop: no I/O, no network; exits by itself after ``--seconds`` or on
SIGTERM / SIGINT.
"""

from __future__ import annotations

import argparse
import multiprocessing
import signal
import sys
import time


def _burn(seconds: float) -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        for _ in range(100_000):
            x = (x * 1_103_515_245 + 12_345) % 2_147_483_648


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=3600.0)
    p.add_argument("--cores", type=int, default=1)
    args = p.parse_args()
    if not 0 < args.seconds <= 6 * 3600 or not 1 <= args.cores <= 64:
        p.error("--seconds must be in (0, 21600] and --cores in [1, 64]")
    procs = [multiprocessing.Process(target=_burn, args=(args.seconds,), daemon=True)
             for _ in range(args.cores)]
    for proc in procs:
        proc.start()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        for proc in procs:
            proc.join()
    except (KeyboardInterrupt, SystemExit):
        for proc in procs:
            proc.terminate()
    return 0


if __name__ == "__main__":
    sys.exit(main())
