"""Range-checked argparse types: a bad number is refused by argparse itself (exit code 2,
``prog: error: argument --rate: must be > 0, got -1``), before anything runs."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["number"]


def number(kind: type[float] | type[int] = float, *, lo: float | None = None,
           hi: float | None = None, lo_open: bool = False, hi_open: bool = False
           ) -> Callable[[str], float | int]:
    """An argparse ``type`` that parses ``kind`` and checks it is finite and within
    [lo, hi] (``lo_open`` / ``hi_open``: the bound itself excluded)."""

    def parse(text: str) -> float | int:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a{'n integer' if kind is int else ' number'}"
                                             f": {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if lo_open else '>='} {lo:g}, "
                                             f"got {text}")
        if hi is not None and (value >= hi if hi_open else value > hi):
            raise argparse.ArgumentTypeError(f"must be {'<' if hi_open else '<='} {hi:g}, "
                                             f"got {text}")
        return value

    parse.__name__ = kind.__name__          # argparse names the type in its messages
    return parse
