"""What every node's ``main()`` shares: init, parameter errors, spin, stats line, clean exit.

* Bad parameters: one line ``<node>: error: <param>: <constraint>`` on stderr, exit code 2.
* Ctrl-C (``KeyboardInterrupt``) or an external shutdown: exit 0, as in ros2/examples.
* At shutdown every node prints ``auv_sync_ros.stats {json}`` (ARCHITECTURE.md) to stdout.

Executor: ``SingleThreadedExecutor``. ``rclpy.experimental.EventsExecutor`` of the PyPI Jazzy wheels
(rclpy 7.1.6) never dispatches timers or subscriptions here (measured: a 10 ms timer and a
self-subscription both hang with the process at 100 % CPU), so it is not used.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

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


class Finished(Exception):
    """Raised inside a callback by a node that is done (the clock at the end of the mission)."""

    def __init__(self, code: int = 0) -> None:
        super().__init__(code)
        self.code = code


def run_node(name: str, factory: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node with ``factory()``, spin until shutdown, print stats; return the exit code.

    ``factory`` returns an object with ``node`` (rclpy Node) and ``stats`` (:class:`Stats`)
    attributes, and optionally ``close()``.
    """
    args = list(sys.argv if argv is None else argv)
    rclpy.init(args=args)
    obj = None
    code = 0
    try:
        obj = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(obj.node)
        try:
            executor.spin()
        finally:
            executor.shutdown(timeout_sec=0.5)
    except Finished as fin:
        code = fin.code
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
            print(obj.stats.line(), flush=True)
            obj.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
