"""``allocator`` node: AUV-S's body wrench -> bounded thrusts of its layout (``core/actuation``).

For each command on ``/auv_s/wrench_cmd`` stamped t_k it calls ``Allocator.allocate`` (the call
``simulate()`` makes, re-planned from the sample after a scheduled failure exactly as offline) and
publishes, stamped t_k:

* ``/auv_s/thrusters/cmd`` (std_msgs/Float64MultiArray, ``[t_k, f_0 .. f_n-1]`` in N), which the
  slave plant applies through the thrusters' dynamics -- one message per command, so lockstep
  gains one hop (controller -> allocator -> plant) and nothing else;
* ``/auv_s/wrench_allocated`` (WrenchStamped, ``wrench_frame_id``): ``B f`` of those commands, in
  ``wrench_convention`` (FRD by default; ``enu_flu``: FLU, read and written as the controller's);
* with ``per_thruster_topics``, ``/auv_s/thrusters/<name>/cmd_thrust`` (std_msgs/Float64, N), the
  Gazebo Thruster plugin's input, so a gz-sim vehicle can be driven through ``ros_gz_bridge``.

Runtime failures, two parameters by thruster index or name, applied from the next command:
``out_of_service`` (``ros2 param set /allocator out_of_service "1, lat_stern"``: commanded 0 N) and
``stuck`` (``ros2 param set /allocator stuck "lat_bow:10"``: held at 10 N, its wrench a known
contribution); both re-plan through ``FaultTolerantAllocation``, the object ``simulate()`` uses for
the scheduled failures. Bad values are refused with one line naming the problem (exit 2 at startup).
Commands with NaN/Inf or beyond ``wrench_limit`` are refused and counted; the last valid one is
allocated in their place (in lockstep the refused sample still advances the loop).

``/auv_s/thrusters/envelope`` (on every re-plan and each diagnostics period): the attainable
envelope per axis with the thrusters left and the failed ones, which the monitor reports and WARNs
on. ``/diagnostics`` (about 1 Hz of ROS time): the same envelope, WARN when the controller's
``wrench_limit`` exceeds it or commands were refused.
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, Float64MultiArray

from auv_sync_ros.core import Scenario
from auv_sync_ros.core.actuation.allocation import envelope_shortfall
from auv_sync_ros.core.actuation.dynamics import FaultTolerantAllocation
from auv_sync_ros.core.actuation.thrusters import DOF_ROWS, parse_runtime_failures
from auv_sync_ros.errors import AuvSyncError, ParameterError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    envelope_dims,
    read_wrench,
    seconds_to_ns,
    swap_force_torque,
    wrench_problem,
)
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = T.ALLOCATOR
_FLOAT64 = struct.Struct("<4sd")  # std_msgs/Float64: CDR little-endian header, the double at offset 0


class AllocatorNode:
    """The allocator's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        self.node = Node(NODE_NAME)
        self.stats = Stats(NODE_NAME)
        self.stats.node = self.node.get_name()
        self.specs = {s.name: s for s in P.allocator_specs(Scenario())}
        v = P.declare(self.node, self.specs.values())
        th = P.thrusters_config(v)
        if not th.on:
            raise ParameterError("thrusters.layout", "must be a layout file (none: nothing to allocate)")
        self.layout = th.resolved()
        dt = v["dt"]
        self.allocation = FaultTolerantAllocation(self.layout, th.allocation, th.weight, th.failure_list, dt)
        self.dt_ns = seconds_to_ns(dt)
        self.runtime = {"out_of_service": v["out_of_service"], "stuck": v["stuck"]}
        self.allocation.runtime = parse_runtime_failures(self.layout, **self.runtime)  # ConfigError: exit 2
        self.limit = tuple(v["wrench_limit"])
        self.period_ns = seconds_to_ns(v["diagnostics_period"])
        self.u: tuple[float, ...] = (0.0,) * 5
        self._next_diag_ns = 0
        self.node.add_on_set_parameters_callback(self._on_set)

        names = ",".join(t.name for t in self.layout.thrusters)
        self.array_enc = cdr.Float64ArrayEncoder([(f"t,{names}", self.layout.n + 1, self.layout.n + 1)])
        self.wrench_flu = v["wrench_convention"] == "enu_flu"  # the controller's wrench_convention
        self.wrench_enc = cdr.WrenchEncoder(v["wrench_frame_id"])
        self.pub = qos.create_publisher(self.node, Float64MultiArray, T.THRUSTERS_CMD)
        self.wrench_pub = qos.create_publisher(self.node, WrenchStamped, T.WRENCH_ALLOCATED)
        self.envelope_enc = cdr.Float64ArrayEncoder(envelope_dims(names.split(",")))
        self.envelope_pub = qos.create_publisher(self.node, Float64MultiArray, T.THRUSTERS_ENVELOPE)
        # One topic per thruster (not in the fixed topic table): the command profile, relative names.
        prof = qos.PROFILES["COMMAND_QOS"]
        each = [t.name for t in self.layout.thrusters] if v["per_thruster_topics"] else []
        topics = [T.thruster_topic(nm) for nm in each]
        self.each = [(self.node.create_publisher(Float64, T.rel(t), prof), t) for t in topics]
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        qos.create_subscription(self.node, WrenchStamped, T.WRENCH_CMD, self._on_wrench)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == "use_sim_time" or p.name.startswith(qos.OVERRIDES_PREFIX):
                continue
            spec = self.specs.get(p.name)
            if spec is None or spec.read_only:
                why = "read-only" if spec is not None else f"not a parameter of {NODE_NAME}"
                return SetParametersResult(successful=False, reason=f"{p.name}: {why}")
        # out_of_service and stuck are validated together (a thruster is failed once) and applied
        # together, from the next command on.
        runtime = dict(self.runtime)
        try:
            for p in params:
                if p.name in runtime:
                    runtime[p.name] = self.specs[p.name].check(p.value)
            fixed = parse_runtime_failures(self.layout, **runtime)
        except AuvSyncError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.runtime = runtime
        self.allocation.runtime = fixed
        return SetParametersResult(successful=True)

    def _on_wrench(self, data: bytes) -> None:
        self.stats.received[T.WRENCH_CMD] += 1
        ns, w = read_wrench(data, self.wrench_flu)
        problem = wrench_problem(w, self.limit)
        if problem is not None:
            self.stats.refuse(self.node, T.WRENCH_CMD, ns, problem + "; allocating the last valid one")
            self._diagnose(ns, force=True)
        else:
            self.u = w
        # Scheduled failures are known from the sample after they hit the plant (as offline), the
        # runtime ones from the next command.
        f_arr, replanned = self.allocation.allocate(round(ns / self.dt_ns), self.u)
        f = f_arr.tolist()
        if replanned:
            self.node.get_logger().info(f"re-planned at t = {ns * 1e-9:.3f} s: {self._failed()}")
            self._diagnose(ns, force=True)
        self.pub.publish(self.array_enc.encode([ns / 1e9, *f]))
        self.stats.published[T.THRUSTERS_CMD] += 1
        b = self.layout.B
        wr = [sum(b[r][j] * f[j] for j in range(len(f))) for r in range(5)]
        out: tuple[float, ...] = (wr[0], wr[1], wr[2], 0.0, wr[3], wr[4])
        out = swap_force_torque(out) if self.wrench_flu else out
        self.wrench_pub.publish(self.wrench_enc.encode(ns, out))
        self.stats.published[T.WRENCH_ALLOCATED] += 1
        for (pub, topic), fi in zip(self.each, f, strict=False):
            pub.publish(_FLOAT64.pack(cdr.ENCAPSULATION, fi))
            self.stats.published[topic] += 1
        if ns >= self._next_diag_ns:
            self._diagnose(ns)

    def _failed(self) -> str:
        th = self.layout.thrusters
        known = sorted(self.allocation.known.items())
        return ", ".join(f"{i} {th[i].name} at {v:g} N" for i, v in known) or "none"

    def _diagnose(self, ns: int, force: bool = False) -> None:
        if not force:
            self._next_diag_ns = (ns // self.period_ns + 1) * self.period_ns
        envelope = self.allocation.envelope.tolist()
        known = self.allocation.known
        n = self.layout.n
        self.envelope_pub.publish(self.envelope_enc.encode(
            [ns * 1e-9, *envelope, *(1.0 if i in known else 0.0 for i in range(n)),
             *(known.get(i, 0.0) for i in range(n))]))  # fmt: skip
        self.stats.published[T.THRUSTERS_ENVELOPE] += 1
        over = envelope_shortfall(self.limit, envelope)
        refused = sum(self.stats.rejected.values())
        failed = self._failed()
        if over:
            level = D.WARN
            message = f"wrench_limit exceeds what the thrusters give ({over}); failed: {failed}"
        elif refused:
            level, message = D.WARN, f"{refused} command(s) refused"
        else:
            level, message = D.OK, f"allocating ({self.allocator.method}); failed: {failed}"
        values: dict[str, Any] = {"t": f"{ns * 1e-9:.6f}", "refused": str(refused), "failed": failed}
        values.update({f"envelope_{d}": f"{e:.6g}" for d, e in zip(DOF_ROWS, envelope, strict=True)})
        self.diagnostics.publish(ns, [D.status(self.node, "allocation", "allocator", level, message, values)])

    @property
    def allocator(self) -> Any:
        return self.allocation.allocator


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``allocator`` (``ros2 run auv_sync_ros allocator --ros-args -p
    thrusters.layout:=FILE``)."""
    return run_node(NODE_NAME, AllocatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
