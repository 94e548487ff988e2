"""Benchmark: ImageBoxes throughput through conversion and pub/sub (figures, not a test).

For 20 and 200 boxes per message it prints msg/s and boxes/s, medians over several runs, for
  1. conversion: arrays -> message -> CDR and CDR -> message -> arrays (no middleware);
  2. in-process pub/sub: publisher and subscriber nodes in one process, one executor;
  3. cross-process pub/sub: a subscriber process converting every message back to arrays.
The publisher converts from arrays and the subscriber back to arrays in 2 and 3, as the graph
does.  Target (issue 2): >= 4k msg/s cross-process at 200 boxes on a 2-core machine.

    .venv/bin/python bench/bench_messages.py [--runs 5] [--messages 5000]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.convert import from_msg, to_msg
from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.topics import QosKind, qos_profile

TOPIC = "/bench/boxes_image"


def make_frame(n: int, i: int = 0) -> ImageBoxesArray:
    rng = np.random.default_rng(n)
    return ImageBoxesArray(stamp_ns=1_700_000_000 * 10**9 + i, camera_id="P01C01",
                           corners=rng.random((n, 8, 2)) * 960, classes=rng.integers(0, 8, n),
                           confidences=rng.random(n))


def bench_conversion(n: int, count: int) -> tuple[float, float]:
    from rclpy.serialization import deserialize_message, serialize_message

    from i24_msgs.msg import ImageBoxes

    frame = make_frame(n)
    t0 = time.perf_counter()
    blobs = [serialize_message(to_msg(frame)) for _ in range(count)]
    t1 = time.perf_counter()
    for blob in blobs:
        from_msg(deserialize_message(blob, ImageBoxes))
    t2 = time.perf_counter()
    return count / (t1 - t0), count / (t2 - t1)


def bench_in_process(n: int, count: int) -> float:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from i24_msgs.msg import ImageBoxes

    rclpy.init()
    pub_node, sub_node = rclpy.create_node("bench_pub"), rclpy.create_node("bench_sub")
    qos = qos_profile(QosKind.RECORD)
    received = []
    sub_node.create_subscription(ImageBoxes, TOPIC, lambda m: received.append(from_msg(m)), qos)
    pub = pub_node.create_publisher(ImageBoxes, TOPIC, qos)
    executor = SingleThreadedExecutor()
    executor.add_node(sub_node)
    while pub.get_subscription_count() == 0:
        executor.spin_once(timeout_sec=0.01)
    frame = make_frame(n)
    t0 = time.perf_counter()
    for _ in range(count):
        pub.publish(to_msg(frame))
        executor.spin_once(timeout_sec=0)
    while len(received) < count and time.perf_counter() - t0 < 60:
        executor.spin_once(timeout_sec=0.01)
    elapsed = time.perf_counter() - t0
    pub_node.destroy_node()
    sub_node.destroy_node()
    rclpy.shutdown()
    return len(received) / elapsed


def subscriber_process(count: int, raw: bool) -> None:
    """Child role: receive ``count`` messages, convert each, print the receive rate as JSON.

    ``raw``: take the serialized bytes and decode them with the numpy fast path
    (:func:`i24_msgs_py.cdr.decode_image_boxes`) instead of rclpy message objects."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from i24_msgs.msg import ImageBoxes
    from i24_msgs_py.cdr import decode_image_boxes

    rclpy.init()
    node = rclpy.create_node("bench_sub")
    stamps: list[float] = []

    def on_msg(msg: ImageBoxes | bytes) -> None:
        decode_image_boxes(msg) if raw else from_msg(msg)
        stamps.append(time.perf_counter())

    node.create_subscription(ImageBoxes, TOPIC, on_msg, qos_profile(QosKind.RECORD), raw=raw)
    executor = SingleThreadedExecutor()  # rclpy.spin_once(node) re-adds the node every call
    executor.add_node(node)
    print("ready", flush=True)
    deadline = time.perf_counter() + 120
    while len(stamps) < count and time.perf_counter() < deadline:
        executor.spin_once(timeout_sec=0.1)
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else 0.0
    print(json.dumps({"received": len(stamps), "rate": rate}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def bench_cross_process(n: int, count: int, raw: bool) -> tuple[float, int]:
    import rclpy

    from i24_msgs.msg import ImageBoxes

    child = subprocess.Popen([sys.executable, __file__, "--role", "sub", "--messages",
                              str(count), *(["--raw"] if raw else [])],
                             stdout=subprocess.PIPE, text=True, env=os.environ)
    assert child.stdout is not None
    child.stdout.readline()
    rclpy.init()
    node = rclpy.create_node("bench_pub")
    pub = node.create_publisher(ImageBoxes, TOPIC, qos_profile(QosKind.RECORD))
    while pub.get_subscription_count() == 0:
        time.sleep(0.01)
    frame = make_frame(n)
    for _ in range(count):
        pub.publish(to_msg(frame))
    result = json.loads(child.stdout.readline())
    child.wait(timeout=30)
    node.destroy_node()
    rclpy.shutdown()
    return result["rate"], result["received"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--messages", type=int, default=5000)
    parser.add_argument("--role", choices=["main", "sub"], default="main")
    parser.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "77")
    if args.role == "sub":
        subscriber_process(args.messages, args.raw)
        return
    print(f"ImageBoxes throughput, median of {args.runs} runs x {args.messages} messages")
    print(f"{'boxes':>5} | {'stage':<32} | {'msg/s':>9} | {'boxes/s':>11}")
    for n in (20, 200):
        rows: dict[str, list[float]] = {"to_msg + serialize": [], "deserialize + from_msg": [],
                                        "pub/sub in-process": [], "pub/sub cross-process": [],
                                        "cross-process, raw CDR fast path": []}
        lost = 0
        for _ in range(args.runs):
            enc, dec = bench_conversion(n, args.messages)
            rows["to_msg + serialize"].append(enc)
            rows["deserialize + from_msg"].append(dec)
            rows["pub/sub in-process"].append(bench_in_process(n, args.messages))
            for raw, stage in ((False, "pub/sub cross-process"),
                               (True, "cross-process, raw CDR fast path")):
                rate, received = bench_cross_process(n, args.messages, raw)
                rows[stage].append(rate)
                lost += args.messages - received
        for stage, rates in rows.items():
            med = statistics.median(rates)
            print(f"{n:>5} | {stage:<32} | {med:>9,.0f} | {med * n:>11,.0f}")
        print(f"{n:>5} | cross-process messages lost over all runs: {lost}")
    print("target: >= 4,000 msg/s cross-process at 200 boxes")


if __name__ == "__main__":
    main()
