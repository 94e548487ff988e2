"""The stop-signal state machine (no real signals: the dispositions it sets are recorded)."""

from __future__ import annotations

import signal

import pytest

from i24_msgs_py import signals
from i24_msgs_py.signals import Interrupted, StopSignals


@pytest.fixture
def dispositions(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, object]]:
    calls: list[tuple[int, object]] = []
    monkeypatch.setattr(signals.signal, "signal", lambda sig, how: calls.append((sig, how)))
    return calls


def test_first_signal_requests_second_is_urgent_and_then_default(
        dispositions: list[tuple[int, object]]) -> None:
    stop = StopSignals(hard_second=False)
    assert not stop.requested
    stop.handle(signal.SIGTERM)
    assert stop.requested and not stop.urgent and stop.last_signal == signal.SIGTERM
    assert dispositions == []                       # a polled second signal still comes in
    stop.handle(signal.SIGINT)
    assert stop.urgent
    assert dispositions == [(signal.SIGINT, signal.SIG_DFL), (signal.SIGTERM, signal.SIG_DFL)]


def test_hard_second_leaves_the_second_signal_to_the_kernel(
        dispositions: list[tuple[int, object]]) -> None:
    stop = StopSignals(hard_second=True)
    stop.handle(signal.SIGINT)
    assert stop.requested
    assert dispositions == [(signal.SIGINT, signal.SIG_DFL), (signal.SIGTERM, signal.SIG_DFL)]


def test_interrupting_raises_at_once_and_for_a_signal_already_seen(
        dispositions: list[tuple[int, object]]) -> None:
    stop = StopSignals()
    with pytest.raises(Interrupted), stop.interrupting():
        stop.handle(signal.SIGINT)                  # as the handler would, mid-construction
        raise AssertionError("not reached")
    with pytest.raises(Interrupted), stop.interrupting():
        pass
    stop2 = StopSignals()
    with stop2.interrupting():
        pass
    stop2.handle(signal.SIGINT)                      # outside: only the flag
    assert stop2.requested


def test_sleep_returns_early_once_requested(dispositions: list[tuple[int, object]]) -> None:
    stop = StopSignals()
    assert stop.sleep(0.01) is False
    stop.handle(signal.SIGINT)
    assert stop.sleep(600) is True
