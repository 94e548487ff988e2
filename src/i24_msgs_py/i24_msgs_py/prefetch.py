"""An iterator run ahead in a thread: reading a bag (file reads, zstd, CRC-32: all without
the GIL) overlaps with whatever the consumer does with the messages.

The producer stays at most ``depth`` items ahead; an exception it raises is re-raised in
the consumer at the same point of the sequence; a consumer that stops early (or is
collected) stops the producer at its next item.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["DEFAULT_DEPTH", "prefetch"]

T = TypeVar("T")

#: Items kept ready (bag messages of ~0.1 MB: a few MB ahead).
DEFAULT_DEPTH = 32
#: How often (s) a blocked producer checks whether the consumer has gone.
_POLL_S = 0.1
_END = object()


class _Failure:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


def _produce(items: Iterable[T], out: queue.Queue, stop: threading.Event) -> None:
    def put(item: object) -> bool:
        while not stop.is_set():
            try:
                out.put(item, timeout=_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    it = iter(items)
    try:
        for item in it:
            if not put(item):
                return
    except BaseException as exc:   # handed to the consumer, raised there
        put(_Failure(exc))
        return
    finally:
        close = getattr(it, "close", None)
        if close is not None:      # a generator left early: its cleanup runs here
            close()
    put(_END)


def prefetch(items: Iterable[T], depth: int = DEFAULT_DEPTH) -> Iterator[T]:
    """The items of ``items``, produced in a background thread up to ``depth`` ahead."""
    if depth < 1:
        raise ValueError(f"depth must be >= 1, got {depth}")
    out: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    worker = threading.Thread(target=_produce, args=(items, out, stop), daemon=True,
                              name="prefetch")
    worker.start()
    try:
        while True:
            item = out.get()
            if item is _END:
                return
            if isinstance(item, _Failure):
                raise item.exc
            yield item
    finally:
        stop.set()
        worker.join()
