"""Timestamp probe: a subscriber that records, per message, its stamp and the DDS timestamps.

Run as ``python -m auv_sync_ros.bench.probe --out FILE [--topic T ...]`` in the graph's
environment. It prints ``auv_sync_ros.bench.probe ready`` once subscribed and, on SIGINT or
SIGTERM, writes ``{topic: {"stamp_ns": [...], "source_ns": [...], "received_ns": [...]}}`` to
``FILE`` and exits 0.

``source_ns`` is the writer's DDS source timestamp (taken by Fast DDS when the publisher wrote the
sample) and ``received_ns`` the reader's reception timestamp, both on the system clock shared by
every process of the machine. Jitter and latency are computed from ``source_ns``: they then describe
the publishing nodes and not this probe's own scheduling.
"""

from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

READY = "auv_sync_ros.bench.probe ready"


def stamp_ns(data: bytes) -> int:
    """The stamp of a serialized message whose first field is a ``builtin_interfaces/Time``.

    True of every probed type: ``std_msgs/Header`` leads Odometry and WrenchStamped, and
    ``rosgraph_msgs/Clock`` is a Time. CDR: a 4-byte encapsulation header (byte 1 odd = little
    endian), then ``int32 sec, uint32 nanosec``.
    """
    sec, nsec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nsec)


def run(topics: Sequence[str], out: Path) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from auv_sync_ros.interface import topics as topic_table
    from auv_sync_ros.ros.qos import qos_for

    stop = False

    def _stop(_sig: int, _frame: Any) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_probe", start_parameter_services=False)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    data: dict[str, dict[str, list[int]]] = {}
    subs = []
    for t in topics:
        rec: dict[str, list[int]] = {"stamp_ns": [], "source_ns": [], "received_ns": []}
        data[t] = rec
        cb = _recorder(rec)
        # raw: no deserialization, the stamp is read from the CDR bytes; the probe must cost the
        # measured graph as little CPU as possible.
        sub = node.create_subscription(
            topic_table.message_class(topic_table.TOPIC_TYPES[t]), t, cb, qos_for(t), raw=True  # type: ignore[arg-type]
        )
        subs.append((sub, cb))
    print(READY, flush=True)
    try:
        while not stop:
            n = _take_all(subs)
            executor.spin_once(timeout_sec=0.0 if n else 0.05)
        _take_all(subs)
    finally:
        executor.shutdown(timeout_sec=0.5)
        node.destroy_node()
        rclpy.try_shutdown()
    out.write_text(json.dumps(data))
    return 0


def _recorder(rec: dict[str, list[int]]) -> Callable[[bytes, Any], None]:
    """A two-argument callback, so rclpy passes the MessageInfo with each message."""

    def cb(msg: bytes, info: Any) -> None:
        rec["stamp_ns"].append(stamp_ns(msg))
        rec["source_ns"].append(int(info["source_timestamp"]))
        rec["received_ns"].append(int(info["received_timestamp"]))

    return cb


def _take_all(subs: Sequence[tuple[Any, Callable[[bytes, Any], None]]], limit: int = 2000) -> int:
    """Take every waiting message straight from the subscriptions (the executor costs tens of µs
    per message; taking in a loop keeps up with a lockstep graph at full speed)."""
    n = 0
    for sub, cb in subs:
        with sub.handle:
            for _ in range(limit):
                got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                cb(got[0], got[1])
                n += 1
    return n


def main(argv: Sequence[str] | None = None) -> int:
    from auv_sync_ros.interface import topics as topic_table

    p = argparse.ArgumentParser(prog="auv_sync_ros.bench.probe")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--topic", action="append", default=[])
    a = p.parse_args(argv)
    topics = a.topic or [topic_table.CLOCK, topic_table.ODOM_MASTER, topic_table.ODOM_SLAVE,
                         topic_table.WRENCH_CMD]
    return run(topics, a.out)


if __name__ == "__main__":
    sys.exit(main())
