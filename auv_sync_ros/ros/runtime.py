"""What every node's ``main()`` shares: init, parameter errors, spin, stats line, clean exit.

* Bad parameters: one line ``<node>: error: <param>: <constraint>`` on stderr, exit code 2.
* Ctrl-C (``KeyboardInterrupt``) or an external shutdown: exit 0, as in ros2/examples.
* Readiness: once every endpoint has matched its peers, ``auv_sync_ros.ready`` on stdout
  (:class:`Readiness`); the launcher unpauses the clock when every node has said so.
* Stop: SIGINT/SIGTERM waits until every reliable reader acknowledged every sample (zero loss);
  :data:`~auv_sync_ros.ros.protocol.ABORT_SIGNAL` (another node died) waits at most
  :data:`ABORT_FLUSH_BUDGET_S`.
* At shutdown every node prints ``auv_sync_ros.stats {json}`` (ARCHITECTURE.md) to stdout.

Executor: ``rclpy.experimental.EventsExecutor`` driven by ``spin_once`` (see :func:`make_executor`).
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from auv_sync_ros.errors import EXIT_USAGE, AuvSyncError
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import protocol
from auv_sync_ros.ros.protocol import STATS_PREFIX

__all__ = ["STATS_PREFIX", "Readiness", "Stats", "flush_publishers", "run_node", "warn_unused_overrides"]


class Stats:
    """Message counters of one node, printed as the shutdown stats line."""

    def __init__(self, node: str) -> None:
        self.node = node
        self.published: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self.extra: dict[str, Any] = {}

    def line(self) -> str:
        """``auv_sync_ros.stats {json}`` with published/received counts per topic."""
        body: dict[str, Any] = {
            "node": self.node,
            "published": dict(self.published),
            "received": dict(self.received),
        }
        if self.rejected:
            body["rejected"] = dict(self.rejected)
        body.update(self.extra)
        return protocol.stats_line(body)

    def refuse(self, node: Node, topic: str, stamp_ns: int, problem: str) -> None:
        """Count a refused message on ``topic`` and say why (a WARN at most once a second)."""
        self.rejected[topic] += 1
        node.get_logger().warning(
            f"refused {topic} stamped {stamp_ns * 1e-9:.3f} s: {problem}", throttle_duration_sec=1.0
        )


class Readiness:
    """Tells the launcher, once, that every endpoint of ``node`` has matched its peers.

    What each endpoint needs comes from the topic table (:func:`auv_sync_ros.interface.topics.expected_peers`)
    and the graph's composition the launcher puts in the environment; each writer counts its
    matched readers (``get_subscription_count``), each reader its matched writers
    (``get_publisher_count``): what DDS itself has matched, not what discovery has seen. A node
    started outside the launcher (no such environment) has no one to report to and is ready at once.
    The counts are lower bounds: a test's extra reader, or rclpy's own ``/clock`` subscription
    beside a plant's, may add to them. Readers outside the graph that must have matched too (a
    test's tap) are given per topic in :data:`~auv_sync_ros.ros.protocol.GRAPH_OBSERVERS_VAR`.
    Topics are compared by their resolved names (namespace and remaps applied).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.name = node.get_name()
        members = os.environ.get(protocol.GRAPH_NODES_VAR, "").split()
        lockstep = os.environ.get(protocol.GRAPH_MODE_VAR, "lockstep") == "lockstep"
        expected = T.expected_peers(self.name, members, lockstep) if members else {}
        for topic, n in protocol.parse_observers(os.environ.get(protocol.GRAPH_OBSERVERS_VAR, "")).items():
            key = ("pub", topic)
            if key in expected:
                expected[key] += n
        self.expected = {(kind, node.resolve_topic_name(T.rel(topic))): n
                         for (kind, topic), n in expected.items()}  # fmt: skip
        self.ready = not members

    def missing(self) -> list[str]:
        """The endpoints still short of peers, as ``"pub /topic 1/2"``."""
        out = []
        for pub in self.node.publishers:
            want = self.expected.get(("pub", pub.topic_name), 0)
            have = pub.get_subscription_count()
            if have < want:
                out.append(f"pub {pub.topic_name} {have}/{want}")
        for sub in self.node.subscriptions:
            want = self.expected.get(("sub", sub.topic_name), 0)
            have = sub.get_publisher_count()
            if have < want:
                out.append(f"sub {sub.topic_name} {have}/{want}")
        return out

    def poll(self) -> bool:
        """Check the endpoints; print the readiness line the first time all are matched."""
        if not self.ready and not self.missing():
            self.ready = True
            print(protocol.ready_line(self.name), flush=True)
        return self.ready


def help_requested(argv: Sequence[str]) -> bool:
    """``-h`` or ``--help`` among a node's own arguments (those before ``--ros-args``)."""
    own = list(argv[1:])
    if "--ros-args" in own:
        own = own[: own.index("--ros-args")]
    return "-h" in own or "--help" in own


def node_help(name: str, doc: str, params: Sequence[tuple[str, str, str]] | None = None) -> str:
    """A node's ``--help``: usage, the first paragraph of its module docstring, its parameters.

    ``params``: ``(name, type and default, description)`` rows; default: the schema's declaration
    of node ``name`` (:func:`auv_sync_ros.ros.params.node_specs`, the paper's scenario).
    """
    if params is None:
        from auv_sync_ros.core import Scenario
        from auv_sync_ros.ros import params as P

        specs = P.node_specs(Scenario(), name) if name in P.NODES else []
        params = [(s.name, f"{s.param.type_text()}, default {s.default!r}",
                   s.descriptor().description + (f"; {c}" if (c := s.param.constraint()) else ""))
                  for s in specs]  # fmt: skip
    summary = doc.strip().split("\n\n", 1)[0].replace("\n", " ").replace("``", "")
    lines = [f"usage: ros2 run auv_sync_ros {name} [--ros-args -p NAME:=VALUE ... --params-file FILE]",
             f"       auv-sync node {name} [--ros-args ...]", "", summary, "",
             "parameters (-p NAME:=VALUE; the paper's scenario's defaults; docs/parameters.md):"]  # fmt: skip
    lines += [f"  {n} ({t}): {d}" for n, t, d in params] or ["  (none)"]
    return "\n".join(lines)


def run_node(name: str, factory: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node with ``factory()``, spin until stopped, print stats; return the exit code.

    ``factory`` returns an object with ``node`` (rclpy Node) and ``stats`` (:class:`Stats`)
    attributes, and optionally ``finished`` (an exit code once the node is done by itself, else
    None) and ``close()``. SIGINT and SIGTERM only set a flag (our own handlers, not rclpy's): an
    exception raised inside a callback would be logged by the executor as FATAL with a traceback.
    """
    args = list(sys.argv if argv is None else argv)
    if help_requested(args):
        print(node_help(name, sys.modules[factory.__module__].__doc__ or ""), flush=True)
        return 0
    stop: list[int] = []

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.append(signum)

    # Before rclpy.init: an abort that arrives while the node is still starting stops it cleanly.
    signal.signal(protocol.ABORT_SIGNAL, on_signal)

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:
        # rcl refuses bad --ros-args (e.g. a params file that is not valid YAML) inside init.
        reason = str(exc).splitlines()[0].split(", at /")[0]
        print(f"{name}: error: {reason}", file=sys.stderr, flush=True)
        return EXIT_USAGE
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    obj = None
    code = 0
    try:
        obj = factory()
        warn_unused_overrides(obj.node)
        executor = make_executor()
        executor.add_node(obj.node)
        readiness = Readiness(obj.node)
        try:
            while not stop and getattr(obj, "finished", None) is None and rclpy.ok():
                # Until ready, look at the matches often: the mission waits for this line.
                ready = readiness.poll()
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S if ready else READY_POLL_S)
        finally:
            executor.shutdown(timeout_sec=0.5)
        finished = getattr(obj, "finished", None)
        code = int(finished) if finished is not None and not stop else 0
    except AuvSyncError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
        code = EXIT_USAGE
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    finally:
        if obj is not None:
            close = getattr(obj, "close", None)
            if close is not None:
                close()
            aborted = protocol.ABORT_SIGNAL in stop
            flush_publishers(obj.node, ABORT_FLUSH_BUDGET_S if aborted else FLUSH_BUDGET_S)
            print(obj.stats.line(), flush=True)
            # Only the teardown is left. It hung twice under load past the launcher's SIGKILL (20 s
            # after the stats line; cause unknown): then the stacks of every thread go to the log.
            dump = ABORT_TEARDOWN_DUMP_S if aborted else TEARDOWN_DUMP_S
            faulthandler.dump_traceback_later(dump, exit=False)
            obj.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def warn_unused_overrides(node: Node) -> list[str]:
    """WARN once per ``qos_overrides`` parameter no endpoint of ``node`` declared (rclpy ignores them)."""
    from auv_sync_ros.ros.qos import unused_overrides

    unused = unused_overrides(node)
    if unused:
        have = sorted({p.topic_name for p in node.publishers} | {s.topic_name for s in node.subscriptions})
        for key in unused:
            node.get_logger().warning(
                f"{key}: ignored, no such overridable endpoint on {node.get_fully_qualified_name()} "
                f"(its topics: {', '.join(have)}; policies: history, depth, reliability, durability)"
            )
    return unused


TEARDOWN_DUMP_S = 15.0
"""After the stats line, how long a node's teardown may take before its threads' stacks are written to
its log (s): below the launcher's 20-s wait before SIGKILL (launch.process.STOP_TIMEOUT_S)."""
ABORT_TEARDOWN_DUMP_S = 3.0
"""The same after an abort: below the launcher's 4-s wait then (launch.process.ABORT_EXIT_TIMEOUT_S)."""
FLUSH_BUDGET_S = 15.0
"""Longest a stopping node waits for its readers' acknowledgements (s); the launcher waits longer."""
ABORT_FLUSH_BUDGET_S = 0.25
"""The same after another node died: the dead node's readers never acknowledge, and the live
ones (the recorder) are not behind, as the loop stopped with the crash."""
FLUSH_POLL_S = 0.02
"""Each writer's wait per round of :func:`flush_publishers` (s)."""


def flush_publishers(node: Node, budget_s: float = FLUSH_BUDGET_S) -> bool:
    """Wait (at most ``budget_s`` in all) until every reliable reader acknowledged every sample.

    Destroying a writer discards what a slow reader has not acknowledged yet: the recorder can be
    seconds behind the loop at the end of a lockstep mission on a loaded machine
    (docs/performance.md). The writers are polled in rounds, so one that waits for a reader that
    will never answer (a dead node's, until its participant's lease expires) does not use up the
    budget of the others. Returns True once everything is acked (at once in a normal stop).
    """
    deadline = time.monotonic() + budget_s
    # Nobody reliable reads /rosout and /parameter_events here; waiting would only cost the budget.
    pending = [p for p in node.publishers if p.topic_name not in ("/rosout", "/parameter_events")]
    while pending:
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        wait_ns = int(min(left, FLUSH_POLL_S) * 1e9)
        still = []
        for pub in pending:
            try:
                acked = pub.wait_for_all_acked(Duration(nanoseconds=wait_ns))
            except Exception:  # the writer is gone (context shutting down): nothing left to wait for
                acked = True
            if not acked:
                still.append(pub)
        pending = still
    return True


READY_POLL_S = 0.025
"""Executor timeout while a node waits for its endpoints to match (s). The launcher reads the
readiness lines every 50 ms (``launch.graph.POLL_S``); each look costs ~0.5 ms of CPU, and the
first nodes look for a second or more while the others start: at 10 ms that was ~0.2 CPU-s of a
6-node lockstep graph, at 25 ms it is 0.1 less (issue 24)."""
SPIN_TIMEOUT_S = 0.1
"""Longest a node waits in the executor before it looks at its stop flags (s)."""


def make_executor() -> Executor:
    """The executor every node spins (``AUV_SYNC_EXECUTOR=single`` selects the classic one).

    ``EventsExecutor``, driven through ``spin_once`` in a loop: far cheaper per message than
    ``SingleThreadedExecutor``, which rebuilds its wait set in Python on every spin
    (docs/performance.md, "Executor"); its ``spin()`` never dispatches anything in the PyPI
    Jazzy build (rclpy 7.1.6).
    """
    if os.environ.get("AUV_SYNC_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()
