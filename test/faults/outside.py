"""An outside ROS 2 node and standalone node processes, for the interoperability tests.

:class:`Outside` is what a user's own stack looks like to our nodes: an ordinary rclpy node (its
own :class:`rclpy.context.Context`, spun on a thread) whose publishers and subscriptions use the
standard profiles (:data:`PROFILES`: rclpy's default, ``qos_profile_sensor_data``, the clock QoS of
``ros2 bag play --clock``), never ours. :func:`start_node` runs one of our
nodes alone (``auv-sync node``, no launcher) in the harness's loopback-only environment.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from auv_sync_ros.ros import dds, protocol
from test.faults.injector import prepare_process_env


def profiles() -> dict[str, Any]:
    """The outside profiles by name (rclpy imported lazily, after :func:`prepare_process_env`)."""
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
        qos_profile_sensor_data,
    )

    return {
        # rclpy's default (create_publisher(..., 10)): reliable, volatile, keep last 10.
        "default": QoSProfile(depth=10),
        # qos_profile_sensor_data: best effort, volatile, keep last 5.
        "sensor_data": qos_profile_sensor_data,
        # rclcpp::ClockQoS, what `ros2 bag play --clock` and simulators publish /clock with.
        "clock": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE),
        # A latched topic's profile (our nodes' old one): reliable, transient-local.
        "transient_local": QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    }  # fmt: skip


class Outside:
    """An outside rclpy node on ``domain_id`` (use as a context manager)."""

    def __init__(self, domain_id: int, name: str = "outside") -> None:
        prepare_process_env()
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.received: dict[str, list[tuple[float, Any]]] = {}
        self.lock = threading.Lock()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=name, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.02)
            except Exception:  # the context went down under us
                return

    def publisher(self, msg_type: Any, topic: str, profile: str) -> Any:
        """A publisher of ``topic`` (fully resolved name) with the outside profile ``profile``."""
        return self.node.create_publisher(msg_type, topic, profiles()[profile])

    def subscription(self, msg_type: Any, topic: str, profile: str, key: str | None = None) -> Any:
        """A subscription storing ``(monotonic s, message)`` under ``key`` (default: the topic)."""
        store = self.received.setdefault(key or topic, [])

        def cb(msg: Any) -> None:
            with self.lock:
                store.append((time.monotonic(), msg))

        return self.node.create_subscription(msg_type, topic, cb, profiles()[profile])

    def got(self, key: str) -> list[tuple[float, Any]]:
        """A copy of what arrived under ``key``."""
        with self.lock:
            return list(self.received.get(key, []))

    def close(self) -> None:
        if self.context.ok():
            self._rclpy.shutdown(context=self.context)
        self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        except Exception:  # already gone with its context
            pass

    def __enter__(self) -> Outside:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def wait_matched(endpoint: Any, want: int = 1, timeout: float = 15.0) -> int:
    """Wait until a publisher (subscription) has ``want`` matched peers; return the count."""
    count = endpoint.get_subscription_count if hasattr(endpoint, "get_subscription_count") else (
        endpoint.get_publisher_count)  # fmt: skip
    deadline = time.monotonic() + timeout
    while count() < want and time.monotonic() < deadline:
        time.sleep(0.02)
    return int(count())


class NodeRun:
    """One standalone node process (:func:`start_node`)."""

    def __init__(self, proc: subprocess.Popen[bytes], log: Path) -> None:
        self.proc = proc
        self.log = log

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, timeout: float = 20.0) -> int:
        """SIGINT, wait; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(5.0)

    def stats(self) -> dict[str, Any]:
        return protocol.last_stats(self.output()) or {}


def start_node(executable: str, domain_id: int, log: Path, *ros_args: str) -> NodeRun:
    """Start the node ``executable`` (``controller``, ``plant``) alone, by ``auv-sync node``.

    Loopback-only DDS on ``domain_id`` (the harness's environment); no launcher, so no readiness
    protocol and ``use_sim_time`` at its ROS default.
    """
    exe = str(Path(sys.executable).parent / "auv-sync")
    env = dds.graph_env(domain_id)
    env.pop(protocol.GRAPH_NODES_VAR, None)
    out = open(log, "wb")
    try:
        proc = subprocess.Popen([exe, "node", executable, "--ros-args", *ros_args], stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)  # fmt: skip
    finally:
        out.close()
    return NodeRun(proc, log)
