"""``/diagnostics`` for every node: one status builder and one publisher (REP-107 style arrays).

Every node reports on the same topic with the same formatting, so a ``rqt_runtime_monitor`` or an
aggregator sees one convention: ``name`` is ``<node>: <what>``, floats print with 6 significant
digits, the array is stamped with the node's sample time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import ns_to_stamp

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def status(node: Node, what: str, hardware_id: str, level: bytes, message: str,
           values: Mapping[str, Any]) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` named ``<node name>: <what>``; float values as ``%.6g``, others ``str``."""
    st = DiagnosticStatus()
    st.name = f"{node.get_name()}: {what}"
    st.hardware_id = hardware_id
    st.level = level
    st.message = message
    st.values = [
        KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in values.items()
    ]
    return st


class DiagnosticsPublisher:
    """The node's ``diagnostics`` publisher; counts what it sends in the node's stats line."""

    def __init__(self, node: Node, published: Any) -> None:
        self._pub = qos.create_publisher(node, DiagnosticArray, T.DIAGNOSTICS)
        self._published = published

    def publish(self, ns: int, statuses: Sequence[DiagnosticStatus]) -> None:
        """Publish ``statuses`` as one array stamped ``ns`` (ns since the epoch of the node's clock)."""
        arr = DiagnosticArray()
        arr.header.stamp = ns_to_stamp(ns)
        arr.status = list(statuses)
        self._pub.publish(arr)
        self._published[T.DIAGNOSTICS] += 1
