"""The recorder's drain (in-process, with a stand-in executor): bounded whatever the traffic,
ended by a quiet period or at once by a second signal."""

from __future__ import annotations

import time

from i24_msgs_py.nodes.recorder import drain


class _Busy:
    """An executor whose every spin "receives" a message (continuous traffic)."""

    def __init__(self, writer: _Writer) -> None:
        self.writer, self.spins = writer, 0

    def spin_once(self, timeout_sec: float) -> None:
        self.spins += 1
        self.writer.count += 1
        time.sleep(min(timeout_sec, 0.005))


class _Writer:
    def __init__(self) -> None:
        self.count, self.flushes = 0, 0

    def flush_if_due(self) -> None:
        self.flushes += 1


def test_drain_is_bounded_under_continuous_traffic() -> None:
    writer = _Writer()
    took = drain(_Busy(writer), writer, limit_s=0.3, urgent=lambda: False)  # type: ignore[arg-type]
    assert 0.3 <= took < 5.0 and writer.count > 0 and writer.flushes == writer.count


def test_drain_stops_at_once_when_urgent() -> None:
    writer = _Writer()
    executor = _Busy(writer)
    took = drain(executor, writer, limit_s=600.0,  # type: ignore[arg-type]
                 urgent=lambda: executor.spins >= 10)
    assert executor.spins == 10 and took < 60.0


def test_drain_ends_after_a_quiet_period() -> None:
    class _Quiet:
        def spin_once(self, timeout_sec: float) -> None:
            time.sleep(timeout_sec)

    writer = _Writer()
    took = drain(_Quiet(), writer, limit_s=600.0, urgent=lambda: False,  # type: ignore[arg-type]
                 quiet_s=0.1)
    assert 0.1 <= took < 60.0
