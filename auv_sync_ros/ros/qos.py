"""QoS of every endpoint: the single place that fixes reliability, durability and depth.

Which topic uses which profile is a column of the topic table (:data:`auv_sync_ros.interface.topics.TOPICS`);
nodes create their endpoints with :func:`create_publisher` and :func:`create_subscription`, which
also declare the standard ``qos_overrides.<topic>.publisher|subscription.<policy>`` parameters
(rclpy ``QoSOverridingOptions``; policies :data:`OVERRIDABLE`) and check what they are given.
The compatibility with outside QoS, as measured, is the table of ``docs/ros-interface.md``.

Why these choices
-----------------
* Every publisher is RELIABLE, VOLATILE (what ``rclpy``'s default profile asks for): a
  default-QoS subscriber (``ros2 topic echo``, a rosbag2 recorder, robot_localization) matches it,
  and so does a best-effort one. A transient-local reader does not (it asks for more than is
  offered).
* Every subscription is BEST_EFFORT, VOLATILE (REP-2003, the sensor-data rule): it matches a
  publisher of any reliability, so states, commands and ``/clock`` from the default QoS, the
  sensor-data QoS (``qos_profile_sensor_data``) or the clock QoS (``ros2 bag play --clock``:
  best effort, keep last 1) all get in, and bad messages reach the fault handling.
* In the lockstep graph the launcher starts, every subscription is made RELIABLE through the same
  ``qos_overrides`` parameters (:func:`graph_overrides`): zero loss. In realtime they stay best
  effort: a sensor driver's ``qos_profile_sensor_data`` publisher still reaches the nodes.
  Durability is not needed for lockstep's zero loss: each node reports ready only once its
  writers have matched their readers (``Readiness``), and nothing is published before the clock
  is unpaused, after every node is ready, so no sample is ever sent before its reader exists.
* KEEP_LAST with a deep history (:data:`HISTORY_DEPTH` samples, 100 s at 100 Hz) instead of
  KEEP_ALL: a stalled reader can never block a publisher (which would stall the simulation), and
  any reader that keeps within 100 s of sim time of the writer loses nothing (why not shallower:
  docs/performance.md, "History depth"). The depth costs no compatibility (it is not matched).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import InvalidQosOverridesError, QoSOverridingOptions
from rclpy.subscription import Subscription

from auv_sync_ros.errors import ParameterError
from auv_sync_ros.interface import topics

HISTORY_DEPTH = 10000
"""Writer and reader history of the 100 Hz topics (samples)."""

DEPTHS: dict[str, int] = {
    "CLOCK_QOS": HISTORY_DEPTH,
    "STATE_QOS": HISTORY_DEPTH,
    "COMMAND_QOS": HISTORY_DEPTH,
    "STATUS_QOS": HISTORY_DEPTH,
    "DIAGNOSTICS_QOS": 100,  # about 1 Hz per publisher
}
"""History depth of each named profile (the table's ``qos`` column)."""

OVERRIDABLE = (QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH, QoSPolicyKind.RELIABILITY,
               QoSPolicyKind.DURABILITY)  # fmt: skip
"""Policies every endpoint declares a ``qos_overrides`` parameter for (rclpy's defaults + durability)."""

OVERRIDES_PREFIX = "qos_overrides."


def _profile(depth: int, reliability: ReliabilityPolicy) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)  # fmt: skip


def qos_for(topic: str) -> QoSProfile:
    """A new copy of the profile every publisher of ``topic`` offers (KeyError outside the table).

    Reliable, volatile. A copy: rclpy applies the overrides to the profile object it is given.
    """
    return _profile(DEPTHS[topics.TOPICS[topic].qos], ReliabilityPolicy.RELIABLE)


def subscription_qos_for(topic: str) -> QoSProfile:
    """A new copy of the profile our subscriptions of ``topic`` request: best effort, volatile."""
    return _profile(DEPTHS[topics.TOPICS[topic].qos], ReliabilityPolicy.BEST_EFFORT)


def reader_qos_for(topic: str) -> QoSProfile:
    """What a reader that must not lose a sample requests (the recorder, a test's tap): reliable,
    volatile, the topic's depth; it matches every publisher of the graph."""
    return qos_for(topic)


def override_name(resolved_topic: str, entity: str, policy: str) -> str:
    """``qos_overrides.<resolved topic>.<publisher|subscription>.<policy>``."""
    return f"{OVERRIDES_PREFIX}{resolved_topic}.{entity}.{policy}"


def _check(entity: str, topic: str) -> Callable[[QoSProfile], Any]:
    from rcl_interfaces.msg import SetParametersResult

    def check(q: QoSProfile) -> SetParametersResult:
        if q.history == HistoryPolicy.KEEP_LAST and q.depth < 1:
            return SetParametersResult(
                successful=False,
                reason=f"{override_name(topic, entity, 'depth')}: must be >= 1 with history keep_last, "
                f"got {q.depth}",
            )
        return SetParametersResult(successful=True)

    return check


def _create(node: Node, entity: str, topic: str, make: Callable[[QoSOverridingOptions], Any]) -> Any:
    resolved = node.resolve_topic_name(topics.rel(topic))
    options = QoSOverridingOptions(OVERRIDABLE, callback=_check(entity, resolved))
    try:
        with warnings.catch_warnings():
            # rclpy warns about depth 0 with keep_last; _check refuses it with the key's name.
            warnings.filterwarnings("ignore", message="A zero depth with KEEP_LAST")
            return make(options)
    except InvalidQosOverridesError as exc:
        key, _, why = str(exc).split("are not valid: ", 1)[-1].partition(": ")
        raise ParameterError(key, why) from None
    except RuntimeError as exc:  # rclpy: "Unexpected QoS override for policy `x`: `y`"
        text = str(exc)
        if "QoS override" not in text:
            raise
        policy = text.split("`")[1] if "`" in text else "?"
        raise ParameterError(override_name(resolved, entity, policy),
                             f"not a {policy} policy ({text.split(': ', 1)[-1]})") from None
    except InvalidParameterTypeException as exc:
        # rclpy's message ends with ": <parameter name>".
        name = str(exc).rsplit(": ", 1)[-1] if ": " in str(exc) else override_name(resolved, entity, "?")
        raise ParameterError(name, "wrong type: history, reliability and durability are strings "
                             "(keep_last, reliable, volatile, ...), depth an integer") from None


def create_publisher(node: Node, msg_type: Any, topic: str) -> Publisher:
    """The publisher of table topic ``topic`` (its relative name, its profile, its overrides)."""
    return _create(node, "publisher", topic, lambda o: node.create_publisher(
        msg_type, topics.rel(topic), qos_for(topic), qos_overriding_options=o))  # fmt: skip


def create_subscription(node: Node, msg_type: Any, topic: str, callback: Callable[[Any], None],
                        *, raw: bool = True) -> Subscription:  # fmt: skip
    """The subscription of table topic ``topic`` (relative name, best effort unless overridden)."""
    return _create(node, "subscription", topic, lambda o: node.create_subscription(
        msg_type, topics.rel(topic), callback, subscription_qos_for(topic), qos_overriding_options=o,
        raw=raw))  # fmt: skip


def unused_overrides(node: Node) -> list[str]:
    """The ``qos_overrides.*`` parameters given to ``node`` that no endpoint of it declared.

    A typo in a topic name, a topic the node does not have, or a policy that is not overridable
    (:data:`OVERRIDABLE`): rclpy ignores those silently; the nodes WARN naming each.
    """
    given: Iterable[str] = getattr(node, "_parameter_overrides", {})
    return sorted(k for k in given if k.startswith(OVERRIDES_PREFIX) and not node.has_parameter(k))


CLOCK_VIA_TIME_SOURCE = ("controller", "monitor")
"""Nodes that read ``/clock`` only through rclpy's time source (``use_sim_time``): it creates its
subscription without QoS overriding options, so an override for it would be ignored (with a WARN);
the plants pace on a ``/clock`` subscription of their own."""


def graph_overrides(node: str, namespace: str, lockstep: bool, *, graph: Iterable[str] | None = None,
                    durability: str | None = None) -> dict[str, str]:  # fmt: skip
    """The ``qos_overrides`` the launcher gives ``node`` in a graph of ``graph`` nodes (default: the
    nominal graph, the table's readers without link, allocator or estimator node): in lockstep every
    subscription the table names for it RELIABLE (zero loss); in realtime none, so the subscriptions
    keep their best-effort default and match an outside sensor-data publisher (the recorder reads
    reliable by itself); ``durability`` also sets every endpoint's (the bench's old profile)."""
    optional = {topics.LINK, topics.ALLOCATOR, *topics.ESTIMATORS.values()}
    members = set(topics.NODES) - optional if graph is None else set(graph) | {node}
    out: dict[str, str] = {}
    for t in topics.TOPICS.values():
        name = topics.in_namespace(t.name, namespace)
        if t.name == topics.CLOCK and node in CLOCK_VIA_TIME_SOURCE:
            continue
        if lockstep and node in topics.graph_readers(t, members, lockstep):
            out[override_name(name, "subscription", "reliability")] = "reliable"
            if durability:
                out[override_name(name, "subscription", "durability")] = durability
        if durability and node in t.publishers:
            out[override_name(name, "publisher", "durability")] = durability
    return out


PROFILES: dict[str, QoSProfile] = {
    name: _profile(depth, ReliabilityPolicy.RELIABLE) for name, depth in DEPTHS.items()
}
"""The named publisher profiles (for reading; :func:`qos_for` hands out copies)."""

QOS_BY_TOPIC: dict[str, QoSProfile] = {name: PROFILES[t.qos] for name, t in topics.TOPICS.items()}
"""The profile every publisher of a topic offers (for reading; the bag tools)."""

PROFILE_NAMES: dict[str, str] = {name: t.qos for name, t in topics.TOPICS.items()}
"""Name of each topic's profile (a view of the topic table, kept for the bag tools)."""
