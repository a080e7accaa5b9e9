"""``plant`` node: one AUV (role ``master`` or ``slave``) integrated with the core's RK4.

Publishes ``nav_msgs/Odometry`` on ``/auv_m/odom`` or ``/auv_s/odom`` (pose in ``world_ned``, twist
in the body FRD frame) stamped t_k = k dt, holding the vehicle state at t_k. From t_k to t_k+1 it
integrates with ``core.plant_step`` (``plant_substeps`` RK4 steps), the function ``core.simulate()``
calls:

* master: under its fixed body input ``body_input``;
* slave: under the body wrench from ``/auv_s/wrench_cmd`` (zero-order hold), or, with a thruster
  layout (``thrusters.layout``, docs/thrusters.md), under ``B f`` of the thrusts ``f`` that the
  allocator publishes on ``/auv_s/thrusters/cmd``, through each thruster's lag and the scheduled
  failures (``core.actuation.ThrusterDynamics``, the object ``simulate()`` steps). A thrust that is
  non-finite or outside its thruster's limits is refused like a bad wrench.

When it publishes (``time_mode``):

``lockstep``
    The state at t_0 once ``/clock`` has started. The slave then publishes the state at t_k+1 as
    soon as the command stamped t_k is in; the master, whose input is fixed, needs no command and
    publishes its states ahead. The loop is thus slave state -> controller -> command -> slave,
    two hops per sample, with the clock following it off the critical path (ARCHITECTURE.md,
    lockstep protocol). A state is held back while it would be more than ``lockstep_window``
    samples ahead of ``/clock`` (so a paused clock stops both plants, and the master runs at most
    that far ahead of the slave), and none is published after ``duration``.
``realtime``
    The state at t_k when ``/clock`` reaches t_k; the slave integrates with the last valid command
    received by the time the clock reaches t_k+1.

Sea conditions (``seed``, ``current.*``, ``waves.*``, ``noise.*``, slave ``thruster_lag.*``; all off
by default) are the scenario's, stepped by ``core.conditions.Sea`` exactly as ``simulate()`` steps
them. With odometry noise or the sensors on the odometry is the measured state (covariances filled)
and the true state goes to ``<vehicle>/odom/ground_truth``, which is published on only then. With
AUV-S's relative fix (``sensors.slave.relative``) the slave reads AUV-M's ground truth: the fix of
instant t_j, delivered at t_j + latency, is of both truths at t_j, and in lockstep the slave holds
that sample back until AUV-M's truth of t_j is in (in realtime a fix whose truth is late is not
delivered, and counted).

Commands with NaN/Inf or beyond ``wrench_limit`` are refused: the last valid one is held, the
refusal counted and reported on ``/diagnostics`` (in lockstep a refused command still advances the
step, under the held command). If the vehicle pitches to the model's limit (|theta| >= 85 deg) the
plant cannot continue: it prints one error line and exits 1.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from auv_sync_ros.core import Scenario, check_state, plant_step
from auv_sync_ros.core.actuation.dynamics import ThrusterDynamics
from auv_sync_ros.core.conditions import make_sea
from auv_sync_ros.core.navigation import make_sensors
from auv_sync_ros.errors import ModelError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    read_wrench,
    seconds_to_ns,
    state_to_pose_twist,
    swap_pose_twist,
    wrench_problem,
)
from auv_sync_ros.ros.navigation import SensorPublisher
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "plant"
"""The console script's name; the node's default name is per role (:data:`NODE_NAMES`)."""
NODE_NAMES = {"master": "auv_m_plant", "slave": "auv_s_plant"}
DIAG_PERIOD_NS = 1_000_000_000


class PlantNode:
    """The plant's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        self.node = Node(NODE_NAMES[_given_role()])
        role = P.declare(self.node, [P.PLANT_ROLE])["role"]
        v = P.declare(self.node, P.plant_specs(Scenario(), role))
        self.role = role
        self.params = P.vehicle(v, "vehicle.")
        self.x: tuple[float, ...] = tuple(v["initial_eta"]) + tuple(v["initial_nu"])
        try:
            check_state(self.x, "initial_eta/initial_nu")
        except ModelError as exc:
            raise P.ParameterError("initial_eta", str(exc)) from None
        self.dt: float = v["dt"]
        self.dt_ns = seconds_to_ns(self.dt)
        self.sub = int(v["plant_substeps"])
        self.lockstep = v["time_mode"] == "lockstep"
        self.last_k = round(v["duration"] / self.dt) if v["duration"] > 0 else None
        self.window_ns = int(v["lockstep_window"]) * self.dt_ns
        self.limit = tuple(v["wrench_limit"])
        self.master = role == "master"
        self.u: tuple[float, ...] = tuple(v["body_input"]) if self.master else (0.0,) * 5
        self.topic = T.ODOM_MASTER if self.master else T.ODOM_SLAVE
        self.stats = Stats(self.node.get_name())
        # Sea conditions (core.conditions.Sea, as simulate() steps them); None: calm and exact.
        self.sea = make_sea(P.plant_conditions(v, role), self.dt)
        self.truth_topic = T.ODOM_MASTER_TRUTH if self.master else T.ODOM_SLAVE_TRUTH
        self.noisy = self.sea is not None and self.sea.noisy

        self.k = 0  # self.x is the state at t_k
        self.published_k = -1
        self.next_x: tuple[float, ...] | None = None  # state at t_{k+1} once computed
        self.clock_ns = -1
        self.cmd_ns = -1  # stamp of the last valid command
        self.rejected = 0
        self.last_reject = ""
        self._next_diag_ns = 0
        self.finished: int | None = None  # 1 once the vehicle left the model's domain

        self.odom_enu = v["odom_convention"] == "enu_flu"
        self.wrench_flu = v["wrench_convention"] == "enu_flu"
        pose_cov, twist_cov = self.sea.covariance() if self.noisy and self.sea is not None else (None, None)
        if pose_cov is not None and self.odom_enu:
            # NED -> ENU swaps the first two earth axes, for positions and rotations alike; the
            # FRD -> FLU twist only flips signs, which leaves variances as they are.
            perm = (1, 0, 2, 4, 3, 5)
            pose_cov = tuple(pose_cov[6 * perm[i] + perm[j]] for i in range(6) for j in range(6))
        self.encoder = cdr.OdometryEncoder(v["frame_id"], v["child_frame_id"], pose_cov, twist_cov)
        self.truth_encoder = cdr.OdometryEncoder(v["frame_id"], v["child_frame_id"])
        self.pub = qos.create_publisher(self.node, Odometry, self.topic)
        # Always created (one graph shape); published on only while the odometry is noisy.
        self.truth_pub = qos.create_publisher(self.node, Odometry, self.truth_topic)
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        # Navigation sensors (core/navigation/sensors.py), sampled as simulate() samples them; None: off.
        suite = make_sensors(P.plant_sensors(v, role), role, v["seed"], self.dt)
        self.sensors = None if suite is None else SensorPublisher(
            self.node, role, suite, v["frame_id"], v["child_frame_id"], self.odom_enu, self.stats)
        # AUV-S's relative fix: AUV-M's true positions by sample, from its ground truth.
        self.peer: dict[int, tuple[float, float, float]] | None = None
        if suite is not None and suite.m_rel:
            self.peer = {}
            qos.create_subscription(self.node, Odometry, T.ODOM_MASTER_TRUTH, self._on_peer)
        # Raw subscriptions and publications (interface.cdr): message objects cost more than the physics.
        qos.create_subscription(self.node, Clock, T.CLOCK, self._on_clock)
        # AUV-S with a thruster layout (core/actuation): the allocator's thrusts through the
        # thrusters' lag and failures, B f applied; else the body wrench as is.
        self.thrusters: ThrusterDynamics | None = None
        if not self.master:
            th = P.thrusters_config(v)
            if th.on:
                self.thrusters = ThrusterDynamics(th.resolved(), th.failure_list, self.dt)
                self.thrust_cmd = [0.0] * th.resolved().n
                self.thrust_reader = cdr.Float64ArrayReader()
                qos.create_subscription(self.node, Float64MultiArray, T.THRUSTERS_CMD, self._on_thrusters)
            else:
                qos.create_subscription(self.node, WrenchStamped, T.WRENCH_CMD, self._on_wrench)

    # -- inputs --------------------------------------------------------------------------------

    def _on_clock(self, data: bytes) -> None:
        self.stats.received[T.CLOCK] += 1
        ns = cdr.stamp_ns(data)
        self.clock_ns = max(self.clock_ns, ns)
        self._progress()

    def _on_peer(self, data: bytes) -> None:
        self.stats.received[T.ODOM_MASTER_TRUTH] += 1
        assert self.peer is not None
        try:
            ns, pose, twist = cdr.decode_odometry(data)
        except cdr.MALFORMED as exc:
            self.stats.refuse(self.node, T.ODOM_MASTER_TRUTH, 0, f"malformed message ({type(exc).__name__})")
            return
        if self.odom_enu:
            pose, twist = swap_pose_twist(pose, twist)
        self.peer[round(ns / self.dt_ns)] = (pose[0], pose[1], pose[2])
        if len(self.peer) > 4096:  # a fix is at most its latency old: keep the recent ones
            for j in [j for j in self.peer if j < self.k - 2048]:
                del self.peer[j]
        self._progress()

    def _peer_missing(self) -> bool:
        """Lockstep: the relative fix delivered at k needs AUV-M's truth of its instant first."""
        if self.peer is None or self.sensors is None:
            return False
        j = self.sensors.suite.relative_due(self.k)
        return j is not None and j not in self.peer

    def _on_wrench(self, data: bytes) -> None:
        self.stats.received[T.WRENCH_CMD] += 1
        ns, w = read_wrench(data, self.wrench_flu)
        problem = wrench_problem(w, self.limit)
        if problem is not None:
            self.rejected += 1
            self.stats.rejected[T.WRENCH_CMD] += 1
            self.last_reject = problem
            self.node.get_logger().warning(
                f"refused command stamped {ns * 1e-9:.3f} s: {problem}; holding the last"
            )
            self._diagnose(force=True)
            # Lockstep must still advance: the refused command counts as received, the held one applies.
            self.cmd_ns = max(self.cmd_ns, ns)
        else:
            self.u = w
            self.cmd_ns = max(self.cmd_ns, ns)
        self._progress()

    def _on_thrusters(self, data: bytes) -> None:
        self.stats.received[T.THRUSTERS_CMD] += 1
        assert self.thrusters is not None
        _, values = self.thrust_reader.read(data)
        ns = seconds_to_ns(values[0]) if values and math.isfinite(values[0]) else self.cmd_ns
        f = values[1:]
        lay = self.thrusters.layout
        problem = None
        if len(f) != lay.n:
            problem = f"{len(f)} thrusts for {lay.n} thrusters"
        else:
            for t, fi in zip(lay.thrusters, f, strict=True):
                if not (math.isfinite(fi) and t.min_thrust <= fi <= t.max_thrust):
                    problem = f"{t.name}: {fi!r} N is not in [{t.min_thrust:g}, {t.max_thrust:g}]"
                    break
        if problem is not None:
            self.rejected += 1
            self.last_reject = problem
            self.stats.refuse(self.node, T.THRUSTERS_CMD, ns, problem + "; holding the last")
            self._diagnose(force=True)
        else:
            self.thrust_cmd = list(f)
        self.cmd_ns = max(self.cmd_ns, ns)
        self._progress()

    # -- stepping ------------------------------------------------------------------------------

    def _can_integrate(self) -> bool:
        return self.master or self.clock_ns >= (self.k + 1) * self.dt_ns

    def _progress(self) -> None:
        if self.lockstep:
            self._progress_lockstep()
            return
        while self.finished is None:
            t_k = self.k * self.dt_ns
            if self.published_k < self.k:
                if self.clock_ns < t_k:
                    return
                self._publish(t_k)
            if self.next_x is None:
                if not self._can_integrate():
                    return
                self.next_x = self._integrate(self.k * self.dt)
                if self.next_x is None:
                    return
            if self.clock_ns < t_k + self.dt_ns:
                return
            self.x, self.next_x = self.next_x, None
            self.k += 1

    def _progress_lockstep(self) -> None:
        while self.finished is None:
            t_k = self.k * self.dt_ns
            if self.published_k < self.k:
                if self.last_k is not None and self.k > self.last_k:
                    return
                # max(0, ...): nothing before the clock has started (the launcher's paused start).
                if self.clock_ns < max(0, t_k - self.window_ns) or self._peer_missing():
                    return
                self._publish(t_k)
            # The master's input is fixed, so only the window holds it back: it wakes once per
            # /clock message and publishes a burst, instead of once per step on the command.
            if not self.master and self.cmd_ns < t_k:
                return
            if self.next_x is None:
                self.next_x = self._integrate(self.k * self.dt)
                continue
            self.x, self.next_x = self.next_x, None
            self.k += 1

    def _pose_twist(self, x: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        pose, twist = state_to_pose_twist(x)
        return swap_pose_twist(pose, twist) if self.odom_enu else (pose, twist)

    def _publish(self, t_k: int) -> None:
        if self.noisy and self.sea is not None:
            self.truth_pub.publish(self.truth_encoder.encode(t_k, *self._pose_twist(self.x)))
            self.stats.published[self.truth_topic] += 1
            y = self.sea.measure(self.k, self.x)
        else:
            y = self.x
        self.pub.publish(self.encoder.encode(t_k, *self._pose_twist(y)))
        self.stats.published[self.topic] += 1
        if self.sensors is not None:  # the true state on ground_truth, the sensors' messages
            if not self.noisy:
                self.truth_pub.publish(self.truth_encoder.encode(t_k, *self._pose_twist(self.x)))
                self.stats.published[self.truth_topic] += 1
            self.sensors.publish(self.k, t_k, self.x, None if self.peer is None else self.peer.get)
        self.published_k = self.k
        if t_k >= self._next_diag_ns:
            self._diagnose()

    def _integrate(self, t: float) -> tuple[float, ...] | None:
        u = self.u
        if self.thrusters is not None:  # the thrusters' mean output over the sample, B f
            u = self.thrusters.wrench(self.thrusters.step(self.k, self.thrust_cmd))
        try:
            if self.sea is not None:
                return self.sea.step(self.k, self.x, u, self.params, self.sub)
            return plant_step(t, self.x, u, self.params, self.dt, self.sub)
        except ModelError as exc:
            print(f"{self.node.get_name()}: error: {exc}", file=sys.stderr, flush=True)
            self.finished = 1
            return None

    # -- diagnostics ---------------------------------------------------------------------------

    def _diagnose(self, force: bool = False) -> None:
        t_ns = self.k * self.dt_ns
        if not force:
            self._next_diag_ns = (t_ns // DIAG_PERIOD_NS + 1) * DIAG_PERIOD_NS
        if self.master:
            level, message = D.OK, "fixed body input"
        elif self.rejected:
            level = D.WARN
            message = (
                f"{self.rejected} command(s) refused, last: {self.last_reject}; holding the last valid one"
            )
        else:
            level, message = D.OK, "commands valid"
        values: dict[str, Any] = {"t": t_ns * 1e-9, "rejected": self.rejected, "theta": self.x[3]}
        if self.peer is not None and self.sensors is not None:  # realtime: fixes whose AUV-M truth was late
            values["relative_missed"] = self.sensors.suite.relative_missed
        self.diagnostics.publish(t_ns, [D.status(self.node, "command", self.role, level, message, values)])


def _given_role() -> str:
    """The ``role`` given on the command line or in a ``/**`` parameters file (default master).

    The node's name depends on it, and a node's parameters are only readable once it exists: a
    short-lived node without services reads them first (what rcl would give the real one).
    """
    probe = Node("auv_plant_role", start_parameter_services=False, enable_rosout=False)
    try:
        given = probe._parameter_overrides.get("role")
        return P.PLANT_ROLE.check(given.value) if given is not None else "master"
    finally:
        probe.destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``plant`` (``ros2 run auv_sync_ros plant --ros-args -p role:=slave``)."""
    return run_node(NODE_NAME, PlantNode, argv)


if __name__ == "__main__":
    sys.exit(main())
