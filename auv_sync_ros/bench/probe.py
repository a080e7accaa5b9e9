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
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

READY = "auv_sync_ros.bench.probe ready"


def _stamp_ns(msg: Any) -> int:
    st = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _msg_class(type_name: str) -> Any:
    """``pkg/msg/Name`` -> the generated Python class."""
    import importlib

    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _recorder(rec: dict[str, list[int]]) -> Callable[[Any, Any], None]:
    """A two-argument callback, so rclpy passes the MessageInfo with each message."""

    def cb(msg: Any, info: Any) -> None:
        rec["stamp_ns"].append(_stamp_ns(msg))
        rec["source_ns"].append(int(info["source_timestamp"]))
        rec["received_ns"].append(int(info["received_timestamp"]))

    return cb


def run(topics: Sequence[str], out: Path) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from auv_sync_ros.ros import topics as topic_table
    from auv_sync_ros.ros.qos import qos_for

    stop = False

    def _stop(_sig: int, _frame: Any) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_probe")
    data: dict[str, dict[str, list[int]]] = {}
    for t in topics:
        rec: dict[str, list[int]] = {"stamp_ns": [], "source_ns": [], "received_ns": []}
        data[t] = rec

        # rclpy passes MessageInfo to a two-argument callback, although its annotation says one.
        node.create_subscription(
            _msg_class(topic_table.TOPIC_TYPES[t]), t, _recorder(rec), qos_for(t)  # type: ignore[arg-type]
        )
    print(READY, flush=True)
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    out.write_text(json.dumps(data))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from auv_sync_ros.ros import topics as topic_table

    p = argparse.ArgumentParser(prog="auv_sync_ros.bench.probe")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--topic", action="append", default=[])
    a = p.parse_args(argv)
    topics = a.topic or [topic_table.CLOCK, topic_table.ODOM_MASTER, topic_table.ODOM_SLAVE,
                         topic_table.WRENCH_CMD]
    return run(topics, a.out)


if __name__ == "__main__":
    sys.exit(main())
