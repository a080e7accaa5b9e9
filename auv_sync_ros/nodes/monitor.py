"""``monitor`` node: an independent check of the synchronization, and the graph's diagnostics.

From the two odometries alone (not from the controller) it computes, for every pair of states with
equal stamps t_k,

* ``E1 = eta_S - eta_M`` (m, rad; yaw unwrapped per topic) on ``/sync/e1``,
* ``E2 = eta_dot_S - eta_dot_M`` (earth-frame rates, ``eta_dot = R(eta) nu``) on ``/sync/e2``,
* ``s = K E1 + E2`` on ``/sync/s`` and the bound ``rho(t_k)`` on ``/sync/rho``,

each a ``std_msgs/Float64MultiArray`` of the 5 DOF (x, y, z, theta, psi), published in step order.
On ``/sync/progress`` (``rosgraph_msgs/Clock``) it reports the latest t_k whose outputs are out and
whose controller status is in, at most every 2 ms of wall time and within 5 ms of the last: the
lockstep clock follows it.
It compares its ``s`` with the one in the controller's status (same stamp) and publishes a
``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` every ``diagnostics_period`` of ROS time:

* ``envelope``: max |s_i| / rho_i; OK below ``envelope_warn``, WARN up to 1, ERROR at or beyond 1 —
  unless the bound is infeasible by the rule of :class:`~auv_sync_ros.core.performance.EnvelopeCheck`
  (violated in more than ``infeasible_share`` of the last ``infeasible_window`` s after rho
  converged): then WARN ``envelope infeasible: ...`` with the bound that would hold;
* ``saturation``: WARN if a command hit ``wrench_limit`` in the last period;
* ``inputs``: ERROR if an input (either odometry, the status) is older than ``state_timeout`` or
  never arrived; WARN if the controller's s disagrees with ours (> 1e-6);
* ``sync``: OK, with t, |E1| and the agreement as values (the launcher's progress line reads them);
* ``actuation`` (with a thruster layout, once the allocator's ``/auv_s/thrusters/envelope`` came):
  the attainable envelope per axis with the thrusters left and the failed ones; WARN naming the
  axes where the controller's ``wrench_limit`` exceeds it (the controller may then ask for wrenches
  the remaining thrusters cannot give). The envelope is computed once, by the allocator
  (``core.actuation.allocation.axis_capacity``), the node that knows the runtime failures.

The command is read from the controller's status, which carries every command the control law
produced (field ``wrench``) and is published right after it: the monitor thus stays off
``/auv_s/wrench_cmd``, one of the lockstep loop's topics, where each extra reader delays every
step. (The controller's fail-safe zero wrenches carry no status; the controller reports those
itself, as ERROR on ``/diagnostics``.)

With a standoff (``core/standoff.py``: the scenario's ``offset`` and ``standoff.*``, and the goals on
``auv_s/sync/offset``, applied from their stamps as the controller applies them) E1 and E2 are
relative to AUV-M's pose plus the shaped offset, as the controller's. With a docking pose
(``standoff.dock_time`` > 0) it checks the docking criterion (``docking.*``): a ``docking`` status
on ``/diagnostics`` and ``/sync/docking`` (docked 0/1, docking time or -1, distance and heading
error to the docking pose) every diagnostics period and at the sample AUV-S docks.

Its shutdown stats line includes receive-time statistics (wall clock, monotonic): the command
period and the state-to-command latency (the status stamped t_k minus the later of the two states
stamped t_k), as fixed-size histograms (:mod:`auv_sync_ros.ros.histogram`): the node's memory does
not grow with the mission.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from auv_sync_ros.core import Scenario, body_to_earth
from auv_sync_ros.core.actuation.allocation import envelope_shortfall
from auv_sync_ros.core.actuation.thrusters import DOF_ROWS
from auv_sync_ros.core.performance import EnvelopeCheck, rho
from auv_sync_ros.core.standoff import DockingCheck, Standoff, offset_problem, standoff_errors
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    DOF_LAYOUT,
    NS_PER_S,
    OdometryInput,
    YawUnwrapper,
    envelope_of,
    offset_of_pose,
    pose_twist_to_state,
)
from auv_sync_ros.ros.histogram import DurationHistogram
from auv_sync_ros.ros.pairing import StampPairer
from auv_sync_ros.ros.qos import HISTORY_DEPTH
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "monitor"
AGREEMENT_TOL = 1e-6
INPUTS = (T.ODOM_MASTER, T.ODOM_SLAVE, T.CONTROLLER_STATUS)


PAIRING_WINDOW = HISTORY_DEPTH
"""Unpaired states kept per stream. As deep as the topics' history: a lagging monitor gets one
stream's backlog in a burst before the other's (one executor wait set per callback), and a
shallower window dropped steps under load."""
RECENT = 256
"""Stamps kept for matching a status or a command with its states (samples)."""
PROGRESS_SPACING_NS = 2_000_000
"""Least wall time between two ``/sync/progress`` messages (ns): the lockstep clock follows them,
and one per sample would cost the graph two message hops per step."""
PROGRESS_FLUSH_S = 0.005
"""Period of the wall timer that publishes progress the spacing held back (s): the last samples
of a run, or of a burst, reach the clock within this."""


class MonitorNode:
    """The monitor's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        self.node = Node(NODE_NAME)
        self.stats = Stats(NODE_NAME)
        v = P.declare(self.node, P.monitor_specs(Scenario()))
        gains = P.osm_adp(v)  # the rules between gains (rho_inf < rho0) are OsmAdpParams'
        self.K, self.rho0, self.rho_inf, self.mu = gains.K, gains.rho0, gains.rho_inf, gains.mu
        self.limit = tuple(v["wrench_limit"])
        self.warn = float(v["envelope_warn"])
        self.feasibility = EnvelopeCheck(self.rho0, self.rho_inf, self.mu, float(v["infeasible_window"]),
                                         float(v["infeasible_share"]))  # fmt: skip
        self.timeout_ns = round(v["state_timeout"] * NS_PER_S)
        self.inputs = {T.ODOM_MASTER: OdometryInput.of(v, "master"),
                       T.ODOM_SLAVE: OdometryInput.of(v, "slave")}  # fmt: skip
        offset, sp = P.standoff(v)
        self.standoff = Standoff(offset, sp, float(v["dt"]))
        docks = sp.dock_time > 0.0 and any(sp.dock_offset)
        self.docking = DockingCheck(sp.dock_offset, P.docking(v)) if docks else None

        self.unwrap = {T.ODOM_MASTER: YawUnwrapper(), T.ODOM_SLAVE: YawUnwrapper()}
        self.pairer = StampPairer(PAIRING_WINDOW)
        self.last_ns = dict.fromkeys(INPUTS, -1)
        self.last_pair_ns = -1
        self.t0_ns: int | None = None
        self.progress_ns = -1  # latest t_k published on /sync/progress
        self._progress_at = 0  # monotonic ns of that message
        self.s_by_ns: dict[int, tuple[float, ...]] = {}
        self.ratio_max = 0.0  # max |s|/rho over the current diagnostics period
        self.ratio_now = 0.0
        self.e1_norm = math.nan
        self.saturated_in_period = 0
        self.disagreement = 0.0
        self.ref_ns: int | None = None
        # Receive times (monotonic ns) for the timing statistics.
        # Per stamp: receive time of the later state, and of the command (whichever comes first).
        self.state_rx: dict[int, int] = {}
        self.cmd_rx: dict[int, int] = {}
        self.cmd_rx_last: int | None = None
        self.periods = DurationHistogram()
        self.latencies = DurationHistogram()

        # Hot path in raw CDR (interface.cdr), as in the controller.
        self.sync_enc = cdr.Float64ArrayEncoder(DOF_LAYOUT)
        self.status_reader = cdr.Float64ArrayReader()
        self._status_dims: list[tuple[str, int, int]] | None = None
        self._status_index: dict[str, tuple[int, int]] = {}
        self.pubs = {
            topic: qos.create_publisher(self.node, Float64MultiArray, topic)
            for topic in (T.SYNC_E1, T.SYNC_E2, T.SYNC_S, T.SYNC_RHO)
        }
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        self.progress_pub = qos.create_publisher(self.node, Clock, T.SYNC_PROGRESS)
        self.node.create_timer(PROGRESS_FLUSH_S, lambda: self._progress(force=True),
                               clock=RosClock(clock_type=ClockType.STEADY_TIME))  # fmt: skip
        qos.create_subscription(self.node, Odometry, T.ODOM_MASTER, self._on_master)
        qos.create_subscription(self.node, Odometry, T.ODOM_SLAVE, self._on_slave)
        qos.create_subscription(self.node, Float64MultiArray, T.CONTROLLER_STATUS, self._on_status)
        qos.create_subscription(self.node, PoseStamped, T.SYNC_OFFSET, self._on_offset, raw=False)
        self.docking_pub = qos.create_publisher(self.node, Float64MultiArray, T.SYNC_DOCKING)
        self.envelope: tuple[float, tuple[float, ...], dict[str, float]] | None = None
        self.envelope_reader = cdr.Float64ArrayReader()
        qos.create_subscription(self.node, Float64MultiArray, T.THRUSTERS_ENVELOPE, self._on_envelope)
        self.node.create_timer(v["diagnostics_period"], self._diagnose, clock=self.node.get_clock())

    # -- states --------------------------------------------------------------------------------

    def _on_master(self, data: bytes) -> None:
        self._on_state(T.ODOM_MASTER, data)

    def _on_slave(self, data: bytes) -> None:
        self._on_state(T.ODOM_SLAVE, data)

    def _on_state(self, topic: str, data: bytes) -> None:
        rx = time.monotonic_ns()
        self.stats.received[topic] += 1
        ns, pose, twist, problem = self.inputs[topic].read(data)
        if problem is not None:
            self.stats.refuse(self.node, topic, ns, problem)
            return
        self.last_ns[topic] = max(self.last_ns[topic], ns)
        if ns <= self.last_pair_ns:
            return
        pair = self.pairer.add(topic, ns, pose_twist_to_state(pose, twist, self.unwrap[topic]))
        if pair is None:
            return
        cmd = self.cmd_rx.pop(ns, None)
        if cmd is not None:
            # The command overtook our copy of the state: the reorder is ours, count it as 0.
            self.latencies.add(max(0, cmd - rx))
        else:
            self.state_rx[ns] = rx
        self._pair(ns, *pair)

    def _pair(self, ns: int, xm: tuple[float, ...], xs: tuple[float, ...]) -> None:
        self.last_pair_ns = ns
        if self.t0_ns is None:
            self.t0_ns = ns  # mission time 0, as the controller's (0 in the launcher's graphs)
        t = (ns - self.t0_ns) / NS_PER_S
        em = body_to_earth(xm)
        es = body_to_earth(xs)
        e1 = [es[i] - em[i] for i in range(5)]
        e2 = [es[5 + i] - em[5 + i] for i in range(5)]
        self.standoff.apply_due(ns, t)
        ref = self.standoff.reference(t, xm, xs)
        if ref is not None:
            z = (0.0,) * 5
            se1, se2, _, _ = standoff_errors((tuple(e1), tuple(e2), z, z), xm, 0.0, ref)  # type: ignore[arg-type]
            e1, e2 = list(se1), list(se2)
        if self.docking is not None and self.docking.step(t, xm, xs):
            self.node.get_logger().info(f"docked at t = {t:.2f} s")
            self._publish_docking()
        s = [self.K[i] * e1[i] + e2[i] for i in range(5)]
        r = [rho(t, self.rho0[i], self.rho_inf[i], self.mu[i]) for i in range(5)]
        ratio = max(abs(s[i]) / r[i] for i in range(5))
        self.ratio_now = ratio
        self.ratio_max = max(self.ratio_max, ratio)
        self.feasibility.add(t, ratio)
        self.e1_norm = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
        self.s_by_ns[ns] = tuple(s)
        if len(self.s_by_ns) > RECENT:
            del self.s_by_ns[next(iter(self.s_by_ns))]  # pairs come in stamp order: the oldest
        enc = self.sync_enc.encode
        for topic, values in ((T.SYNC_E1, e1), (T.SYNC_E2, e2), (T.SYNC_S, s), (T.SYNC_RHO, r)):
            self.pubs[topic].publish(enc(values))
            self.stats.published[topic] += 1
        self._progress()

    def _on_offset(self, msg: PoseStamped) -> None:
        """A standoff goal, applied from its stamp as the controller applies it."""
        self.stats.received[T.SYNC_OFFSET] += 1
        goal, at, problem = offset_of_pose(msg, T.FRAME_MASTER)
        problem = problem or offset_problem(goal, self.standoff.params.min_distance)
        if problem is not None:
            self.stats.rejected[T.SYNC_OFFSET] += 1
            self.node.get_logger().warning(f"refused {T.SYNC_OFFSET}: offset: {problem}")
            return
        self.standoff.add_goal(goal, at)

    def _publish_docking(self) -> None:
        d = self.docking
        assert d is not None
        values = [1.0 if d.docked else 0.0, d.docking_time if d.docking_time is not None else -1.0,
                  d.distance, d.heading]  # fmt: skip
        self.docking_pub.publish(self.sync_enc.encode(values))
        self.stats.published[T.SYNC_DOCKING] += 1

    def _on_envelope(self, raw: bytes) -> None:
        self.stats.received[T.THRUSTERS_ENVELOPE] += 1
        try:
            env = envelope_of(*self.envelope_reader.read(raw))
        except cdr.MALFORMED:
            env = None
        if env is None:
            self.stats.rejected[T.THRUSTERS_ENVELOPE] += 1
            why = "not an envelope message (labelled t, envelope, failed,<names>, thrust,<names>; finite)"
            log = self.node.get_logger()
            log.warning(f"refused {T.THRUSTERS_ENVELOPE}: {why}", throttle_duration_sec=1.0)
            return
        changed = self.envelope is None or env[1:] != self.envelope[1:]
        self.envelope = env
        if changed and envelope_shortfall(self.limit, env[1]):
            self.node.get_logger().warning(f"t = {env[0]:.3f} s: {self._actuation().message}")

    # -- controller outputs --------------------------------------------------------------------

    def _on_status(self, raw: bytes) -> None:
        rx = time.monotonic_ns()
        self.stats.received[T.CONTROLLER_STATUS] += 1
        dims, data = self.status_reader.read(raw)
        if dims is not self._status_dims:
            self._status_dims = dims
            self._status_index = {label: (offset, size) for label, size, offset in dims}
        i_t, n_t = self._status_index.get("t", (0, 0))
        i_s, n_s = self._status_index.get("s", (0, 0))
        i_w, n_w = self._status_index.get("wrench", (0, 0))
        if n_t != 1 or n_s != 5 or n_w != 5 or len(data) < max(i_t + 1, i_s + 5, i_w + 5):
            return
        ns = round(float(data[i_t]) * NS_PER_S)
        self.last_ns[T.CONTROLLER_STATUS] = max(self.last_ns[T.CONTROLLER_STATUS], ns)
        self._command_timing(ns, rx)
        if any(abs(data[i_w + i]) >= self.limit[i] * (1.0 - 1e-9) for i in range(5)):
            self.saturated_in_period += 1
        self._progress()
        mine = self.s_by_ns.get(ns)
        if mine is not None:
            theirs = data[i_s : i_s + 5]
            d = max(abs(float(a) - b) for a, b in zip(theirs, mine, strict=True))
            self.disagreement = max(self.disagreement, d)

    def _command_timing(self, ns: int, rx: int) -> None:
        if self.cmd_rx_last is not None:
            self.periods.add(rx - self.cmd_rx_last)
        self.cmd_rx_last = rx
        t_state = self.state_rx.pop(ns, None)
        if t_state is not None:
            self.latencies.add(rx - t_state)
        elif ns > self.last_pair_ns:
            self.cmd_rx[ns] = rx
        for d in (self.state_rx, self.cmd_rx):
            if len(d) > RECENT:
                del d[min(d)]

    def _progress(self, force: bool = False) -> None:
        done = min(self.last_pair_ns, self.last_ns[T.CONTROLLER_STATUS])
        if done <= self.progress_ns:
            return
        now = time.monotonic_ns()
        if not force and now - self._progress_at < PROGRESS_SPACING_NS:
            return
        self._progress_at = now
        self.progress_ns = done
        self.progress_pub.publish(cdr.encode_clock(done))
        self.stats.published[T.SYNC_PROGRESS] += 1

    # -- diagnostics ---------------------------------------------------------------------------

    def _diagnose(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        if self.ref_ns is None:
            self.ref_ns = now
        statuses = [self._envelope(), self._saturation(), self._inputs(now), self._sync(now)]
        if self.envelope is not None:
            statuses.append(self._actuation())
        if self.docking is not None:
            statuses.append(self._docking())
            if self.last_pair_ns >= 0:
                self._publish_docking()
        self.diagnostics.publish(now, statuses)
        self.ratio_max = self.ratio_now
        self.saturated_in_period = 0

    def _status(self, what: str, level: bytes, message: str, values: dict[str, Any]) -> DiagnosticStatus:
        return D.status(self.node, what, "auv_sync", level, message, values)

    def _envelope(self) -> DiagnosticStatus:
        r = self.ratio_max
        infeasible = self.feasibility.verdict()
        if infeasible is not None:
            level, msg = DiagnosticStatus.WARN, infeasible
        elif r >= 1.0:
            level, msg = DiagnosticStatus.ERROR, f"|s|/rho reached {r:.3f}: outside the performance envelope"
        elif r >= self.warn:
            level, msg = DiagnosticStatus.WARN, f"|s|/rho reached {r:.3f} (margin {1.0 - r:.3f})"
        else:
            level, msg = DiagnosticStatus.OK, f"margin {1.0 - r:.3f}"
        return self._status("envelope", level, msg, {"max_s_over_rho": r, "margin": 1.0 - r,
                            "violation_share": self.feasibility.violation_share,
                            "infeasible": infeasible is not None})  # fmt: skip

    def _saturation(self) -> DiagnosticStatus:
        n = self.saturated_in_period
        if n:
            return self._status(
                "saturation",
                DiagnosticStatus.WARN,
                f"{n} command(s) at the wrench limit",
                {"saturated_commands": n},
            )
        return self._status(
            "saturation", DiagnosticStatus.OK, "below the wrench limit", {"saturated_commands": 0}
        )

    def _inputs(self, now: int) -> DiagnosticStatus:
        assert self.ref_ns is not None
        stale = []
        values: dict[str, Any] = {}
        for topic in INPUTS:
            last = self.last_ns[topic]
            age = now - (last if last >= 0 else self.ref_ns)
            values[f"age{topic}"] = age * 1e-9 if last >= 0 else "never"
            if age > self.timeout_ns:
                stale.append(topic if last >= 0 else f"{topic} (never received)")
        values["s_disagreement"] = self.disagreement
        if stale:
            return self._status("inputs", DiagnosticStatus.ERROR, "stale: " + ", ".join(stale), values)
        if self.disagreement > AGREEMENT_TOL:
            return self._status(
                "inputs",
                DiagnosticStatus.WARN,
                f"controller s differs from ours by {self.disagreement:.3g}",
                values,
            )
        return self._status("inputs", DiagnosticStatus.OK, "all inputs fresh", values)

    def _sync(self, now: int) -> DiagnosticStatus:
        return self._status(
            "sync",
            DiagnosticStatus.OK,
            "synchronization errors",
            {"t": now * 1e-9, "e1_norm": self.e1_norm, "s_over_rho": self.ratio_now},
        )

    def _actuation(self) -> DiagnosticStatus:
        assert self.envelope is not None
        t, env, failed = self.envelope
        lost = ", ".join(f"{name} at {v:g} N" for name, v in failed.items()) or "none"
        values: dict[str, Any] = {f"envelope_{d}": e for d, e in zip(DOF_ROWS, env, strict=True)}
        values.update({"failed": lost, "t": t})
        over = envelope_shortfall(self.limit, env)
        if over:
            msg = f"wrench_limit exceeds the attainable envelope ({over}); failed thrusters: {lost}"
            return self._status("actuation", DiagnosticStatus.WARN, msg, values)
        return self._status("actuation", DiagnosticStatus.OK, f"wrench_limit within the attainable "
                            f"envelope; failed thrusters: {lost}", values)  # fmt: skip

    def _docking(self) -> DiagnosticStatus:
        d = self.docking
        assert d is not None
        values = {"docked": d.docked, "docking_time": d.docking_time if d.docked else "none",
                  "distance": d.distance, "heading_error": d.heading}  # fmt: skip
        if d.docked:
            msg = f"docked at t = {d.docking_time:.2f} s"
            return self._status("docking", DiagnosticStatus.OK, msg, values)
        return self._status("docking", DiagnosticStatus.OK, f"not docked: {d.distance:.3f} m from the "
                            "docking pose", values)  # fmt: skip

    def close(self) -> None:
        """Put the timing statistics into the stats line."""
        med = self.periods.quantile(0.5) if self.periods.n else 0.0
        self.stats.extra["timing"] = {
            "command_period_ms": self.periods.summary_ms(),
            # Jitter: |period - median period| (the median is the nominal period dt / rtf).
            "command_jitter_ms": self.periods.folded(med).summary_ms(),
            "state_to_command_ms": self.latencies.summary_ms(),
        }
        self.stats.extra["s_disagreement"] = self.disagreement
        if self.docking is not None:
            self.stats.extra["docked"] = self.docking.docked
            self.stats.extra["docking_time"] = self.docking.docking_time


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``monitor`` (``ros2 run auv_sync_ros monitor``)."""
    return run_node(NODE_NAME, MonitorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
