"""`auv-sync ctl`: operate a running graph's controller (ros2cli is not on PyPI).

Joins the graph's loopback DDS domain (``--domain-id``, printed by ``auv-sync launch``; default
``$ROS_DOMAIN_ID``), calls one service of the controller in ``--namespace`` (or, for ``stuck`` and
``out_of_service``, sets that runtime-failure parameter of the allocator) and prints one line:
the answer and the round-trip time of the call. Exit 2 with one line on bad input, a transition
that is not allowed, a refused value, or when no controller answers within ``--timeout``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

from auv_sync_ros.errors import AuvSyncError, ConfigError

NAME = "ctl"
HELP = ("operate a running graph's controller: offset, lifecycle transitions, enable, reset, state; "
        "fail thrusters at the allocator: stuck, out_of_service")

TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")
THRUSTER_VERBS = ("stuck", "out_of_service")
VERBS = ("offset", *TRANSITIONS, "enable", "reset", "state", *THRUSTER_VERBS)
_VERB_ARGS = {"offset": "X Y Z PSI", "enable": "true|false", "stuck": "'THRUSTER:N, ...'",
              "out_of_service": "'THRUSTER, ...'"}  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--namespace", default="", metavar="NS",
                        help="the graph's namespace (launch --namespace)")
    parser.add_argument("--domain-id", type=int, metavar="N",
                        help="the graph's ROS_DOMAIN_ID (auv-sync launch prints it; default: $ROS_DOMAIN_ID)")
    parser.add_argument("--timeout", type=float, default=5.0, metavar="S",
                        help="give up if no controller answers within S seconds (default 5)")
    parser.add_argument("--network", action="store_true", help="DDS beyond loopback (as launch --network)")
    parser.add_argument("verb", metavar="VERB", help=f"one of {', '.join(VERBS)} "
                        "(offset X Y Z PSI: standoff in AUV-M's heading frame, m and rad; enable true|false; "
                        "stuck 'lat_bow:10, ...' / out_of_service '1, ...': the allocator's failed "
                        "thrusters, '' for none)")
    parser.add_argument("values", nargs="*", metavar="ARG", help="the verb's arguments")


def _parse(args: argparse.Namespace) -> tuple[str, Any]:
    """The verb and its checked argument (ConfigError naming the problem)."""
    verb, values = args.verb, list(args.values)
    if verb not in VERBS:
        raise ConfigError("ctl", f"unknown verb {verb!r} (one of {', '.join(VERBS)})")
    want = {"offset": 4, "enable": 1, "stuck": 1, "out_of_service": 1}.get(verb, 0)
    if len(values) != want:
        usage = f"ctl {verb} {_VERB_ARGS[verb]}" if verb in _VERB_ARGS else f"ctl {verb}"
        raise ConfigError("ctl", f"{verb} takes {want} argument(s), got {len(values)} (usage: {usage})")
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise ConfigError("--timeout", f"must be > 0 s, got {args.timeout}")
    if verb == "offset":
        try:
            off = [float(v) for v in values]
        except ValueError:
            raise ConfigError("offset", f"X Y Z PSI must be numbers, got {' '.join(values)}") from None
        if not all(math.isfinite(v) for v in off):
            raise ConfigError("offset", f"must be finite, got {off}")
        return verb, off
    if verb == "enable":
        flag = values[0].lower()
        if flag not in ("true", "false"):
            raise ConfigError("enable", f"must be true or false, got {values[0]!r}")
        return verb, flag == "true"
    if verb in THRUSTER_VERBS:
        return verb, values[0]  # checked by the allocator against its layout
    return verb, None


def _domain(args: argparse.Namespace) -> int:
    d = args.domain_id
    if d is None:
        env = os.environ.get("ROS_DOMAIN_ID", "")
        if not env.isdigit():
            raise ConfigError("--domain-id", "not given and $ROS_DOMAIN_ID unset (auv-sync launch prints the "
                              "graph's domain)")  # fmt: skip
        d = int(env)
    if not 0 <= d <= 232:
        raise ConfigError("--domain-id", f"must be in [0, 232], got {d}")
    return d


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.interface import topics as T

    verb, value = _parse(args)
    domain = _domain(args)
    try:
        ns = T.check_namespace(args.namespace)
    except ValueError as exc:
        raise ConfigError("--namespace", str(exc)) from None
    from auv_sync_ros.ros import dds

    env = dds.graph_env(domain, network=args.network)  # the graph's DDS settings, before rclpy exists
    os.environ.clear()
    os.environ.update(env)
    line = _call(ns, domain, verb, value, float(args.timeout))
    print(line)
    return 0


def _call(ns: str, domain: int, verb: str, value: Any, timeout: float) -> str:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"auv_sync_ctl_{os.getpid()}")
    try:
        if verb in THRUSTER_VERBS:
            return _Ctl(node, f"{ns}/allocator", domain, timeout).thrusters(verb, value)
        return _Ctl(node, f"{ns}/controller", domain, timeout).call(verb, value)
    finally:
        node.destroy_node()
        rclpy.shutdown()


class _Ctl:
    """One service call to the controller, waited for within the timeout."""

    def __init__(self, node: Any, base: str, domain: int, timeout: float) -> None:
        self.node, self.base, self.domain, self.timeout = node, base, domain, timeout
        self.deadline = time.monotonic() + timeout

    def _request(self, srv_type: Any, name: str, req: Any) -> tuple[Any, float]:
        import rclpy

        client = self.node.create_client(srv_type, f"{self.base}/{name}")
        if not client.wait_for_service(timeout_sec=max(0.0, self.deadline - time.monotonic())):
            who = self.base.rsplit("/", 1)[-1]
            raise AuvSyncError(f"no {who} answers on {self.base}/{name} within {self.timeout:g} s "
                               f"(domain {self.domain}; is the graph running, in this namespace?)")
        t0 = time.perf_counter()
        future = client.call_async(req)
        left = max(0.0, self.deadline - time.monotonic())
        rclpy.spin_until_future_complete(self.node, future, timeout_sec=left)
        rtt = time.perf_counter() - t0
        if not future.done() or future.result() is None:
            raise AuvSyncError(f"{self.base}/{name}: no answer within {self.timeout:g} s")
        return future.result(), rtt

    def _state(self) -> tuple[str, float]:
        from lifecycle_msgs.srv import GetState

        resp, rtt = self._request(GetState, "get_state", GetState.Request())
        return resp.current_state.label, rtt

    def call(self, verb: str, value: Any) -> str:
        if verb == "state":
            label, rtt = self._state()
            return f"controller: {label} ({rtt * 1e3:.1f} ms)"
        if verb in TRANSITIONS:
            from lifecycle_msgs.srv import ChangeState

            req = ChangeState.Request()
            req.transition.label = verb
            resp, rtt = self._request(ChangeState, "change_state", req)
            if resp.success and verb == "shutdown":
                return f"controller: shutdown -> finalized ({rtt * 1e3:.1f} ms)"  # and the node exits
            label, _ = self._state()
            if not resp.success:
                raise AuvSyncError(f"controller: transition {verb} not allowed from {label}")
            return f"controller: {verb} -> {label} ({rtt * 1e3:.1f} ms)"
        if verb == "enable":
            from std_srvs.srv import SetBool

            resp, rtt = self._request(SetBool, "enable", SetBool.Request(data=bool(value)))
        elif verb == "reset":
            from std_srvs.srv import Trigger

            resp, rtt = self._request(Trigger, "reset", Trigger.Request())
        else:
            return self._offset(value)
        if not resp.success:
            raise AuvSyncError(f"controller: {verb}: {resp.message}")
        return f"controller: {resp.message} ({rtt * 1e3:.1f} ms)"

    def _offset(self, off: list[float]) -> str:
        """The ``offset`` parameter (validated by the node; it announces the goal to the monitor)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=off)
        req = SetParameters.Request(parameters=[Parameter(name="offset", value=pv)])
        resp, rtt = self._request(SetParameters, "set_parameters", req)
        result = resp.results[0] if resp.results else None
        if result is None or not result.successful:
            raise AuvSyncError(f"controller refused: {result.reason if result else 'no result'}")
        return (f"controller: offset {off} accepted, applied 0.5 s of ROS time after its last step "
                f"({rtt * 1e3:.1f} ms)")

    def thrusters(self, name: str, text: str) -> str:
        """Set the allocator's ``stuck`` or ``out_of_service`` (validated by the node against its
        layout; applied from its next command)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
        resp, rtt = self._request(SetParameters, "set_parameters", req)
        result = resp.results[0] if resp.results else None
        if result is None or not result.successful:
            raise AuvSyncError(f"allocator refused: {result.reason if result else 'no result'}")
        return f"allocator: {name} = {text!r} accepted, re-planned from its next command ({rtt * 1e3:.1f} ms)"
