"""Replay a bag onto a ROS graph: the recorded bytes, with their original timing, and ``/clock``.

Messages are published as the serialized bytes stored in the bag (no re-serialization), in
log-time order, message i at wall time ``t_start + (log_i - log_first) / rate``. ``/clock`` is
the bag's own ``/clock`` (the pair's: ``/ns/clock`` under a namespace) if it has one (always
replayed, whatever ``topics`` selects), else a Clock message carrying the log time is published
there before each new log time, so nodes with
``use_sim_time`` follow the recording. Each topic is published with the QoS its publishers
offered when it was recorded (``metadata.yaml`` or the MCAP channel metadata), or the graph's
profile for known topics.

Run by ``auv-sync replay`` (not one of the graph's nodes): :func:`plan` reads the bag
(:mod:`auv_sync_ros.bag.reader`), :func:`replay` publishes it with rclpy (imported only then).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auv_sync_ros.bag.reader import RawMessages, read_raw
from auv_sync_ros.errors import BagError
from auv_sync_ros.interface import topics as T

CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


@dataclass
class ReplayPlan:
    """What will be published: topics, types, the merged message order and the clock source."""

    contents: RawMessages
    topics: list[str]
    order: np.ndarray  # rows (topic index, message index) in log-time order
    log_times: np.ndarray  # ns, same order
    bag_clock: bool
    start_ns: int
    end_ns: int
    namespace: str = ""
    """The pair's namespace in the bag (``/pair_a``; empty: none or not a pair's bag)."""
    clock_topic: str = T.CLOCK
    """The pair's clock (``/pair_a/clock`` under a namespace, as the launcher remaps it)."""


PAIR_TOPICS = (T.ODOM_MASTER, T.ODOM_SLAVE)
"""What makes a namespace a pair's in a bag (its topics are named as they were on the wire)."""


def plan(bag: Path, topics: Sequence[str] | None = None, start_offset: float = 0.0,
         namespace: str | None = None) -> ReplayPlan:  # fmt: skip
    """Read the bag and order the messages to publish.

    Topics are published under the names they were recorded with. ``namespace`` chooses the pair
    of a bag holding several (then only the topics under it are replayed); the pair's clock
    (``<namespace>/clock``) is the one replayed or, if the bag has none, published.

    Raises
    ------
    BagError
        Not a bag, unknown topics asked for, several pairs and no ``namespace`` (named), or
        nothing to replay after ``start_offset``.
    """
    bc = read_raw(bag)
    present = [t for t in bc.raw if bc.raw[t]]
    if not present:
        raise BagError(f"{bag} holds no messages: nothing to replay")
    try:
        ns = T.pair_namespace(bc.raw, PAIR_TOPICS, namespace) or ""
    except ValueError as exc:
        raise BagError(f"{bag}: {exc}") from None
    clock_topic = f"{ns}{T.CLOCK}"
    if namespace is not None:
        present = [t for t in present if t.startswith(f"{ns}/")]
    if topics:
        unknown = [t for t in topics if t not in bc.raw]
        if unknown:
            raise BagError(f"--topics: {', '.join(unknown)} not in {bag} "
                           f"(it has {', '.join(sorted(bc.raw))})")
        chosen = [t for t in present if t in topics]
    else:
        chosen = list(present)
    bag_clock = bool(bc.raw.get(clock_topic))
    if bag_clock and clock_topic not in chosen:
        chosen.append(clock_topic)
    idx_topic, idx_msg, times = [], [], []
    for i, t in enumerate(chosen):
        n = len(bc.raw[t])
        idx_topic.append(np.full(n, i, dtype=np.int64))
        idx_msg.append(np.arange(n, dtype=np.int64))
        times.append(np.asarray(bc.log_times[t], dtype=np.int64))
    all_t = np.concatenate(times)
    # Stable sort: at equal log times the clock goes first (it was received first in lockstep).
    prio = np.concatenate([np.full(len(x), 0 if chosen[i] == clock_topic else 1)
                           for i, x in enumerate(times)])  # fmt: skip
    order = np.lexsort((prio, all_t))
    rows = np.column_stack([np.concatenate(idx_topic), np.concatenate(idx_msg)])[order]
    all_t = all_t[order]
    t0 = int(all_t[0])
    if start_offset < 0:
        raise BagError(f"--start-offset: must be >= 0 s, got {start_offset:g}")
    keep = all_t >= t0 + round(start_offset * 1e9)
    if not np.any(keep):
        raise BagError(f"--start-offset {start_offset:g} s is past the end of {bag} "
                       f"({(int(all_t[-1]) - t0) / 1e9:g} s long)")
    return ReplayPlan(bc, chosen, rows[keep], all_t[keep], bag_clock, int(all_t[keep][0]), int(all_t[-1]),
                      ns, clock_topic)  # fmt: skip


def _profile(topic: str, recorded: list[dict[str, Any]]) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if recorded:
        q = recorded[0]
        rel = (ReliabilityPolicy.BEST_EFFORT if q.get("reliability") == "best_effort"
               else ReliabilityPolicy.RELIABLE)
        dur = (DurabilityPolicy.TRANSIENT_LOCAL if q.get("durability") == "transient_local"
               else DurabilityPolicy.VOLATILE)
        # History and depth are not propagated by DDS discovery (recorded as unknown/0): keep a deep one.
        depth = int(q.get("depth") or 0)
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 1000), reliability=rel,
                          durability=dur)
    try:
        from auv_sync_ros.ros.qos import QOS_BY_TOPIC

        return QOS_BY_TOPIC[topic]
    except (ImportError, KeyError):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)


def _msg_class(type_name: str) -> Any:
    try:
        return T.message_class(type_name)
    except (ImportError, AttributeError):
        raise BagError(f"cannot replay: message type {type_name} is not installed") from None


def replay(p: ReplayPlan, rate: float = 1.0, loop: bool = False, wait_subscribers: float = 2.0,
           should_stop: Callable[[], bool] = lambda: False, settle: float = 1.0) -> dict[str, Any]:
    """Publish the plan (needs an initialised rclpy context); returns the stats mapping.

    Parameters
    ----------
    rate : float
        Playback speed factor (> 0); 2 plays twice as fast.
    loop : bool
        Start over at the end until ``should_stop()``.
    wait_subscribers : float
        Seconds to wait, before the first message, for every topic to have a subscriber.
    settle : float
        Seconds to wait after that (see below).
    """
    from builtin_interfaces.msg import Time as TimeMsg
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    if not rate > 0 or not np.isfinite(rate):
        raise BagError(f"--rate: must be a positive number, got {rate}")
    node = Node("replay")
    reader = p.contents.reader
    pubs = []
    for t in p.topics:
        table = t[len(p.namespace):] if p.namespace and t.startswith(f"{p.namespace}/") else t
        if t == p.clock_topic:
            table = T.CLOCK
        type_name = reader.topics.get(t) or T.TOPIC_TYPES.get(table, "")
        # Under the name it was recorded with: the wire's, namespace included.
        pubs.append(node.create_publisher(_msg_class(type_name), t, _profile(table, reader.offered_qos(t))))
    clock_pub = None
    if not p.bag_clock:
        clock_pub = node.create_publisher(Clock, p.clock_topic, _profile(T.CLOCK, []))
    deadline = time.monotonic() + wait_subscribers
    while time.monotonic() < deadline and any(pub.get_subscription_count() == 0 for pub in pubs):
        time.sleep(0.02)
    # Matching is per direction: a writer that counts a reader does not mean the reader has
    # matched the writer yet; samples sent before that arrive late (reliable repair), skewed
    # against the other topics, and a consumer that pairs topics by stamp (the monitor) may drop
    # them. A settle time lets discovery finish in both directions.
    time.sleep(max(0.0, settle))
    raws = [p.contents.raw[t] for t in p.topics]
    published = dict.fromkeys(p.topics, 0)
    if clock_pub is not None:
        published[p.clock_topic] = 0
    clock_msg = Clock()
    rows = p.order.tolist()
    times = p.log_times.tolist()
    t_first = times[0]
    passes = 0
    while True:
        wall0 = time.monotonic()
        last_clock = None
        for (ti, mi), lt in zip(rows, times, strict=True):
            if should_stop():
                break
            ahead = wall0 + (lt - t_first) / 1e9 / rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
            if clock_pub is not None and lt != last_clock:
                clock_msg.clock = TimeMsg(sec=lt // 1_000_000_000, nanosec=lt % 1_000_000_000)
                clock_pub.publish(clock_msg)
                published[p.clock_topic] += 1
                last_clock = lt
            pubs[ti].publish(raws[ti][mi])
            published[p.topics[ti]] += 1
        passes += 1
        if not loop or should_stop():
            break
    from rclpy.duration import Duration

    for pub in pubs:
        pub.wait_for_all_acked(Duration(seconds=5.0))
    node.destroy_node()
    return {"node": "replay", "published": published, "received": {}, "passes": passes,
            "warnings": list(p.contents.warnings)}


