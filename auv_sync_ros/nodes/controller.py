"""``controller`` node: OSM-ADP (or the ADP baseline) at the sample rate of the plants.

Triggered by a complete pair of states with equal stamps (``/auv_m/odom`` and ``/auv_s/odom``
stamped t_k), it calls ``core.make_controller(...).step(t_k, x_M, x_S, state)`` (the very call of the
offline ``simulate()``) and publishes

* the saturated body wrench on ``/auv_s/wrench_cmd``, stamped t_k (the time of the states used);
  with ``command_hold`` > 0 (the launcher's realtime graph) this sample's outputs are held to a
  steady phase of the samples, ``command_hold`` after the earliest recent ready time
  (``ros.pacing``), so the command's period is a timer's rather than the upstream hops';
* its internal state on ``/auv_s/controller/status`` (labelled fields, see ``ros.conversions``);
* while a standoff is engaged, the shaped reference it tracked on ``/auv_s/controller/standoff``
  (``t, o, o_dot, o_dd``; a bag's analysis needs it for E1, E2).

Fail-safe behaviour:

* States with NaN/Inf, a non-unit quaternion, |theta| >= 85 deg or absurd values are refused and
  counted; they never reach the controller or its weights.
* A watchdog on ROS time (``watchdog_rate``, 100 Hz) checks the age of both states: if one is older
  than ``state_timeout`` (or none arrived within ``state_timeout`` of the first clock tick) it
  publishes an explicit zero wrench (stamped now), freezes adaptation and reports ERROR on
  ``/diagnostics``. The next complete pair resumes control (adaptation resumes one sample later,
  once a full pair has been seen again).
* Mission time: ``t_k`` = stamp - the stamp of the first pair it stepped on (0 in the launcher's
  graphs, so t_k is the stamp there, as in ``simulate()``); a controller fed wall-time stamps on a
  vehicle thus starts its bound rho(t) at rho0 like the paper's mission, not at rho(1.7e9 s).
* Gains can be changed at runtime with ``set_parameters``; a change is validated as a whole (the
  core's checks, e.g. ``rho_inf < rho0``), and applied between two controller steps.
* Standoff (``core/standoff.py``, docs/operations.md): AUV-S tracks AUV-M's pose plus the shaped
  ``offset``. A goal comes from the scenario's schedule (``offset``, ``standoff.*``), the ``offset``
  parameter at runtime (announced on ``auv_s/sync/offset`` stamped :data:`GOAL_LEAD_S` ahead, so the
  monitor applies it at the same sample) or a ``geometry_msgs/PoseStamped`` on that topic (applied
  from its stamp, 0 = at once). A goal inside AUV-M's hull, non-finite, or in another frame is
  refused with one line; the node keeps its goal and runs on.
* Managed node (``rclpy.lifecycle``; docs/operations.md): the standard ``controller/change_state``
  and ``controller/get_state`` services. Only *active* (and enabled, ``controller/enable``,
  ``std_srvs/SetBool``) commands: on deactivation (or disable) it publishes one explicit zero
  wrench and then nothing; on re-activation the weights are kept, the funnel rho(t) restarts from
  rho0 at the first sample (the error may have grown while it commanded nothing) and the standoff
  restarts from AUV-S's relative pose, goals kept. ``controller/reset`` (``std_srvs/Trigger``) puts
  the weights (and the PID's integral) back to their initial values at the next sample; cleanup
  does that and drops runtime goals. ``autostart`` (default true) configures and activates at
  startup, so every launch and the lockstep protocol run as before. The endpoints exist in every
  state: the graph's readiness (every endpoint matched before the clock starts) does not depend
  on the lifecycle.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from auv_sync_ros.core import Scenario, check_state, make_controller
from auv_sync_ros.core.link import needs_channel
from auv_sync_ros.core.scenario import ControllerConfig
from auv_sync_ros.core.standoff import Standoff, offset_problem
from auv_sync_ros.errors import AuvSyncError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.interface.link import LinkDecoder
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    NS_PER_S,
    OdometryInput,
    YawUnwrapper,
    offset_of_pose,
    pose_of_offset,
    pose_twist_to_state,
    seconds_to_ns,
    status_dims,
    swap_force_torque,
    wrench_to_force_torque,
)
from auv_sync_ros.ros.pacing import CommandPacer, SampleDeadline
from auv_sync_ros.ros.pairing import StampPairer
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "controller"
PENDING_MAX = P.LOCKSTEP_WINDOW_MAX + 64
"""States kept while waiting for their partner (samples); older ones are dropped. In lockstep the
master runs up to ``lockstep_window`` samples ahead of the slave, and all of those must be kept."""
ZERO5 = (0.0, 0.0, 0.0, 0.0, 0.0)
GOAL_LEAD_S = 0.5
STANDOFF_DIMS = (("t", 1, 0), ("o", 4, 1), ("o_dot", 4, 5), ("o_dd", 4, 9))
"""Layout of ``/auv_s/controller/standoff`` (label, size, offset as the status's layout)."""
"""A goal set as the ``offset`` parameter applies this much ROS time after the last step (s)."""


SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class _Managed(LifecycleNode):
    """The rclpy LifecycleNode whose transition callbacks are the ControllerNode's."""

    def __init__(self, owner: ControllerNode) -> None:
        self.owner = owner
        super().__init__(NODE_NAME)
        # A transition that is not allowed from the current state (by id) raises inside rclpy's
        # service callback, which would end the node: answer success = false and say so.
        srv = self._service_change_state
        inner = srv.callback

        def change_state(req: Any, resp: Any) -> Any:
            try:
                return inner(req, resp)
            except RCLError:
                label = req.transition.label or f"id {req.transition.id}"
                here = self._state_machine.current_state[1]
                self.get_logger().warning(f"change_state: transition {label} not allowed from {here}")
                resp.success = False
                return resp

        srv.callback = change_state

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_configure()

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_activate()

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_deactivate()

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_cleanup()

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_shutdown(state.label)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.owner.on_cleanup()


class ControllerNode:
    """The controller's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        self.configured = False
        self.active = False
        self.enabled = True
        self.resumes = 0  # activations (or enables) after the first: the funnel restarts
        self.pending_restart = False
        self.pending_reset = False
        self.suspended_why = "inactive"
        self.funnel_t0 = 0.0
        self.finished: int | None = None
        self.node = _Managed(self)
        self.stats = Stats(NODE_NAME)
        self.specs = {s.name: s for s in P.controller_specs(Scenario())}
        self.values = P.declare(self.node, self.specs.values())
        self.config = P.controller_config(self.values)
        self.name: str = self.values["controller"]
        self.ctrl = make_controller(self.name, self.config)
        self.state = self.ctrl.initial_state()
        self.dt: float = self.values["dt"]
        self.dt_ns = seconds_to_ns(self.dt)
        self.timeout_ns = seconds_to_ns(self.values["state_timeout"])
        self.pending_gains: ControllerConfig | None = None
        self.standoff = Standoff(self.config.offset, self.config.standoff, self.dt)
        self.goals_refused = 0
        self.node.add_on_set_parameters_callback(self._on_set)

        self.unwrap = {T.ODOM_MASTER: YawUnwrapper(), T.ODOM_SLAVE: YawUnwrapper()}
        self.pairer = StampPairer(PENDING_MAX)
        self.last_step_ns = -1
        self.t0_ns: int | None = None  # stamp of the first pair: mission time 0
        self.stale = False
        self.stale_reason = ""
        self.stale_events = 0
        self.frozen_steps = 0
        # Weight updates the core refused (non-finite or beyond ±weight_limit): W held, ERROR.
        self.weights_refused = 0
        self.weights_refused_reported = 0
        self.adapt_ok = True
        self.watchdog_ref_ns: int | None = None
        self._next_diag_ns = 0
        self.last_result: Any = None

        # Hot path in raw CDR (interface.cdr): message objects cost more than the control law.
        v = self.values
        self.inputs = {T.ODOM_MASTER: OdometryInput.of(v, "master"),
                       T.ODOM_SLAVE: OdometryInput.of(v, "slave")}  # fmt: skip
        self.wrench_flu = v["wrench_convention"] == "enu_flu"
        self.wrench_enc = cdr.WrenchEncoder(v["wrench_frame_id"])
        self.status_enc = cdr.Float64ArrayEncoder(status_dims(len(self.state.weights)))
        self.wrench_pub = qos.create_publisher(self.node, WrenchStamped, T.WRENCH_CMD)
        self.status_pub = qos.create_publisher(self.node, Float64MultiArray, T.CONTROLLER_STATUS)
        self.ref_enc = cdr.Float64ArrayEncoder(STANDOFF_DIMS)
        self.ref_pub = qos.create_publisher(self.node, Float64MultiArray, T.STANDOFF_REF)
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        # Realtime: each sample's outputs held to a steady phase of the samples (ros/pacing.py), so
        # the command's period is a timer's, not the two hops' before the pair is in.
        hold_ns = seconds_to_ns(v["command_hold"])
        self.pacer = CommandPacer(SampleDeadline(v["rtf"], hold_ns)) if hold_ns > 0 else None
        # AUV-M over the link node (core/link.py) unless the controller has its odometry and model;
        # the link node then checks AUV-M's frames and convention in the controller's place.
        self.link = LinkDecoder() if needs_channel(self.config) else None
        if self.link is not None:
            qos.create_subscription(self.node, Float64MultiArray, T.MASTER_LINK, self._on_link)
        else:
            qos.create_subscription(self.node, Odometry, T.ODOM_MASTER, self._on_master)
        # Newest stamp per input actually read, so a stale message names the topic that went quiet.
        self.latest_ns = {T.MASTER_LINK if self.link is not None else T.ODOM_MASTER: -1, T.ODOM_SLAVE: -1}
        qos.create_subscription(self.node, Odometry, T.ODOM_SLAVE, self._on_slave)
        self.offset_pub = qos.create_publisher(self.node, PoseStamped, T.SYNC_OFFSET)
        qos.create_subscription(self.node, PoseStamped, T.SYNC_OFFSET, self._on_offset, raw=False)
        rate = float(self.values["watchdog_rate"])
        self.node.create_timer(1.0 / rate, self._watchdog, clock=self.node.get_clock())
        self.node.create_service(SetBool, "~/enable", self._on_enable)
        self.node.create_service(Trigger, "~/reset", self._on_reset)
        if self.values["autostart"]:
            self.node.trigger_configure()
            self.node.trigger_activate()

    # -- lifecycle (rclpy.lifecycle) and the services ------------------------------------------

    @property
    def commanding(self) -> bool:
        return self.active and self.enabled

    def on_configure(self) -> TransitionCallbackReturn:
        self.configured = True
        self.node.get_logger().info("configured")
        return SUCCESS

    def on_activate(self) -> TransitionCallbackReturn:
        self.active = True
        self._resume("activated")
        return SUCCESS

    def on_deactivate(self) -> TransitionCallbackReturn:
        self._suspend("deactivated")
        self.active = False
        return SUCCESS

    def on_cleanup(self) -> TransitionCallbackReturn:
        """Back to the state after startup: the weights, the funnel, the standoff as configured."""
        if self.commanding:
            self._suspend("cleaned up")
        self.active = self.configured = False
        self.state = self.ctrl.initial_state()
        self.standoff.reset()
        self.t0_ns, self.last_step_ns, self.funnel_t0 = None, -1, 0.0
        self.pairer = StampPairer(PENDING_MAX)
        return SUCCESS

    def on_shutdown(self, from_state: str) -> TransitionCallbackReturn:
        if self.commanding:
            self._suspend("shut down")
        self.active = False
        self.finished = 0  # finalized: the node has nothing left to do
        return SUCCESS

    def _suspend(self, why: str) -> None:
        """Stop commanding: one explicit zero wrench, stamped now."""
        if self.commanding:
            now = self.node.get_clock().now().nanoseconds
            zero = [(self.wrench_pub, self.wrench_enc.encode(now, self._body(ZERO5)), T.WRENCH_CMD)]
            if self.pacer is not None:  # nothing held goes out after the zero wrench
                self.pacer.drop(then=lambda: self._send(zero))
            else:
                self._send(zero)
            self.suspended_why = why
            self._diagnose(now, force=True)
        self.node.get_logger().info(f"{why}: zero wrench, no command until resumed")

    def _resume(self, why: str) -> None:
        if not self.commanding:
            return
        if self.t0_ns is not None:  # it commanded before: restart the funnel and the standoff
            self.resumes += 1
            self.pending_restart = True
            self._diagnose(self.node.get_clock().now().nanoseconds, force=True)
        self.pairer = StampPairer(PENDING_MAX)
        self.watchdog_ref_ns = None
        self.latest_ns = dict.fromkeys(self.latest_ns, -1)
        self.stale = False
        self.node.get_logger().info(f"{why}: commanding")

    def _on_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        if bool(req.data) == self.enabled:
            resp.success, resp.message = True, f"already {'enabled' if self.enabled else 'disabled'}"
            return resp
        if req.data:
            self.enabled = True
            self._resume("enabled")
        else:
            self._suspend("disabled")
            self.enabled = False
        state = self.node._state_machine.current_state[1]
        resp.success = True
        resp.message = f"{'enabled' if self.enabled else 'disabled'} (lifecycle state {state})"
        return resp

    def _on_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        if not self.configured:
            resp.success, resp.message = False, "not configured: nothing to reset"
            return resp
        self.pending_reset = True
        resp.success = True
        resp.message = f"weights back to W0 {list(self.ctrl.initial_state().weights)} at the next sample"
        return resp

    # -- runtime parameters --------------------------------------------------------------------

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        own = False
        for p in params:
            if p.name == "use_sim_time" or p.name.startswith(qos.OVERRIDES_PREFIX):
                continue  # rclpy's own (the QoS ones are read-only, declared at startup)
            own = True
            spec = self.specs.get(p.name)
            if spec is None:
                return SetParametersResult(
                    successful=False, reason=f"{p.name}: not a parameter of {NODE_NAME}"
                )
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f"{p.name}: read-only")
            try:
                candidate[p.name] = spec.check(p.value)
            except AuvSyncError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if not own:
            # Nothing of the controller's changed: rebuilding its config would give the one it
            # runs. rclpy calls this for each QoS override declared at startup (10 endpoints x
            # 3-4 policies), where the rebuilds were a fifth of the node's start-up CPU.
            return SetParametersResult(successful=True)
        try:
            sc = P.controller_config(candidate)
        except AuvSyncError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        goal = tuple(candidate["offset"])
        if goal != tuple(self.values["offset"]):
            at = self.last_step_ns + seconds_to_ns(GOAL_LEAD_S) if self.last_step_ns >= 0 else 0
            self.standoff.add_goal(goal, at)
            self.offset_pub.publish(pose_of_offset(PoseStamped(), goal, T.FRAME_MASTER, at))
            self.stats.published[T.SYNC_OFFSET] += 1
        self.values = candidate
        self.timeout_ns = seconds_to_ns(candidate["state_timeout"])
        # Applied by the next step, never in the middle of one.
        self.pending_gains = sc
        return SetParametersResult(successful=True)

    def _on_offset(self, msg: PoseStamped) -> None:
        """A standoff goal on ``auv_s/sync/offset`` (one line and kept running if refused)."""
        self.stats.received[T.SYNC_OFFSET] += 1
        goal, at, problem = offset_of_pose(msg, T.FRAME_MASTER)
        problem = problem or offset_problem(goal, self.config.standoff.min_distance)
        if problem is not None:
            self.goals_refused += 1
            self.stats.rejected[T.SYNC_OFFSET] += 1
            self.node.get_logger().warning(f"refused {T.SYNC_OFFSET}: offset: {problem}")
            return
        self.standoff.add_goal(goal, at)

    # -- states --------------------------------------------------------------------------------

    def _on_master(self, data: bytes) -> None:
        self._on_state(T.ODOM_MASTER, data)

    def _on_slave(self, data: bytes) -> None:
        self._on_state(T.ODOM_SLAVE, data)

    def _on_link(self, data: bytes) -> None:
        """AUV-M as the link gives it: paired as the master's state, the estimate riding after it."""
        self.stats.received[T.MASTER_LINK] += 1
        assert self.link is not None
        try:
            m = self.link.decode(data)
            check_state(m.x, "master state")
        except (ValueError, AuvSyncError) as exc:
            self.stats.rejected[T.MASTER_LINK] += 1
            self.node.get_logger().warning(f"refused {T.MASTER_LINK}: {exc}", throttle_duration_sec=1.0)
            return
        if m.ns <= self.last_step_ns:
            return
        self.latest_ns[T.MASTER_LINK] = max(self.latest_ns[T.MASTER_LINK], m.ns)
        if not self.commanding:
            return
        pair = self.pairer.add(T.ODOM_MASTER, m.ns, m.x + (m.accel or ()))
        if pair is not None:
            self._step(m.ns, *pair)

    def _on_state(self, topic: str, data: bytes) -> None:
        self.stats.received[topic] += 1
        ns, pose, twist, problem = self.inputs[topic].read(data)
        if problem is not None:
            self.stats.refuse(self.node, topic, ns, problem)
            return
        if ns <= self.last_step_ns:
            return  # a repeat or an old sample: already used
        x = pose_twist_to_state(pose, twist, self.unwrap[topic])
        self.latest_ns[topic] = max(self.latest_ns[topic], ns)
        if not self.commanding:
            return
        pair = self.pairer.add(topic, ns, x)
        if pair is not None:
            self._step(ns, *pair)

    def _step(self, ns: int, xm: tuple[float, ...], xs: tuple[float, ...]) -> None:
        if self.pending_gains is not None:
            self.config, self.pending_gains = self.pending_gains, None
            self.ctrl = make_controller(self.name, self.config)
        if self.t0_ns is None:
            self.t0_ns = ns
        k, rem = divmod(ns - self.t0_ns, self.dt_ns)
        # t_k = k dt exactly as simulate() computes it, so rho(t) is bit-identical.
        t = k * self.dt if rem == 0 else (ns - self.t0_ns) / NS_PER_S
        if self.pending_restart:  # resumed: the funnel from rho0 now, the standoff from here
            self.pending_restart = False
            self.funnel_t0 = t
            self.standoff.restart()
        if self.pending_reset:
            self.pending_reset = False
            self.state = self.ctrl.initial_state()
        was_stale = self.stale
        if was_stale:
            self.stale = False
            self._diagnose(ns, force=True)
        adapt = self.adapt_ok
        used = self.state.weights  # published: the weights of this sample, as Trajectory.weights[k]
        acc = xm[10:] or None  # the link's estimate of AUV-M's acceleration (measured knowledge)
        self.standoff.apply_due(ns, t)
        ref = self.standoff.reference(t, xm[:10], xs)  # None unless engaged: the paper's step
        tf = t - self.funnel_t0 if self.resumes else t  # the funnel's time (rho(t) of the law)
        res = self.ctrl.step(tf, xm[:10], xs, self.state, adapt=adapt, master_accel=acc, ref=ref)
        if not adapt:
            self.frozen_steps += 1
        if res.weights_rejected:
            self.weights_refused += 1
        self.adapt_ok = True
        self.state = res.state
        self.last_step_ns = ns
        self.last_result = res
        out = [(self.wrench_pub, self.wrench_enc.encode(ns, self._body(res.wrench)), T.WRENCH_CMD)]
        status = (
            self.status_enc.encode(
                [
                    t,
                    *res.s,
                    *res.rho,
                    *res.S,
                    *res.tau,
                    *res.wrench,
                    res.cost,
                    res.critic,
                    res.hjb,
                    float(res.guard),
                    float(res.saturated),
                    float(adapt and not res.weights_rejected),
                    *used,
                ]
            )
        )
        out.append((self.status_pub, status, T.CONTROLLER_STATUS))
        if ref is not None:
            out.append((self.ref_pub, self.ref_enc.encode([t, *ref]), T.STANDOFF_REF))
        if self.pacer is not None:
            self.pacer.submit(ns, lambda: self._send(out))
        else:
            self._send(out)
        if res.weights_rejected and self.weights_refused == 1:
            self._diagnose(ns, force=True)  # the first refusal is reported at once
        elif ns >= self._next_diag_ns:
            self._diagnose(ns)

    def _send(self, out: Sequence[tuple[Any, bytes, str]]) -> None:
        """A sample's outputs, the command first (now, or from the pacer's thread at its deadline)."""
        for pub, data, topic in out:
            pub.publish(data)
            self.stats.published[topic] += 1

    def _body(self, wrench: Sequence[float]) -> tuple[float, ...]:
        ft = wrench_to_force_torque(wrench)
        return swap_force_torque(ft) if self.wrench_flu else ft

    # -- watchdog ------------------------------------------------------------------------------

    def _watchdog(self) -> None:
        if not self.commanding:
            return  # no command while inactive or disabled (one zero wrench was sent)
        now = self.node.get_clock().now().nanoseconds
        if self.watchdog_ref_ns is None:
            self.watchdog_ref_ns = now
        oldest = min(self.latest_ns.values())
        if oldest < 0:
            age = now - self.watchdog_ref_ns
            reason = "no state received"
        else:
            age = now - oldest
            which = [t for t, v in self.latest_ns.items() if v == oldest]
            reason = f"{', '.join(which)} is {age * 1e-9:.3f} s old"
        if age <= self.timeout_ns:
            return
        became_stale = not self.stale
        if became_stale:
            self.stale_events += 1
            self.node.get_logger().error(f"input stale ({reason}): zero wrench, adaptation frozen")
        self.stale = True
        self.stale_reason = reason
        self.adapt_ok = False
        self.wrench_pub.publish(self.wrench_enc.encode(now, self._body(ZERO5)))
        self.stats.published[T.WRENCH_CMD] += 1
        # ERROR at once on the transition, then at the normal 1 Hz.
        self._diagnose(now, force=became_stale)

    def _diagnose(self, ns: int, force: bool = False) -> None:
        if not force and ns < self._next_diag_ns:
            return
        self._next_diag_ns = (ns // NS_PER_S + 1) * NS_PER_S
        if self.stale:
            level, message = D.ERROR, f"stale input ({self.stale_reason}): zero wrench, adaptation frozen"
        elif not self.commanding:
            level, message = D.OK, f"{self.suspended_why}: no command"
        else:
            level, message = D.OK, "running"
        rejected = sum(self.stats.rejected.values())
        if rejected and not self.stale:
            level, message = D.WARN, f"{rejected} state(s) refused"
        refused = self.weights_refused - self.weights_refused_reported
        self.weights_refused_reported = self.weights_refused
        if refused and not self.stale:
            level = D.ERROR
            message = f"{refused} weight update(s) refused (non-finite or beyond ±weight_limit): weights held"
        res = self.last_result
        values: dict[str, str] = {
            "t": f"{ns * 1e-9:.6f}",
            "rejected_states": str(rejected),
            "stale_events": str(self.stale_events),
            "frozen_steps": str(self.frozen_steps),
            "weight_updates_refused": str(self.weights_refused),
            "offset_goal": str(list(self.standoff.override or self.standoff.offset)),
            "lifecycle": self.node._state_machine.current_state[1],
            "enabled": str(self.enabled),
            "offset_goals_refused": str(self.goals_refused),
        }
        if res is not None:
            values["saturated"] = str(bool(res.saturated))
            values["guard"] = str(bool(res.guard))
            values["hjb"] = f"{res.hjb:.6g}"
        self.diagnostics.publish(ns, [D.status(self.node, "inputs", self.name, level, message, values)])

    def close(self) -> None:
        """Add the fail-safe counters to the stats line."""
        self.stats.extra["stale_events"] = self.stale_events
        self.stats.extra["frozen_steps"] = self.frozen_steps
        self.stats.extra["weight_updates_refused"] = self.weights_refused
        self.stats.extra["weights"] = list(self.state.weights)
        self.stats.extra["lifecycle"] = self.node._state_machine.current_state[1]
        self.stats.extra["resumes"] = self.resumes
        if self.pacer is not None:
            self.pacer.close()
            self.stats.extra["paced"] = {"sent": self.pacer.sent, "late": self.pacer.late,
                                         "dropped": self.pacer.dropped,
                                         "ready_after_earliest_ms": self.pacer.lag.summary_ms()}  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``controller`` (``ros2 run auv_sync_ros controller``)."""
    return run_node(NODE_NAME, ControllerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
