"""``clock`` node: the graph's simulated time on ``/clock``.

Modes (parameter ``mode``):

``lockstep``
    Deterministic and as fast as the graph goes. The loop itself is slave state -> controller ->
    command -> slave: the slave steps on the command, not on the clock, and the master (fixed
    input) publishes ahead within the plants' window. The clock follows the
    loop: it publishes t_0 when unpaused, then t_k once the controller's status stamped t_k is
    out, which the controller publishes after its command for the states stamped t_k
    (ARCHITECTURE.md, lockstep protocol). Following the status rather than the states and the
    command keeps the clock off the loop's topics, where every extra reader delays each step. It
    publishes every ``lockstep_publish_every``-th sample (and the last): every node reads
    ``/clock``, so each message costs a wake-up in every process, and the time does not drive the
    loop. The plants hold a state back while it would be more than ``lockstep_window`` samples
    ahead of ``/clock`` (which must exceed ``lockstep_publish_every``), so the clock bounds the
    loop without being on its critical path. Nothing can be dropped or reordered, so the run
    equals the offline simulation. At the end (t_N = duration) it waits (at most 30 s) until the
    monitor has published its outputs for every step (and at most ``MONITOR_LAG_MAX`` samples
    behind it during the run), then exits 0.
``realtime``
    t = k dt is published when the wall clock reaches ``start + t / rtf`` (a sleeping thread, not a
    ROS timer: the clock is the time source, so it runs on the monotonic wall clock).

``paused`` holds the time (the launcher starts the clock paused and unpauses it once every node is
connected); in realtime a pause shifts the wall-clock origin, so no time is skipped.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from auv_sync_ros.core import Scenario
from auv_sync_ros.ros import cdr
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import topics as T
from auv_sync_ros.ros.conversions import NS_PER_S, seconds_to_ns
from auv_sync_ros.ros.qos import qos_for
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "clock"
MONITOR_DRAIN_S = 30.0
"""Longest the lockstep clock waits at the end for the monitor's last outputs (wall s)."""
MONITOR_LAG_MAX = 4
"""Samples the lockstep clock may run ahead of the monitor's output.

The monitor judges its inputs stale when their stamps are older than ``state_timeout`` (5 samples)
of ROS time: a clock running ahead of the monitor would make its own backlog look like stale
input (and its 1-s diagnostics summarise samples it has not seen yet). Bounding the lag below the
timeout keeps ROS time consistent with every node's data; the loop still runs up to the plants'
``lockstep_window`` ahead of the clock, so the monitor paces the mission without being a hop of it.
"""


class ClockNode:
    """The clock's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        # The time source must not follow /clock itself.
        self.node = Node(
            NODE_NAME, parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, False)]
        )
        self.stats = Stats(NODE_NAME)
        v = P.declare(self.node, P.clock_specs(Scenario()))
        self.mode: str = v["mode"]
        self.dt_ns = seconds_to_ns(v["dt"])
        self.rtf: float = v["rtf"]
        self.last_k = round(v["duration"] / v["dt"]) if v["duration"] > 0 else None
        self.stall_timeout: float = v["stall_timeout"]
        self.exit_at_end: bool = v["exit_at_end"]
        self.every: int = v["lockstep_publish_every"]
        self.paused: bool = v["paused"]
        self.node.add_on_set_parameters_callback(self._on_set)
        self.pub = self.node.create_publisher(Clock, T.CLOCK, qos_for(T.CLOCK))
        self.k = -1  # index of the last published time
        self.done = False
        self.finished: int | None = None  # exit code once the mission is over
        self._lock = threading.Lock()
        self._last_progress = time.monotonic()
        if self.mode == "lockstep":
            self.status_ns = -1  # stamp of the latest controller status
            self.status_reader = cdr.Float64ArrayReader()
            # Raw: the clock needs only the status's t (ros.cdr reads it without deserializing; the
            # layout, the same in every status, is parsed once).
            sub = self.node.create_subscription
            sub(Float64MultiArray, T.CONTROLLER_STATUS, self._on_status,
                qos_for(T.CONTROLLER_STATUS), raw=True)  # fmt: skip
            # Counting the monitor's output lets the clock end only once the monitor has caught up.
            self.sync_count = 0
            # Whether a monitor is on the graph (polled by the 20 Hz timer: a graph query per step
            # would cost more than the step); without one the clock does not wait for it.
            self.monitor_up = False
            sub(Float64MultiArray, T.SYNC_E1, self._on_sync, qos_for(T.SYNC_E1), raw=True)
            self.drain_deadline: float | None = None
            # A wall timer only for the end/stall checks (cheap, 20 Hz).
            self.node.create_timer(0.05, self._on_lockstep_timer)
            if not self.paused:
                self._publish(0)
        else:
            self._thread = threading.Thread(target=self._realtime_loop, name="clock", daemon=True)
            self._wall0 = time.monotonic()
            self._stop = threading.Event()
            self._thread.start()
            self.node.create_timer(0.05, self._on_realtime_timer)

    # -- parameters ----------------------------------------------------------------------------

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == "paused":
                if not isinstance(p.value, bool):
                    return SetParametersResult(successful=False, reason="paused: must be true or false")
                self._set_paused(p.value)
        return SetParametersResult(successful=True)

    def _set_paused(self, paused: bool) -> None:
        with self._lock:
            if paused == self.paused:
                return
            if self.mode == "realtime" and not paused:
                # Resume where the time stopped: shift the wall origin by the pause.
                next_t = (self.k + 1) * self.dt_ns * 1e-9
                self._wall0 = time.monotonic() - next_t / self.rtf
            self.paused = paused
        if self.mode == "lockstep" and not paused:
            if self.k < 0:
                self._publish(0)
            else:
                self._try_advance()

    # -- publishing ----------------------------------------------------------------------------

    def _publish(self, k: int) -> None:
        if k == 0:
            self.stats.extra["started_monotonic_s"] = time.monotonic()
        self.k = k
        self._last_progress = time.monotonic()
        if self.mode == "lockstep" and k % self.every and k != self.last_k:
            return
        self.pub.publish(cdr.encode_clock(k * self.dt_ns))
        self.stats.published[T.CLOCK] += 1

    # -- lockstep ------------------------------------------------------------------------------

    def _on_status(self, data: bytes) -> None:
        self.stats.received[T.CONTROLLER_STATUS] += 1
        t = self.status_reader.first(data)
        if math.isfinite(t):
            self.status_ns = max(self.status_ns, round(t * NS_PER_S / self.dt_ns) * self.dt_ns)
        self._try_advance()

    def _on_sync(self, data: bytes) -> None:
        self.stats.received[T.SYNC_E1] += 1
        self.sync_count += 1
        if self.k + 1 - self.sync_count == MONITOR_LAG_MAX - 1:
            self._try_advance()  # the monitor was what the clock waited for

    def _try_advance(self) -> None:
        if self.paused or self.done or self.k < 0:
            return
        while (
            (self.last_k is None or self.k < self.last_k)
            and self.status_ns >= (self.k + 1) * self.dt_ns
            and (not self.monitor_up or self.k + 1 - self.sync_count < MONITOR_LAG_MAX)
        ):
            self._publish(self.k + 1)
        if self.last_k is not None and self.k >= self.last_k and self.status_ns >= self.last_k * self.dt_ns:
            self.done = True
            self.stats.extra["loop_done_monotonic_s"] = time.monotonic()
            self.drain_deadline = time.monotonic() + MONITOR_DRAIN_S
            self._check_end()

    def _check_end(self) -> None:
        assert self.drain_deadline is not None
        self.monitor_up = self.node.count_publishers(T.SYNC_E1) > 0
        if not self.monitor_up or self.sync_count >= self.k + 1 or time.monotonic() > self.drain_deadline:
            self.stats.extra["steps"] = self.k
            self.stats.extra["ended_monotonic_s"] = time.monotonic()
            self.stats.extra["monitor_outputs"] = self.sync_count
            if self.exit_at_end:
                self.finished = 0

    def _on_lockstep_timer(self) -> None:
        if self.done:
            self._check_end()
            return
        up = self.node.count_publishers(T.SYNC_E1) > 0
        if up != self.monitor_up:
            self.monitor_up = up
            self._try_advance()
        if (
            self.stall_timeout > 0
            and not self.paused
            and time.monotonic() - self._last_progress > self.stall_timeout
        ):
            at_end = self.last_k is not None and self.k >= self.last_k
            t = (self.k if at_end else self.k + 1) * self.dt_ns * 1e-9
            if self.status_ns >= round(t * NS_PER_S):
                what = f"the monitor, {self.k + 1 - self.sync_count} samples behind on {T.SYNC_E1}"
            else:
                what = (
                    f"{T.CONTROLLER_STATUS} for t = {t:.2f} s, i.e. {T.WRENCH_CMD} from the "
                    f"controller, or {T.ODOM_MASTER} / {T.ODOM_SLAVE} for it from the plants"
                )
            print(
                f"{NODE_NAME}: error: lockstep stalled at t = {self.k * self.dt_ns * 1e-9:.2f} s "
                f"waiting for {what}",
                file=sys.stderr,
                flush=True,
            )
            self.finished = 1

    # -- realtime ------------------------------------------------------------------------------

    def _realtime_loop(self) -> None:
        k = 0
        while not self._stop.is_set():
            with self._lock:
                paused = self.paused
                due = self._wall0 + k * self.dt_ns * 1e-9 / self.rtf
            if paused:
                time.sleep(0.01)
                continue
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            with self._lock:
                if self.paused:
                    continue
                self._publish(k)
            if self.last_k is not None and k >= self.last_k:
                self.done = True
                return
            k += 1

    def _on_realtime_timer(self) -> None:
        if self.done and self.exit_at_end:
            self.stats.extra["steps"] = self.k
            self.finished = 0

    def close(self) -> None:
        """Stop the realtime thread before the node goes away."""
        if self.mode == "realtime":
            self._stop.set()
            self._thread.join(timeout=1.0)


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``clock`` (``ros2 run auv_sync_ros clock``)."""
    return run_node(NODE_NAME, ClockNode, argv)


if __name__ == "__main__":
    sys.exit(main())
