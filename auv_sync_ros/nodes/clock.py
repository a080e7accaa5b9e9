"""``clock`` node: the graph's simulated time on ``/clock``.

Modes (parameter ``mode``):

``lockstep``
    Deterministic and as fast as the graph goes. The loop itself is slave state -> controller ->
    command -> slave: the slave steps on the command, not on the clock, and the master (fixed
    input) publishes ahead within the plants' window. The clock follows the loop: it publishes
    t_0 when unpaused, then t_k once the monitor's ``/sync/progress`` has reached t_k, i.e. the
    monitor's outputs for t_k are out and the controller's status stamped t_k (published right
    after its command) is in (ARCHITECTURE.md, lockstep protocol). ROS time thus never runs ahead
    of what the monitor has checked, and the mission ends (exit 0 at t_N = duration) only once
    the monitor has everything. While nothing has answered t_0 it is sent again every
    :data:`RESEND_T0_S` (a reader whose match completed after the unpause would never get it).
    The monitor sends its progress at most every 2 ms of wall time:
    following the status and ``/sync/e1`` sample by sample cost the loop two message hops per
    step. The clock publishes every ``lockstep_publish_every``-th sample (and the last): every
    node reads ``/clock``, so each message costs a wake-up in every process, and the time does
    not drive the loop. The plants hold a state back while it would be more than
    ``lockstep_window`` samples ahead of ``/clock`` (which must exceed
    ``lockstep_publish_every``), so the clock bounds the loop without being on its critical
    path. Nothing can be dropped or reordered, so the run equals the offline simulation. A
    lockstep graph needs its monitor.
``realtime``
    t = k dt is published when the wall clock reaches ``start + t / rtf`` (a sleeping thread, not a
    ROS timer: the clock is the time source, so it runs on the monotonic wall clock).

``paused`` holds the time (the launcher starts the clock paused and unpauses it once every node is
connected); in realtime a pause shifts the wall-clock origin, so no time is skipped.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence

from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import ParameterError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import seconds_to_ns
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "clock"

RESEND_T0_S = 2.0
"""Lockstep: t_0 is sent again after this long (wall time) while no progress has come back. The
launcher unpauses the clock once every node has matched its peers, but the clock's count of
``/clock`` readers is a lower bound (rclpy's own time-source subscriptions add to it), so it may
be unpaused before its writer has matched a plant's reader; a volatile sample written then never
reaches that reader, and the loop, whose first step waits for t_0, stalls (seen once: a fresh
clone's relative-fix graph, both plants at 0 ``/clock`` messages after 30 s). A later sample is
delivered once the match completes; t_0 again changes nothing for a node that had it."""
class ClockNode:
    """The clock's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self, context: Context | None = None) -> None:
        # The time source must not follow /clock itself.
        self.node = Node(
            NODE_NAME, context=context,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, False)],
        )
        self.stats = Stats(NODE_NAME)
        self.specs = {s.name: s for s in P.clock_specs(Scenario())}
        v = P.declare(self.node, self.specs.values())
        self.mode: str = v["mode"]
        self.dt_ns = seconds_to_ns(v["dt"])
        self.rtf: float = v["rtf"]
        self.last_k = round(v["duration"] / v["dt"]) if v["duration"] > 0 else None
        self.stall_timeout: float = v["stall_timeout"]
        self.exit_at_end: bool = v["exit_at_end"]
        self.every: int = v["lockstep_publish_every"]
        self.paused: bool = v["paused"]
        self.node.add_on_set_parameters_callback(self._on_set)
        self.pub = qos.create_publisher(self.node, Clock, T.CLOCK)
        self.k = -1  # index of the last published time
        self.done = False
        self.finished: int | None = None  # exit code once the mission is over
        self._lock = threading.Lock()
        self._last_progress = time.monotonic()
        self._t0_sent = 0.0  # wall time t_0 was last sent (lockstep)
        if self.mode == "lockstep":
            # The latest t_k the monitor reports done: its outputs for t_k out and the
            # controller's status stamped t_k in (raw: interface.cdr reads the stamp).
            self.progress_ns = -1
            qos.create_subscription(self.node, Clock, T.SYNC_PROGRESS, self._on_progress)
            # A wall timer only for the stall check (cheap, 20 Hz).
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
                try:
                    self._set_paused(self.specs["paused"].check(p.value))
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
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
        if k == 0:
            self._t0_sent = time.monotonic()

    # -- lockstep ------------------------------------------------------------------------------

    def _on_progress(self, data: bytes) -> None:
        self.stats.received[T.SYNC_PROGRESS] += 1
        self.progress_ns = max(self.progress_ns, cdr.stamp_ns(data))
        self._try_advance()

    def _try_advance(self) -> None:
        if self.paused or self.done or self.k < 0:
            return
        while (self.last_k is None or self.k < self.last_k) and self.progress_ns >= (self.k + 1) * self.dt_ns:
            self._publish(self.k + 1)
        if self.last_k is not None and self.k >= self.last_k and self.progress_ns >= self.last_k * self.dt_ns:
            self.done = True
            now = time.monotonic()
            self.stats.extra.update(steps=self.k, ended_monotonic_s=now)
            if self.exit_at_end:
                self.finished = 0

    def _on_lockstep_timer(self) -> None:
        now = time.monotonic()
        if self.k == 0 and self.progress_ns < 0 and not self.paused and now - self._t0_sent > RESEND_T0_S:
            self.pub.publish(cdr.encode_clock(0))
            self.stats.published[T.CLOCK] += 1
            self.stats.extra["t0_resent"] = int(self.stats.extra.get("t0_resent", 0)) + 1
            self._t0_sent = now
        if (
            self.stall_timeout > 0
            and not self.done
            and not self.paused
            and time.monotonic() - self._last_progress > self.stall_timeout
        ):
            t = (self.k + 1) * self.dt_ns * 1e-9
            print(
                f"{NODE_NAME}: error: lockstep stalled at t = {self.k * self.dt_ns * 1e-9:.2f} s "
                f"waiting for {T.SYNC_PROGRESS} to reach t = {t:.2f} s: the monitor's outputs for it, "
                f"which need {T.ODOM_MASTER} and {T.ODOM_SLAVE} from the plants and "
                f"{T.CONTROLLER_STATUS} (right after {T.WRENCH_CMD}) from the controller",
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
