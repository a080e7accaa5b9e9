"""What every node's ``main()`` shares: init, parameter errors, spin, stats line, clean exit.

* Bad parameters: one line ``<node>: error: <param>: <constraint>`` on stderr, exit code 2.
* Ctrl-C (``KeyboardInterrupt``) or an external shutdown: exit 0, as in ros2/examples.
* At shutdown every node prints ``auv_sync_ros.stats {json}`` (ARCHITECTURE.md) to stdout.

Executor: ``rclpy.experimental.EventsExecutor`` driven by ``spin_once`` (see :func:`make_executor`).
"""

from __future__ import annotations

import contextlib
import json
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
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from auv_sync_ros.errors import EXIT_USAGE, AuvSyncError

STATS_PREFIX = "auv_sync_ros.stats "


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
        return STATS_PREFIX + json.dumps(body, sort_keys=True)


def default_sim_time(node: Node) -> None:
    """Use ROS time from ``/clock`` unless ``use_sim_time`` was given explicitly.

    rclpy declares ``use_sim_time`` with default false; our nodes' contract is the opposite, so
    a node started alone (``ros2 run auv_sync_ros plant``) follows ``/clock``.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    if "use_sim_time" not in overrides:
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])


def run_node(name: str, factory: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node with ``factory()``, spin until stopped, print stats; return the exit code.

    ``factory`` returns an object with ``node`` (rclpy Node) and ``stats`` (:class:`Stats`)
    attributes, and optionally ``finished`` (an exit code once the node is done by itself, else
    None) and ``close()``. SIGINT and SIGTERM only set a flag (our own handlers, not rclpy's): an
    exception raised inside a callback would be logged by the executor as FATAL with a traceback.
    """
    args = list(sys.argv if argv is None else argv)
    stop: list[int] = []

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.append(signum)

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
        executor = make_executor()
        executor.add_node(obj.node)
        try:
            while not stop and getattr(obj, "finished", None) is None and rclpy.ok():
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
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
            flush_publishers(obj.node)
            print(obj.stats.line(), flush=True)
            obj.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


FLUSH_BUDGET_S = 15.0
"""Longest a stopping node waits for its readers' acknowledgements (s); the launcher waits longer."""


def flush_publishers(node: Node, budget_s: float = FLUSH_BUDGET_S) -> None:
    """Wait (at most ``budget_s`` in all) until every reliable reader acknowledged every sample.

    Destroying a writer discards what a slow reader has not acknowledged yet. The recorder can be
    seconds behind the loop at the end of a lockstep mission on a loaded machine (its KEEP_ALL
    reader stops acknowledging while its history is full): with a 3 s budget the monitor lost 743
    of 20001 ``/sync/*`` samples from the bag at load 4-7. Returns as soon as everything is acked,
    so a normal stop is not slowed down.
    """
    deadline = time.monotonic() + budget_s
    for pub in list(node.publishers):
        if pub.topic_name in ("/rosout", "/parameter_events"):
            continue  # nobody reliable reads them here; waiting would only cost the budget
        left = deadline - time.monotonic()
        if left <= 0:
            return
        with contextlib.suppress(Exception):
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))


SPIN_TIMEOUT_S = 0.1
"""Longest a node waits in the executor before it looks at its stop flags (s)."""


def make_executor() -> Executor:
    """The executor every node spins (``AUV_SYNC_EXECUTOR=single`` selects the classic one).

    ``EventsExecutor`` is used through ``spin_once`` in a loop: measured on this machine, a
    publish/subscribe round trip costs 28 us with it against 350 us with ``SingleThreadedExecutor``
    (which rebuilds its wait set in Python on every spin), but its ``spin()`` never dispatches
    anything in the PyPI Jazzy build (rclpy 7.1.6).
    """
    if os.environ.get("AUV_SYNC_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()
