"""``recorder`` node: record graph topics into a rosbag2 MCAP bag.

Parameters
----------
bag_path : string
    rosbag2 directory to create (must not exist).
topics : string array
    Topics to record; default every topic of :data:`auv_sync_ros.interface.topics.TOPIC_TYPES`. An entry
    ``"*"`` also records any other topic discovered on the graph (except ``/rosout`` and
    ``/parameter_events``), polled every ``discovery_period`` seconds.
chunk_size : int
    MCAP chunk size in (uncompressed) bytes (default 1 MiB).
flush_period : double
    Wall-clock seconds after which an open chunk is closed and flushed even if not full (bounds
    what a SIGKILL loses; default 1.0).
compression : string
    MCAP chunk compression: ``zstd`` (default, as rosbag2's MCAP plugin), ``lz4`` or ``none``.
max_bag_size : int
    Split the bag into a new ``<name>_<i>.mcap`` once the current file holds this many bytes
    (0 = never, the default), like ``ros2 bag record --max-bag-size``.
max_bag_duration : double
    Split once a file spans this many seconds of log time (0 = never, the default), like
    ``ros2 bag record --max-bag-duration``.
use_sim_time : bool
    As for every node; the launcher sets it true, so log times are sim times.

What is stored: the serialized CDR bytes exactly as received (``raw=True``, no
re-serialization); log time = receive time on the node's ROS clock; publish time = the
middleware's source timestamp; each topic's offered QoS (queried from the graph when its first
message arrives). Subscriptions are RELIABLE, KEEP_ALL, with each known topic's durability, so a
reliable publisher never loses a sample to the recorder.

On SIGINT/SIGTERM the node drains what the middleware still holds, closes the bag, prints
``auv_sync_ros.stats {json}`` and exits 0. Bad parameters exit 2 with one line on stderr.

The bag is written with the ``mcap`` library (:mod:`auv_sync_ros.bag.writer`); a native ROS 2
install gets it with ``pip install mcap`` (docs/bags.md).
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from auv_sync_ros.bag.metadata import INFINITE_NS, QosDict, qos_dict
from auv_sync_ros.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, Rosbag2Writer
from auv_sync_ros.errors import EXIT_USAGE, AuvSyncError, BagError, ParameterError
from auv_sync_ros.interface import topics as topic_table
from auv_sync_ros.ros.protocol import stats_line
from auv_sync_ros.ros.runtime import Readiness, help_requested, node_help

NODE_NAME = "recorder"
WILDCARD = "*"
EXCLUDED_BY_WILDCARD = frozenset({"/rosout", "/parameter_events"})


def _duration_ns(d: Duration) -> int:
    ns = int(d.nanoseconds)
    # rclpy reports "infinite" as 0x7FFF... or as the Foxy-era 2147483647 s + 4294967295 ns.
    return INFINITE_NS if ns >= INFINITE_NS or ns < 0 else ns


def qos_to_dict(q: QoSProfile) -> QosDict:
    """An rclpy QoSProfile as a v9 metadata QoS mapping."""
    return qos_dict(
        history=q.history.name.lower(),
        depth=int(q.depth),
        reliability=q.reliability.name.lower(),
        durability=q.durability.name.lower(),
        deadline_ns=_duration_ns(q.deadline),
        lifespan_ns=_duration_ns(q.lifespan),
        liveliness=q.liveliness.name.lower(),
        liveliness_lease_duration_ns=_duration_ns(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions),
    )


def _durability_for(topic: str) -> DurabilityPolicy:
    # Known topics: the durability their publishers offer (a transient-local reader would not match a
    # volatile writer). Unknown (wildcard) topics: volatile, which matches every writer.
    try:
        from auv_sync_ros.ros.qos import QOS_BY_TOPIC

        return QOS_BY_TOPIC[topic].durability
    except (ImportError, KeyError):
        return DurabilityPolicy.VOLATILE


def subscription_qos(topic: str) -> QoSProfile:
    """RELIABLE, KEEP_ALL reader with the topic's durability: nothing a reliable writer sends is dropped."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=_durability_for(topic),
    )


class _Topic:
    __slots__ = ("count", "name", "qos", "registered", "resolved", "type_name")

    def __init__(self, name: str, type_name: str, resolved: str) -> None:
        self.name = name  # as the table names it (the stats line): without the recorder's namespace
        self.resolved = resolved  # as the graph and the bag name it
        self.type_name = type_name
        self.registered = False
        self.count = 0
        self.qos: list[QosDict] | None = None


class Recorder:
    """The recording logic, bound to an rclpy node (kept apart from ``main`` for tests and benchmarks).

    Parameters
    ----------
    node : rclpy.node.Node
        Node that owns the subscriptions; its clock gives the log times.
    bag_path : pathlib.Path
        Bag directory to create.
    topics : sequence of str
        Topic names (``"*"`` for discovery); types come from the topic table or, for discovered
        topics, from the graph.
    chunk_size : int
        MCAP chunk size (bytes).
    flush_period : float
        Wall seconds after which an open chunk is flushed.
    compression : str
        Chunk compression (``zstd``, ``lz4``, ``none``).
    max_bag_size : int
        Bytes per file before the bag splits (0: never).
    max_bag_duration : float
        Seconds of log time per file before the bag splits (0: never).
    """

    def __init__(self, node: Node, bag_path: Path, topics: Sequence[str], chunk_size: int,
                 flush_period: float, discovery_period: float = 1.0, compression: str = "zstd",
                 max_bag_size: int = 0, max_bag_duration: float = 0.0,
                 custom_data: dict[str, str] | None = None) -> None:
        self.node = node
        extra = {"namespace": node.get_namespace()} if node.get_namespace() != "/" else {}
        self.writer = Rosbag2Writer(bag_path, chunk_size, compression, max_bag_size,
                                    round(max_bag_duration * 1e9),
                                    custom_data={**extra, **(custom_data or {})} or None)
        self._topics: dict[str, _Topic] = {}
        self._subs: list[Any] = []
        self._clock = node.get_clock()
        self.wildcard = WILDCARD in topics
        self.flush_period = flush_period
        self._last_flush = time.monotonic()
        self.closed = False
        for name in topics:
            if name == WILDCARD:
                continue
            type_name = topic_table.TOPIC_TYPES.get(name)
            if type_name is None:
                raise ParameterError(
                    "topics", f"{name} is not a graph topic (known: {', '.join(topic_table.TOPIC_TYPES)}; "
                    f"use '*' to record discovered topics)"
                )
            self._subscribe(name, type_name)
        # A tenth of the period: the open chunk is at most ~1.1 flush periods old when it is written.
        node.create_timer(max(flush_period / 10.0, 0.01), self._flush_if_due)
        node.create_timer(0.5, self._learn_qos)
        if self.wildcard:
            node.create_timer(discovery_period, self._discover)

    # -- subscriptions --------------------------------------------------------------------------

    def _subscribe(self, name: str, type_name: str) -> None:
        try:
            msg_type = topic_table.message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.node.get_logger().warning(f"not recording {name}: message type {type_name} is not installed")
            return
        # A table topic is the pair's, in the recorder's namespace. The bag names it as it is on the
        # wire (``/pair_a/auv_m/odom``, as rosbag2 does); the stats name it as the table does.
        sub_name = topic_table.rel(name) if name in topic_table.TOPIC_TYPES else name
        topic = _Topic(name, type_name, self.node.resolve_topic_name(sub_name))
        self._topics[name] = topic
        writer = self.writer
        clock = self._clock

        def on_message(data: bytes, info: dict[str, Any]) -> None:
            # Receive time on the ROS clock first: it is the log time the bag is indexed by.
            now = clock.now().nanoseconds
            if not topic.registered:
                self._register(topic)
            writer.write(topic.resolved, now, data, int(info.get("source_timestamp", now)),
                         int(info.get("publication_sequence_number", 0)))
            topic.count += 1

        # rclpy passes MessageInfo to a two-argument callback; its stubs only know one argument.
        sub = self.node.create_subscription(msg_type, sub_name, on_message, subscription_qos(name),  # type: ignore[arg-type]
                                            raw=True)
        self._subs.append((sub, on_message))

    def take_all(self, max_per_topic: int = 2000) -> int:
        """Take every message waiting on the subscriptions, bypassing the executor; returns how many.

        The executor costs tens of microseconds per message (a wait set per dispatch); taking in
        a loop from each subscription's handle records several times faster, so bursts at lockstep
        speed never back up into the publishers' history.
        """
        n = 0
        for sub, on_message in self._subs:
            handle = sub.handle
            msg_type = sub.msg_type
            with handle:
                for _ in range(max_per_topic):
                    got = handle.take_message(msg_type, True)
                    if got is None:
                        break
                    on_message(got[0], got[1])
                    n += 1
        return n

    def _offered_qos(self, name: str) -> list[QosDict]:
        try:
            infos = self.node.get_publishers_info_by_topic(name)
        except Exception:  # graph query failed (shutting down): record no profiles rather than die
            return []
        return [qos_to_dict(i.qos_profile) for i in infos]

    def _register(self, topic: _Topic) -> None:
        if topic.qos is None or not topic.qos:
            topic.qos = self._offered_qos(topic.resolved)
        self.writer.add_topic(topic.resolved, topic.type_name, topic.qos)
        topic.registered = True

    def _discover(self) -> None:
        known = {t.resolved for t in self._topics.values()}
        for name, types in self.node.get_topic_names_and_types():
            if name in self._topics or name in known or name in EXCLUDED_BY_WILDCARD or not types:
                continue
            self._subscribe(name, types[0])

    def _flush_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= self.flush_period:
            self.writer.flush()
            self._last_flush = now

    def _learn_qos(self) -> None:
        # Learn the offered QoS while the publishers are alive (they may be gone at close).
        for t in self._topics.values():
            if t.qos is None or not t.qos:
                q = self._offered_qos(t.resolved)
                if q:
                    t.qos = q

    # -- results --------------------------------------------------------------------------------

    def received(self) -> dict[str, int]:
        """Messages recorded per topic."""
        return {t.name: t.count for t in self._topics.values()}

    def close(self) -> dict[str, Any]:
        """Register topics that never got a message, then close the bag; returns the metadata."""
        for t in self._topics.values():
            if not t.registered:
                self._register(t)
        self.closed = True
        return self.writer.close()


def _number(p: Parameter, lo: float, hi: float) -> bool:
    return p.type_ in (Parameter.Type.DOUBLE, Parameter.Type.INTEGER) and lo <= float(p.value) <= hi


# The recorder's parameters, each once: (name, default, what it is, the rule, its check). The
# rule text is the ParameterDescriptor's constraint and the error message of a bad value.
_PARAMS: tuple[tuple[str, Any, str, str, Callable[[Parameter], bool]], ...] = (
    ("bag_path", "", "rosbag2 directory to create (an existing path exits 2)",
     "must be set to a directory to create (string)",
     lambda p: p.type_ == Parameter.Type.STRING and bool(p.value)),
    ("topics", list(topic_table.TOPIC_TYPES),
     "topics to record; \"*\" also records topics discovered at run time", "must be a non-empty string array",
     lambda p: p.type_ == Parameter.Type.STRING_ARRAY and bool(p.value)),
    ("chunk_size", DEFAULT_CHUNK_SIZE, "MCAP chunk size in uncompressed bytes",
     "must be an integer in [1024, 2^30] bytes",
     lambda p: p.type_ == Parameter.Type.INTEGER and 1024 <= int(p.value) <= 1 << 30),
    ("flush_period", 1.0, "wall seconds after which an open chunk is written anyway",
     "must be a number in [0.01, 3600] s", lambda p: _number(p, 0.01, 3600.0)),
    ("compression", "zstd", "chunk compression", f"must be one of {', '.join(COMPRESSIONS)}",
     lambda p: p.type_ == Parameter.Type.STRING and p.value in COMPRESSIONS),
    ("max_bag_size", 0, "split the bag into a new file past this many bytes (0: never)",
     "must be an integer >= 0 bytes (0: no split by size)",
     lambda p: p.type_ == Parameter.Type.INTEGER and int(p.value) >= 0),
    ("max_bag_duration", 0.0, "split the bag into a new file past this many seconds of log time (0: never)",
     "must be a number >= 0 s (0: no split by duration)",
     lambda p: _number(p, 0.0, 1e9) and float(p.value) < 1e9),
    # As `ros2 bag record --custom-data KEY=VALUE`: the launcher stores the controller's name there,
    # which analysis reads back (a PID run is not told from OSM-ADP by its weights).
    # ([""]: rclpy needs a typed default; empty entries are none.)
    ("custom_data", [""], "KEY=VALUE entries stored in metadata.yaml's custom_data",
     "must be a string array of KEY=VALUE entries", lambda p: p.type_ == Parameter.Type.STRING_ARRAY),
)


def _params(node: Node) -> tuple[Path, list[str], dict[str, Any]]:
    got: dict[str, Any] = {}
    for name, default, meaning, rule, ok in _PARAMS:
        descriptor = ParameterDescriptor(description=meaning, additional_constraints=rule, read_only=True)
        node.declare_parameter(name, default, descriptor)
        p = node.get_parameter(name)
        if not ok(p):
            raise ParameterError(name, rule)
        got[name] = p.value
    custom: dict[str, str] = {}
    for item in (i for i in got["custom_data"] if i):
        key, eq, value = str(item).partition("=")
        if not eq or not key:
            raise ParameterError("custom_data", f"entries are KEY=VALUE strings, got {item!r}")
        custom[key] = value
    options = {"chunk_size": int(got["chunk_size"]), "flush_period": float(got["flush_period"]),
               "compression": str(got["compression"]), "max_bag_size": int(got["max_bag_size"]),
               "max_bag_duration": float(got["max_bag_duration"]), "custom_data": custom}
    return Path(str(got["bag_path"])), list(got["topics"]), options


def print_stats(received: dict[str, int], bag: str) -> None:
    """The shutdown stats line of the ARCHITECTURE contract (stdout, one line)."""
    line = {"node": NODE_NAME, "published": {}, "received": received, "bag": bag}
    print(stats_line(line), flush=True)


def spin_step(executor: Any, recorder: Recorder, timeout: float = 0.05) -> int:
    """Take what is waiting, then let the executor run timers and the /clock TimeSource once."""
    n = recorder.take_all()
    executor.spin_once(timeout_sec=0.0 if n else timeout)
    return n


def drain(executor: Any, recorder: Recorder, quiet_s: float = 0.3, max_s: float = 10.0) -> None:
    """Spin until nothing arrived for ``quiet_s`` (or ``max_s`` passed): empty the middleware queues."""
    deadline = time.monotonic() + max_s
    last_total = -1
    quiet_since = time.monotonic()
    while time.monotonic() < deadline:
        spin_step(executor, recorder)
        total = sum(recorder.received().values())
        if total != last_total:
            last_total = total
            quiet_since = time.monotonic()
        elif time.monotonic() - quiet_since >= quiet_s:
            return


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``recorder`` (``ros2 run auv_sync_ros recorder --ros-args -p bag_path:=...``)."""
    args = list(sys.argv if argv is None else argv)
    if help_requested(args):
        rows = [(n, f"{type(d).__name__}, default {d!r}", f"{m}; {r}") for n, d, m, r, _ in _PARAMS]
        print(node_help(NODE_NAME, __doc__ or "", rows), flush=True)
        return 0
    stop = {"flag": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["flag"] = True

    # Our own handlers: rclpy's would tear the context down before we could drain and close the bag.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = Node(NODE_NAME)
    recorder: Recorder | None = None
    code = 0
    try:
        bag_path, topics, options = _params(node)
        recorder = Recorder(node, bag_path, topics, **options)
        node.get_logger().info(f"recording {len(recorder.received())} topics into {bag_path}")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        readiness = Readiness(node)
        while not stop["flag"]:
            readiness.poll()
            spin_step(executor, recorder)
        drain(executor, recorder)
        recorder.close()
        print_stats(recorder.received(), str(bag_path))
    except AuvSyncError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        code = EXIT_USAGE
        if recorder is not None and not recorder.closed:
            try:
                recorder.close()
            except (AuvSyncError, OSError):
                pass
    except OSError as exc:
        print(f"recorder: error: {BagError(str(exc))}", file=sys.stderr)
        code = EXIT_USAGE
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
