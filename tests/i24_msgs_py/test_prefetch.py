"""Items run ahead in a thread arrive in order; a failure arrives where it happened; a
consumer that stops early stops (and closes) the producer."""

from __future__ import annotations

import threading

import pytest

from i24_msgs_py.prefetch import prefetch


def test_prefetch_keeps_order_and_count():
    assert list(prefetch(iter(range(1000)), depth=3)) == list(range(1000))
    assert list(prefetch([])) == []


def test_a_failure_is_raised_after_the_items_before_it():
    def items():
        yield 1
        yield 2
        raise KeyError("boom")

    got = []
    with pytest.raises(KeyError, match="boom"):
        for item in prefetch(items()):
            got.append(item)
    assert got == [1, 2]


def test_stopping_early_closes_the_producer():
    closed = threading.Event()

    def items():
        try:
            yield from range(10_000)
        finally:
            closed.set()

    it = prefetch(items(), depth=2)
    assert [next(it) for _ in range(5)] == list(range(5))
    it.close()
    assert closed.wait(5.0)


def test_depth_must_be_positive():
    with pytest.raises(ValueError, match="depth"):
        list(prefetch([1], depth=0))
