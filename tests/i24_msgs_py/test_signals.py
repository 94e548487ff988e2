"""Signals in the tools and nodes: the first SIGINT / SIGTERM is honoured at any moment (start-up
too), the recorder's drain is bounded, a second signal stops at once, a SIGKILLed recorder loses
at most its flush interval, and a SIGKILLed launcher leaves no orphan and a closed bag.

Every wait here is for a condition with a generous deadline (the machine may be loaded)."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.nodes.launch import handles_stop_signals

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
HERE = Path(__file__).resolve().parent
TICK = "/i24/test/tick"
FLUSH_S = 1.0          # i24-record's default
DRAIN_S = 2.0          # i24-record's default
DELIVERY_SLACK_S = 1.0  # publication -> recorder callback on a loaded machine
MARGIN_S = 15.0        # process start / exit on a loaded machine


class _Proc:
    """A process whose stdout / stderr lines are collected by threads (waits have deadlines)."""

    def __init__(self, cmd: list[str], cwd: Path | None = None) -> None:
        self.popen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=os.environ, cwd=cwd)
        self.lines: queue.Queue[tuple[str, str]] = queue.Queue()
        self.out: list[str] = []
        self.err: list[str] = []
        self._threads = [threading.Thread(target=self._pump, args=(s, n), daemon=True)
                         for s, n in ((self.popen.stdout, "out"), (self.popen.stderr, "err"))]
        for t in self._threads:
            t.start()

    def _pump(self, stream: object, name: str) -> None:
        for line in stream:  # type: ignore[attr-defined]
            (self.out if name == "out" else self.err).append(line)
            self.lines.put((name, line))

    def wait_line(self, text: str, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.out + self.err):
                return
            if self.popen.poll() is not None and all(not t.is_alive() for t in self._threads):
                break
            time.sleep(0.02)
        raise AssertionError(f"no line with {text!r}: {self.text()}")

    def wait(self, timeout: float) -> int:
        code = self.popen.wait(timeout)
        for t in self._threads:
            t.join(10)
        return code

    def text(self) -> str:
        return "".join(self.out) + "".join(self.err)

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.kill()
        self.wait(30)


def _wait_until(condition: Callable[[], bool], timeout: float, what: str) -> float:
    start = time.monotonic()
    while not condition():
        if time.monotonic() - start > timeout:
            raise AssertionError(f"not within {timeout} s: {what}")
        time.sleep(0.02)
    return time.monotonic() - start


def _in_file(bag: Path) -> int:
    """Messages already in a bag's .mcap while its recorder still writes it."""
    files = list(bag.glob("*.mcap")) if bag.is_dir() else []
    return len(list(BagReader(files[0]).messages())) if files else 0


def _ticker(hz: float) -> _Proc:
    ticker = _Proc([sys.executable, str(HERE / "ticker.py"), TICK, str(hz)])
    ticker.wait_line("ticking")
    return ticker


def _recorder(out: Path, *extra: str) -> _Proc:
    rec = _Proc([str(BIN / "i24-record"), TICK, "-o", str(out), *extra])
    rec.wait_line(f"recording {TICK}")
    _wait_until(lambda: _in_file(out) >= 3, 60, "the recorder flushes messages")
    return rec


def _ticks(bag: Path) -> list[tuple[int, int]]:
    """(sequence, publication ns) of the ticker's messages, read with rosbags' AnyReader."""
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        texts = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    return [(int(a), int(b)) for a, b in (t.split() for t in texts)]


def test_sigkill_loses_at_most_the_flush_interval(tmp_path: Path, ros_domain: int) -> None:
    out = tmp_path / "rec"
    ticker = _ticker(10.0)
    try:
        rec = _recorder(out)
        _wait_until(lambda: _in_file(out) >= 20, 60, "2 s of traffic in the file")
        flushed = _in_file(out)
        _wait_until(lambda: _in_file(out) > flushed, 60, "the next flush")
        time.sleep(0.75 * FLUSH_S)  # kill just before the flush after it: the worst case
        killed_ns = time.time_ns()
        rec.popen.send_signal(signal.SIGKILL)
        rec.wait(30)
    finally:
        ticker.popen.send_signal(signal.SIGINT)
        ticker.wait(30)
    assert not (out / "metadata.yaml").exists()
    done = subprocess.run([str(BIN / "i24-bag"), "reindex", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    ticks = _ticks(out)
    seqs = [s for s, _ in ticks]
    assert seqs == list(range(seqs[0], seqs[-1] + 1))     # nothing missing in between
    lost_s = (killed_ns - ticks[-1][1]) / 1e9
    print(f"SIGKILL at 10 Hz: {len(ticks)} kept, last one published {lost_s:.2f} s before")
    assert lost_s <= FLUSH_S + DELIVERY_SLACK_S
    with (out / "rec.mcap").open("rb") as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == len(ticks)


def test_first_sigint_drains_at_most_drain_s_under_traffic(tmp_path: Path,
                                                           ros_domain: int) -> None:
    out = tmp_path / "rec"
    ticker = _ticker(100.0)     # never 0.2 s quiet: only the bound ends the drain
    try:
        rec = _recorder(out)
        start = time.monotonic()
        rec.popen.send_signal(signal.SIGINT)
        code = rec.wait(DRAIN_S + MARGIN_S)
        took = time.monotonic() - start
    finally:
        ticker.popen.send_signal(signal.SIGINT)
        ticker.wait(30)
    assert code == 0, rec.text()
    line = next(x for x in rec.out if "wrote" in x)
    drained = float(line.split("(drained ")[1].split(" s")[0])
    print(f"first SIGINT under 100 Hz: drained {drained:.2f} s, exited after {took:.2f} s")
    assert drained <= DRAIN_S + 1.0      # the recorder's own clock; a stalled loop may overrun
    written = int(line.split("wrote ")[1].split(" ")[0])
    assert len(list(BagReader(out, strict=True).messages())) == written > 0


def test_second_sigint_stops_at_once_with_the_bag_closed(tmp_path: Path,
                                                         ros_domain: int) -> None:
    out = tmp_path / "rec"
    ticker = _ticker(100.0)
    try:
        rec = _recorder(out, "--drain-s", "300")
        start = time.monotonic()
        rec.popen.send_signal(signal.SIGINT)
        rec.popen.send_signal(signal.SIGTERM)   # two numbers: pending signals do not merge
        code = rec.wait(MARGIN_S)               # the drain would last 300 s
        took = time.monotonic() - start
    finally:
        ticker.popen.send_signal(signal.SIGINT)
        ticker.wait(30)
    print(f"second SIGINT: exited after {took:.2f} s")
    assert code == 130, rec.text()
    assert "stopped at once (second signal)" in rec.text()
    assert (out / "metadata.yaml").is_file()
    assert len(list(BagReader(out, strict=True).messages())) > 0


@pytest.fixture
def small_bag(tmp_path: Path) -> Path:
    path = tmp_path / "src"
    with BagWriter(path) as writer:
        for i in range(30):
            writer.write("/i24/P01C01/boxes_image", i * 100_000_000,
                         ImageBoxesArray(stamp_ns=i, camera_id="P01C01"))
    return path


@pytest.mark.parametrize("tool", ["i24-record", "i24-play", "i24-launch"])
@pytest.mark.parametrize("delay", [0.0, 0.3, 1.0])
def test_sigint_during_start_up_is_a_clean_exit(tool: str, delay: float, tmp_path: Path,
                                                small_bag: Path, ros_domain: int) -> None:
    launch = tmp_path / "graph.yaml"
    launch.write_text("launch:\n"
                      f"  - node: {{exec: i24-record, name: rec, args: [-a, -o, {tmp_path}/l]}}\n"
                      f"  - node: {{exec: i24-play, name: play, args: [{small_bag}, --loop]}}\n")
    args = {"i24-record": ["-a", "-o", str(tmp_path / "r")],
            "i24-play": [str(small_bag), "--loop"], "i24-launch": [str(launch)]}[tool]
    proc = _Proc([str(BIN / tool), *args])
    try:
        _wait_until(lambda: handles_stop_signals(proc.popen.pid), 60, "handlers installed")
        time.sleep(delay)   # a moment later in the start-up: imports, rclpy.init, the node
        proc.popen.send_signal(signal.SIGINT)
        code = proc.wait(60)
    finally:
        proc.stop()
    assert code == 0, proc.text()
    assert "Traceback" not in proc.text()
    for bag in (tmp_path / "r", tmp_path / "l"):
        if bag.exists():        # a bag it had begun is closed
            list(BagReader(bag, strict=True).messages())


def test_sigint_interrupts_a_waiting_node_construction(ros_domain: int) -> None:
    node = _Proc([sys.executable, str(HERE / "slow_node.py"), "construct"])
    try:
        node.wait_line("constructing")
        start = time.monotonic()
        node.popen.send_signal(signal.SIGINT)
        code = node.wait(MARGIN_S)       # the construction would wait 600 s
    finally:
        node.stop()
    print(f"SIGINT in a node's construction: exited after {time.monotonic() - start:.2f} s")
    assert code == 0 and "slow-node: stopped during start-up" in node.text()
    assert "Traceback" not in node.text()


def test_second_signal_kills_a_node_stuck_in_shutdown(ros_domain: int) -> None:
    node = _Proc([sys.executable, str(HERE / "slow_node.py"), "shutdown"])
    try:
        node.wait_line("spinning")
        node.popen.send_signal(signal.SIGTERM)
        node.wait_line("shutting down")
        node.popen.send_signal(signal.SIGTERM)
        code = node.wait(MARGIN_S)       # on_shutdown would take 600 s
    finally:
        node.stop()
    assert code == -signal.SIGTERM


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _running(pid: int) -> bool:
    """Alive and not a zombie (a reparented zombie waits for init to reap it)."""
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_sigkilled_launcher_leaves_no_orphan_and_a_closed_bag(tmp_path: Path, small_bag: Path,
                                                              ros_domain: int) -> None:
    out = tmp_path / "rec"
    launch = tmp_path / "graph.yaml"
    launch.write_text("launch:\n"
                      "  - node: {exec: i24-record, name: rec, "
                      f"args: [/i24/P01C01/boxes_image, -o, {out}]}}\n"
                      f"  - node: {{exec: i24-play, name: play, args: [{small_bag}, --loop]}}\n")
    launcher = _Proc([str(BIN / "i24-launch"), str(launch)])
    kids: list[int] = []
    try:
        launcher.wait_line("2 nodes up", 90)
        kids = _children(launcher.popen.pid)
        assert len(kids) == 2
        assert all(os.getpgid(k) == k for k in kids)   # each in its own process group
        _wait_until(lambda: _in_file(out) >= 5, 60, "the recorder writes")
        assert all(_running(k) for k in kids) and launcher.popen.poll() is None, (
            launcher.text())
        start = time.monotonic()
        launcher.popen.send_signal(signal.SIGKILL)
        _wait_until(lambda: not any(_running(k) for k in kids), 60, "nodes gone")
        took = time.monotonic() - start
    finally:
        launcher.stop()
        for kid in kids:
            if _running(kid):
                os.kill(kid, signal.SIGKILL)
    print(f"launcher SIGKILLed: its nodes were gone after {took:.2f} s")
    assert (out / "metadata.yaml").is_file(), launcher.text()  # the recorder closed it
    reader = BagReader(out, strict=True)
    assert len(list(reader.messages())) >= 5 and reader.problems == []
