"""``estimator`` node: one vehicle's navigation filter (``core/navigation/estimator.py``) in the graph.

Subscribes to the vehicle's sensor messages (``<vehicle>/imu/data``, ``dvl/twist``, ``depth/pose``,
``usbl/pose``; ``ros/navigation.py``), AUV-S's also to ``/auv_s/wrench_cmd`` (its model-aided
prediction), and publishes ``nav_msgs/Odometry`` with covariance on ``<vehicle>/odometry/filtered``
at every sample of the controller (``frequency`` = 1/dt), stamped t_k: the odometry the controller
is fed in an estimator graph (the launcher remaps its inputs). Parameter names are
robot_localization's where one exists (``frequency``, ``sensor_timeout``, ``imu0_config``,
``pose1_rejection_threshold``, ...; docs/navigation.md), so ``ekf_node`` can take its place by a remap.

When it steps (lockstep and realtime alike): the plant publishes, after the readings of sample k,
a marker (``<vehicle>/sensors/sample``, sensor_msgs/TimeReference) listing them. The filter steps
to t_k once it holds the marker of t_k, every reading it lists and (AUV-S, model-aided, k > 0) the
command stamped t_k-1 — exactly the inputs ``simulate()`` gives it at k, whatever order DDS delivers
them in. In realtime (``time_mode``) a command that never comes is not waited for beyond two
samples: the last one is held, as the plant holds it, and counted (``held_commands``).

AUV-S with the relative fix (``sensors.relative``, ``pose2``; docs/navigation.md) also reads
``/auv_s/usbl/relative`` and AUV-M's estimate ``/auv_m/odometry/filtered``: the fix is fused in
AUV-M's frame and AUV-S's position kept in it, so the filter steps to t_k once it also holds AUV-M's
estimate of t_k (in realtime not beyond two samples: that sample's frame move is then lost, counted
``late_references``). With the acoustic link (``link.enabled``) the frame's state is AUV-M as the link
gives it, ``/auv_s/master_link`` (what the controller is given of AUV-M), its covariance still AUV-M's
estimate's of t_k (the link carries none).

Bad input: NaN/Inf or absurd readings are refused and counted (the core's checks), a reading in
another frame convention is the user's choice (``sensor_convention``); counts, gate rejections
and inputs silent longer than ``sensor_timeout`` are reported on ``/diagnostics`` (WARN; ERROR when
every input is silent). A bad parameter exits 2 with one line.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, TimeReference
from std_msgs.msg import Float64MultiArray

from auv_sync_ros.core import Scenario
from auv_sync_ros.core.navigation import make_estimator
from auv_sync_ros.core.navigation.estimator import SENSORS
from auv_sync_ros.core.navigation.sensors import Readings, delay_samples, initial_estimate
from auv_sync_ros.errors import ConfigError, ModelError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.interface.link import LinkDecoder
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import navigation as N
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    read_wrench,
    seconds_to_ns,
    state_to_pose_twist,
    swap_pose_twist,
)
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "estimator"
DIAG_PERIOD_NS = 1_000_000_000
_SOURCE = {"imu": "imu0", "dvl": "twist0", "depth": "pose0", "usbl": "pose1", "relative": "pose2"}


class EstimatorNode:
    """The estimator's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        role = _given_role()
        self.node = Node(T.ESTIMATORS[role])
        P.declare(self.node, [P.ESTIMATOR_ROLE])
        v = P.declare(self.node, P.estimator_specs(Scenario(), role))
        self.role = role
        self.dt: float = v["dt"]
        self.dt_ns = seconds_to_ns(self.dt)
        params = P.estimator_params(v, role)
        sensors = P.plant_sensors(v, role)
        model = P.vehicle(v, "vehicle.")
        x0 = tuple(v["initial_eta"]) + tuple(v["initial_nu"])
        try:
            start = initial_estimate(x0, params.initial_estimate_covariance, role, v["seed"])
            self.est = make_estimator(params, sensors, model, self.dt, start)
        except ConfigError as exc:
            if exc.key == "navigation.mode":  # no sensor: the node's own parameters say so
                raise P.ParameterError("sensors", "enable at least one sensor (sensors.<sensor>.enabled)") \
                    from None
            raise P.ParameterError(exc.key, exc.constraint) from None
        self.master = role == "master"
        self.aided = params.model_aided and not self.master
        self.u: tuple[float, ...] = tuple(v["body_input"]) if self.master else (0.0,) * 5
        self.u_last = self.u
        self.enu_in = v["sensor_convention"] == "enu_flu"
        self.enu_out = v["odom_convention"] == "enu_flu"
        self.wrench_flu = v["wrench_convention"] == "enu_flu"
        self.lockstep = v["time_mode"] == "lockstep"
        self.held = 0  # realtime: samples predicted with the held command (its own never came)
        self.stats = Stats(self.node.get_name())
        self.topic = T.FILTERED[role]
        self.encoder = _OdometryOut(v["world_frame"], v["base_link_frame"], self.enu_out)
        self.pub = qos.create_publisher(self.node, Odometry, self.topic)
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        self.k = 0  # next sample to estimate
        self.markers: dict[int, tuple[set[str], int]] = {}
        self.readings: dict[tuple[str, int], Any] = {}
        self.wrench: dict[int, tuple[float, ...]] = {}
        self._next_diag_ns = 0
        self._last = {s: (0, 0, 0) for s in SENSORS}
        self.finished: int | None = None
        subs = ((T.IMU, Imu, "imu"), (T.DVL, TwistWithCovarianceStamped, "dvl"),
                (T.DEPTH, PoseWithCovarianceStamped, "depth"),
                (T.USBL, PoseWithCovarianceStamped, "usbl"),
                ({role: T.USBL_RELATIVE}, PoseWithCovarianceStamped, "relative"))  # fmt: skip
        enabled = {"imu": sensors.imu.enabled, "dvl": sensors.dvl.enabled, "depth": sensors.depth.enabled,
                   "usbl": sensors.usbl.enabled, "relative": sensors.relative.enabled}  # fmt: skip
        # The relative fix of instant t_j is delivered at t_j + its latency: the marker's sample less this.
        self.rel_lag_ns = delay_samples(sensors.relative.latency, self.dt) * self.dt_ns
        self.framed = self.est.relative  # pose2 fused: only with the relative fix enabled (make_estimator)
        self.late_refs = 0
        # Raw CDR in and out (interface.cdr): as message objects the ~100 readings and markers a
        # second and the odometry cost the node more than its filter (docs/performance.md).
        for table, mtype, key in subs:
            if enabled[key]:  # the plant publishes only the sensors it has
                qos.create_subscription(self.node, mtype, table[role], self._reader(key, table[role]))
        qos.create_subscription(self.node, TimeReference, T.SENSOR_SAMPLE[role], self._on_sample)
        # AUV-M's estimate of each sample: the frame (its covariance always; its state, with the
        # acoustic link, is AUV-M as the link gives it, the controller's AUV-M: core/navigation/loop.py).
        self.linked = self.framed and bool(v["link.enabled"])
        self._frame_x: dict[int, tuple[float, ...]] = {}
        self._frame_cov: dict[int, tuple[tuple[float, ...], float]] = {}
        if self.framed:
            qos.create_subscription(self.node, Odometry, T.FILTERED["master"], self._on_reference)
        if self.linked:
            self._link = LinkDecoder()
            qos.create_subscription(self.node, Float64MultiArray, T.MASTER_LINK, self._on_link)
        if not self.master:
            qos.create_subscription(self.node, WrenchStamped, T.WRENCH_CMD, self._on_wrench)

    # -- inputs --------------------------------------------------------------------------------

    def _reader(self, key: str, topic: str) -> Any:
        enu, dt_ns = self.enu_in, self.dt_ns
        if key == "usbl":  # keyed by its stamp: the marker of its delivery names it
            def decode(data: bytes) -> tuple[int, Any]:
                return N.usbl_reading(data, enu, dt_ns)
        elif key == "relative":  # keyed by its stamp too: the delivery's sample less the latency
            def decode(data: bytes) -> tuple[int, Any]:
                return N.relative_reading(data, enu, dt_ns)
        else:
            read = {"imu": N.imu_reading, "dvl": N.dvl_reading, "depth": N.depth_reading}[key]

            def decode(data: bytes) -> tuple[int, Any]:
                return read(data, enu)

        def on_msg(data: bytes) -> None:
            self.stats.received[topic] += 1
            try:
                ns, reading = decode(data)
            except cdr.MALFORMED as exc:
                self._malformed(topic, exc)
                return
            self.readings[(key, ns)] = reading
            self._progress()

        return on_msg

    def _on_sample(self, data: bytes) -> None:
        topic = T.SENSOR_SAMPLE[self.role]
        self.stats.received[topic] += 1
        try:
            ns, sources, usbl_ns = N.sample_marker(data)
        except cdr.MALFORMED as exc:
            self._malformed(topic, exc)
            return
        self.markers[ns] = (sources, usbl_ns)
        self._progress()

    def _on_reference(self, data: bytes) -> None:
        """AUV-M's estimate (its odometry, the convention this node publishes in) -> the filter's frame."""
        topic = T.FILTERED["master"]
        self.stats.received[topic] += 1
        try:
            ns, x, c3, yaw_var = N.odometry_estimate(data, self.enu_out)
        except cdr.MALFORMED as exc:
            self._malformed(topic, exc)
            return
        if not all(map(math.isfinite, (*x, *c3, yaw_var))):
            self.stats.refuse(self.node, topic, ns, "non-finite estimate of AUV-M")
            return
        k = round(ns / self.dt_ns)
        if self.linked:
            self._frame_cov[k] = (c3, yaw_var)
            self._framed_by(k)
        else:
            self.est.reference(k, x, c3, yaw_var)
        self._progress()

    def _on_link(self, data: bytes) -> None:
        """AUV-M as the link gives it (what the controller is given): the frame's state."""
        self.stats.received[T.MASTER_LINK] += 1
        try:
            s = self._link.decode(data)
        except cdr.MALFORMED as exc:
            self.stats.refuse(self.node, T.MASTER_LINK, 0, f"not a master_link sample ({exc})")
            return
        k = round(s.ns / self.dt_ns)
        self._frame_x[k] = s.x
        self._framed_by(k)
        self._progress()

    def _framed_by(self, k: int) -> None:
        """The frame of sample k once both its state (the link's) and covariance (AUV-M's) are in."""
        if k in self._frame_x and k in self._frame_cov:
            c3, yaw_var = self._frame_cov.pop(k)
            self.est.reference(k, self._frame_x.pop(k), c3, yaw_var)
        for d in (self._frame_x, self._frame_cov):  # halves of a pair that lost its other (realtime)
            if len(d) > 100:
                for j in [j for j in d if j < self.k]:
                    del d[j]

    def _malformed(self, topic: str, exc: Exception) -> None:
        """A message whose bytes are not its type's (too short, a bad string): refused, counted, WARN."""
        self.stats.refuse(self.node, topic, 0, f"malformed message ({type(exc).__name__}: {exc})")

    def _on_wrench(self, data: bytes) -> None:
        self.stats.received[T.WRENCH_CMD] += 1
        ns, w = read_wrench(data, self.wrench_flu)
        self.wrench[ns] = w
        self._progress()

    # -- stepping ------------------------------------------------------------------------------

    def _progress(self) -> None:
        while self.finished is None:
            t_k = self.k * self.dt_ns
            mark = self.markers.get(t_k)
            if mark is None:
                return
            sources, usbl_ns = mark
            stamp = {"usbl": usbl_ns, "relative": t_k - self.rel_lag_ns}
            keys = {s: (s, stamp.get(s, t_k)) for s in sources}
            if any(key not in self.readings for key in keys.values()):
                return
            if self.framed and not self.est.has_reference(self.k):
                # AUV-M's estimate of t_k: the frame's move over the sample (lockstep always waits).
                if self.lockstep or not any(ns > t_k + self.dt_ns for ns in self.markers):
                    return
                self.late_refs += 1
            u = self.u
            if self.aided and self.k > 0:
                w = self.wrench.get(t_k - self.dt_ns)
                if w is None:
                    # Realtime: the plant holds its last command when none came in time; so does
                    # the filter, once its plant is two samples on (lockstep always waits).
                    if self.lockstep or not any(ns > t_k + self.dt_ns for ns in self.markers):
                        return
                    w = self.u_last
                    self.held += 1
                u = self.u_last = w
            got = {s: self.readings.pop(key) for s, key in keys.items()}
            del self.markers[t_k]
            self.wrench.pop(t_k - self.dt_ns, None)
            readings = Readings(got.get("imu"), got.get("dvl"), got.get("depth"), got.get("usbl"),
                                got.get("relative"))
            try:
                e = self.est.step(self.k, readings, u)
            except ModelError as exc:
                print(f"{self.node.get_name()}: error: {exc}", file=sys.stderr, flush=True)
                self.finished = 1
                return
            self.pub.publish(self.encoder.odometry(t_k, e.x, e.cov))
            self.stats.published[self.topic] += 1
            if t_k >= self._next_diag_ns:
                self._diagnose(t_k)
            self.k += 1

    # -- diagnostics ---------------------------------------------------------------------------

    def _diagnose(self, t_ns: int) -> None:
        self._next_diag_ns = (t_ns // DIAG_PERIOD_NS + 1) * DIAG_PERIOD_NS
        c = self.est.counts
        silent = self.est.silent(self.k)
        configured = [s for s in SENSORS if self.est.fused[s]]  # of the sensors the vehicle has
        bad = {s: (c[s].refused, c[s].rejected, c[s].too_old) for s in SENSORS}
        new = [s for s in SENSORS if bad[s] != self._last[s]]
        self._last = bad
        if configured and len(silent) == len(configured):
            level, message = D.ERROR, f"every input silent longer than sensor_timeout: {', '.join(silent)}"
        elif silent:
            level, message = (
                D.WARN,
                f"silent longer than sensor_timeout: {', '.join(silent)}; covariance growing",
            )
        elif new:
            level = D.WARN
            message = "readings refused or gated: " + ", ".join(
                f"{s} ({c[s].refused} refused, {c[s].rejected} rejected, {c[s].too_old} too old)" for s in new
            )
        else:
            level, message = D.OK, "fusing"
        values: dict[str, Any] = {"t": t_ns * 1e-9, "held_commands": self.held}
        if self.framed:
            values["late_references"] = self.late_refs
        for s in SENSORS:
            values.update(
                {f"{s}.fused": c[s].fused, f"{s}.rejected": c[s].rejected, f"{s}.refused": c[s].refused}
            )
        values["position_std"] = float(self.est.p[0, 0] + self.est.p[1, 1] + self.est.p[2, 2]) ** 0.5
        self.diagnostics.publish(t_ns, [D.status(self.node, "filter", self.role, level, message, values)])


class _OdometryOut:
    """nav_msgs/Odometry bytes of an estimate: pose and twist with their covariances (ROS order: x y z
    roll pitch yaw, u v w p q r; roll and p, not in the model, variance 0)."""

    _POSE, _TWIST = (0, 1, 2, -1, 3, 4), (5, 6, 7, -1, 8, 9)
    # NED/FRD -> ENU/FLU: x and y swap; z, pitch and yaw change sign (yaw_enu = pi/2 - psi), as do
    # v, w, q and r in FLU. A covariance entry takes the product of its two signs.
    _ENU_POSE, _ENU_POSE_SIGN = (1, 0, 2, -1, 3, 4), (1.0, 1.0, -1.0, 1.0, -1.0, -1.0)
    _FLU_SIGN = (1.0, -1.0, -1.0, 1.0, -1.0, -1.0)

    def __init__(self, frame: str, child: str, enu: bool) -> None:
        self.enu = enu
        self.encoder = cdr.OdometryEncoder(frame, child)
        pidx = self._ENU_POSE if enu else self._POSE
        # Each 6x6 block as one gather from the 10x10 covariance bordered by a zero row and column
        # (index 10): row-major flat indices, -1 (roll, p) -> the zero border.
        self._pose_at, self._twist_at = (
            np.array([11 * (i % 11) + (j % 11) for i in idx for j in idx]) for idx in (pidx, self._TWIST)
        )
        ps, ts = (self._ENU_POSE_SIGN, self._FLU_SIGN) if enu else ((1.0,) * 6, (1.0,) * 6)
        self._pose_sign, self._twist_sign = (np.outer(sg, sg).ravel() for sg in (ps, ts))

    def odometry(self, t_ns: int, x: Sequence[float], cov: Any) -> bytes:
        pose, twist = state_to_pose_twist(x)
        if self.enu:
            pose, twist = swap_pose_twist(pose, twist)
        bordered = np.zeros((11, 11))
        bordered[:10, :10] = cov[:10, :10]  # the state's block (a filter may carry more, e.g. gyro biases)
        flat = bordered.ravel()
        return self.encoder.encode(t_ns, pose, twist, (flat[self._pose_at] * self._pose_sign).tolist(),
                                   (flat[self._twist_at] * self._twist_sign).tolist())  # fmt: skip


def _given_role() -> str:
    """The ``role`` given on the command line or in a ``/**`` parameters file (default master): the
    node's name depends on it (as the plant's, ``nodes/plant.py``)."""
    probe = Node("auv_estimator_role", start_parameter_services=False, enable_rosout=False)
    try:
        given = probe._parameter_overrides.get("role")
        return str(P.ESTIMATOR_ROLE.check(given.value)) if given is not None else "master"
    finally:
        probe.destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``estimator`` (``ros2 run auv_sync_ros estimator --ros-args -p role:=slave``)."""
    return run_node(NODE_NAME, EstimatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
