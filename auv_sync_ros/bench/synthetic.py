"""Synthetic publisher for the recorder's zero-loss tests and its throughput benchmark.

``python -m auv_sync_ros.bench.synthetic --rate HZ --count N [--topic T ...] [--clock-dt DT]``
waits until every topic has a subscriber, then publishes ``N`` messages on each topic, round
robin, at ``HZ`` messages per second in total (0 = as fast as possible), with the graph's QoS
profiles and types from the topic table. With ``--clock-dt`` it first publishes ``/clock`` =
k * DT before each round, like the lockstep clock. Message k carries k in its header stamp
(sec = k // 1000, nanosec = (k % 1000) * 1e6) or, for arrays, in data[0], so a bag can be checked
for gaps and duplicates. It waits for every message to be acknowledged, then prints the stats
line ``auv_sync_ros.stats {"node": "synthetic", "published": {...}, ...}`` and the achieved rate.

Not a graph node: a benchmark and test tool (rclpy and message packages only).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_sync_ros.interface import topics as topic_table
from auv_sync_ros.ros.protocol import stats_line

DEFAULT_TOPICS = (topic_table.ODOM_MASTER, topic_table.ODOM_SLAVE, topic_table.WRENCH_CMD,
                  topic_table.CONTROLLER_STATUS)


def _qos(topic: str) -> QoSProfile:
    try:
        from auv_sync_ros.ros.qos import QOS_BY_TOPIC

        return QOS_BY_TOPIC[topic]
    except (ImportError, KeyError):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def _stamp(k: int) -> TimeMsg:
    return TimeMsg(sec=k // 1000, nanosec=(k % 1000) * 1_000_000)


def _factory(type_name: str) -> Callable[[int], Any]:
    cls = topic_table.message_class(type_name)
    if type_name == "std_msgs/msg/Float64MultiArray":
        def make_array(k: int) -> Any:
            m = cls()
            m.data = [float(k)] + [0.5] * 40
            return m
        return make_array
    if type_name == "rosgraph_msgs/msg/Clock":
        def make_clock(k: int) -> Any:
            m = cls()
            m.clock = _stamp(k)
            return m
        return make_clock
    if type_name == "diagnostic_msgs/msg/DiagnosticArray":
        def make_diag(k: int) -> Any:
            m = cls()
            m.header.stamp = _stamp(k)
            return m
        return make_diag

    def make_stamped(k: int) -> Any:
        m = cls()
        m.header.stamp = _stamp(k)
        m.header.frame_id = topic_table.FRAME_WORLD
        return m
    return make_stamped


def _fast(type_name: str) -> Callable[[int], bytes]:
    """Serialized message k, patched into a serialized template (serializing costs more than DDS)."""
    import struct

    from rclpy.serialization import serialize_message

    make = _factory(type_name)
    template = serialize_message(make(0))
    if type_name == "std_msgs/msg/Float64MultiArray":
        at = len(template) - 8 * 41  # data[0]: the array is the message's tail
        head, tail = template[:at], template[at + 8:]
        return lambda k: head + struct.pack("<d", float(k)) + tail
    # Every other type starts with a builtin_interfaces/Time (header.stamp or clock) after the CDR header.
    head, tail = template[:4], template[12:]
    return lambda k: head + struct.pack("<iI", k // 1000, (k % 1000) * 1_000_000) + tail


def stamp_index(sec: int, nanosec: int) -> int:
    """Inverse of the publisher's stamp encoding: message index k."""
    return sec * 1000 + nanosec // 1_000_000


def run(topics: Sequence[str], count: int, rate: float, clock_dt: float = 0.0,
        match_timeout: float = 20.0, ack_timeout: float = 30.0) -> dict[str, Any]:
    """Publish and return the stats mapping (needs an initialised rclpy context)."""
    node = Node("synthetic")
    pubs = []
    for t in topics:
        type_name = topic_table.TOPIC_TYPES[t]
        cls = topic_table.message_class(type_name)
        pubs.append((t, node.create_publisher(cls, t, _qos(t)), _fast(type_name)))
    clock_pub = None
    clock_make = None
    if clock_dt > 0:
        clock_pub = node.create_publisher(_factory_cls(topic_table.CLOCK), topic_table.CLOCK,
                                          _qos(topic_table.CLOCK))
        clock_make = _factory(topic_table.TOPIC_TYPES[topic_table.CLOCK])
    deadline = time.monotonic() + match_timeout
    waiting = [p for p in pubs]
    while waiting and time.monotonic() < deadline:
        waiting = [p for p in waiting if p[1].get_subscription_count() == 0]
        time.sleep(0.02)
    if waiting:
        node.destroy_node()
        raise TimeoutError(f"no subscriber on {', '.join(p[0] for p in waiting)} after {match_timeout:g} s")
    published = {t: 0 for t in topics}
    if clock_pub is not None:
        published[topic_table.CLOCK] = 0
    period = 1.0 / rate if rate > 0 else 0.0
    t0 = time.monotonic()
    i = 0
    for k in range(count):
        if clock_pub is not None and clock_make is not None:
            ns = round(k * clock_dt * 1e9)
            m = clock_make(0)
            m.clock = TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            clock_pub.publish(m)
            published[topic_table.CLOCK] += 1
        for t, pub, make in pubs:
            if period:
                ahead = t0 + i * period - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
            pub.publish(make(k))
            published[t] += 1
            i += 1
    elapsed = time.monotonic() - t0
    acked = all(p[1].wait_for_all_acked(rclpy.duration.Duration(seconds=ack_timeout)) for p in pubs)
    if clock_pub is not None:
        acked = acked and clock_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=ack_timeout))
    node.destroy_node()
    return {"node": "synthetic", "published": published, "received": {},
            "elapsed_s": elapsed, "rate_hz": i / elapsed if elapsed > 0 else 0.0, "acked": acked}


def _factory_cls(topic: str) -> Any:
    return topic_table.message_class(topic_table.TOPIC_TYPES[topic])


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry (see the module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.bench.synthetic")
    ap.add_argument("--topic", action="append", choices=sorted(topic_table.TOPIC_TYPES))
    ap.add_argument("--count", type=int, default=1000, help="messages per topic")
    ap.add_argument("--rate", type=float, default=1000.0, help="total messages/s (0 = unpaced)")
    ap.add_argument("--clock-dt", type=float, default=0.0, help="publish /clock = k*DT before round k")
    args = ap.parse_args(argv)
    rclpy.init()
    try:
        stats = run(args.topic or DEFAULT_TOPICS, args.count, args.rate, args.clock_dt)
    except TimeoutError as exc:
        print(f"synthetic: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    print(stats_line(stats), flush=True)
    return 0 if stats["acked"] else 1


GRAPH_TOPICS = (topic_table.CLOCK, topic_table.ODOM_MASTER, topic_table.ODOM_SLAVE, topic_table.WRENCH_CMD,
                topic_table.CONTROLLER_STATUS)
"""Topics :func:`trajectory_messages` writes, in the order of each row."""


def trajectory_messages(traj: Any, *, clock: bool = True,
                        drop: dict[str, set[int]] | None = None) -> Iterator[tuple[str, int, bytes]]:
    """A core Trajectory as the graph would have published it: ``(topic, t_k in ns, CDR bytes)``.

    One message per row k on each of ``/clock`` (optional), both odometry topics, the wrench and
    the controller status (layout of :func:`auv_sync_ros.ros.conversions.status_layout`).
    ``drop`` maps a topic to row indices to leave out (for gap tests).
    """
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from auv_sync_ros.ros import conversions as cv

    drop = drop or {}
    nw = traj.weights.shape[1]
    om, os_, wm, sm, cm = Odometry(), Odometry(), WrenchStamped(), Float64MultiArray(), Clock()
    sm.layout.dim = cv.status_layout(nw)
    for k in range(len(traj.t)):
        ns = cv.seconds_to_ns(float(traj.t[k]))
        stamp = cv.ns_to_stamp(ns)
        xm = tuple(float(v) for v in (*traj.eta_m[k], *traj.nu_m[k]))
        xs = tuple(float(v) for v in (*traj.eta_s[k], *traj.nu_s[k]))
        msgs: list[tuple[str, Any]] = []
        if clock:
            cm.clock = stamp
            msgs.append((topic_table.CLOCK, cm))
        msgs.append((topic_table.ODOM_MASTER, cv.state_to_odometry(om, xm, stamp, topic_table.FRAME_WORLD,
                                                                    topic_table.FRAME_MASTER)))
        msgs.append((topic_table.ODOM_SLAVE, cv.state_to_odometry(os_, xs, stamp, topic_table.FRAME_WORLD,
                                                                   topic_table.FRAME_SLAVE)))
        msgs.append((topic_table.WRENCH_CMD, cv.wrench_to_msg(wm, traj.wrench_s[k], stamp,
                                                               topic_table.FRAME_SLAVE)))
        sm.data = [float(traj.t[k]), *traj.s[k], *traj.rho[k], *traj.S[k], *traj.tau[k], *traj.wrench_s[k],
                   float(traj.cost[k]), float(traj.critic[k]), float(traj.hjb[k]),
                   1.0 if traj.guard[k] else 0.0, 0.0, 1.0, *traj.weights[k]]
        msgs.append((topic_table.CONTROLLER_STATUS, sm))
        for name, m in msgs:
            if k not in drop.get(name, ()):
                yield name, ns, serialize_message(m)


def trajectory_to_bag(traj: Any, bag_dir: Any, *, clock: bool = True, chunk_size: int = 1 << 20,
                      drop: dict[str, set[int]] | None = None, compression: str = "zstd",
                      max_bag_size: int = 0, max_bag_duration_ns: int = 0) -> dict[str, int]:
    """Write :func:`trajectory_messages` into a new bag (log time = stamp = t_k).

    The keywords but ``clock`` and ``drop`` go to :class:`~auv_sync_ros.bag.writer.Rosbag2Writer`.
    Returns the message count per topic.
    """
    from auv_sync_ros.bag.metadata import qos_dict
    from auv_sync_ros.bag.writer import Rosbag2Writer

    custom = {"controller": traj.controller, "source": "trajectory"}
    w = Rosbag2Writer(bag_dir, chunk_size, compression, max_bag_size, max_bag_duration_ns, custom_data=custom)
    q = [qos_dict(depth=1000, durability="transient_local")]
    for n in GRAPH_TOPICS[0 if clock else 1:]:
        w.add_topic(n, topic_table.TOPIC_TYPES[n], q)
    for name, ns, data in trajectory_messages(traj, clock=clock, drop=drop):
        w.write(name, ns, data)
    w.close()
    return w.counts()


if __name__ == "__main__":
    sys.exit(main())
