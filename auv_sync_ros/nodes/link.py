"""``link`` node: the acoustic link between AUV-M's odometry and the controller (``core/link.py``).

For each state on ``/auv_m/odom`` stamped t_k it calls ``core.link.MasterChannel.step(k, x)`` (the
very call of the offline ``simulate()``) and publishes on ``/auv_s/master_link``, stamped t_k,
what the controller is given of AUV-M: the held or predicted state, the acceleration estimate
under ``master_knowledge: measured``, the age of the delivered state and the packet counts
(``interface/link.py``). One message per master state, so the controller still gets one master
state per sample and lockstep is unchanged (the link runs ahead with the master).

Refused inputs (non-finite, non-unit quaternion, off the sample grid) are counted and never reach
the channel. ``/diagnostics`` at 1 Hz of ROS time: received, lost, loss ratio, age.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from auv_sync_ros.core import Scenario
from auv_sync_ros.core.link import MasterChannel
from auv_sync_ros.interface import topics as T
from auv_sync_ros.interface.link import LinkEncoder
from auv_sync_ros.ros import diagnostics as D
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.conversions import (
    NS_PER_S,
    OdometryInput,
    YawUnwrapper,
    pose_twist_to_state,
    seconds_to_ns,
)
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = T.LINK


class LinkNode:
    """The link's logic bound to an rclpy node (see the module docstring)."""

    def __init__(self) -> None:
        self.node = Node(NODE_NAME)
        self.stats = Stats(NODE_NAME)
        self.stats.node = self.node.get_name()
        values = P.declare(self.node, P.link_specs(Scenario()))
        self.channel = MasterChannel.for_config(P.link_config(values))
        self.dt_ns = seconds_to_ns(values["dt"])
        self.unwrap = YawUnwrapper()
        self.last_k = -1
        self.last_age = 0.0
        self._next_diag_ns = 0
        self.enc = LinkEncoder()
        # AUV-M's frames and axes are checked here, in the controller's place (same parameters).
        self.input = OdometryInput.of(values, "master")
        self.pub = qos.create_publisher(self.node, Float64MultiArray, T.MASTER_LINK)
        self.diagnostics = D.DiagnosticsPublisher(self.node, self.stats.published)
        qos.create_subscription(self.node, Odometry, T.ODOM_MASTER, self._on_master)

    def _on_master(self, data: bytes) -> None:
        self.stats.received[T.ODOM_MASTER] += 1
        ns, pose, twist, problem = self.input.read(data)
        k, rem = divmod(ns, self.dt_ns)
        if problem is None and rem:
            problem = f"stamp not a multiple of dt ({rem} ns off)"
        if problem is not None:
            self.stats.refuse(self.node, T.ODOM_MASTER, ns, problem)
            return
        if k <= self.last_k:
            return  # a repeat: the channel has stepped on this sample
        self.last_k = k
        out = self.channel.step(k, pose_twist_to_state(pose, twist, self.unwrap))
        self.last_age = out.age
        ch = self.channel
        self.pub.publish(self.enc.encode(ns, out.x, out.accel, out.fresh, out.age, ch.received, ch.lost))
        self.stats.published[T.MASTER_LINK] += 1
        if ns >= self._next_diag_ns:
            self._diagnose(ns)

    def _diagnose(self, ns: int) -> None:
        self._next_diag_ns = (ns // NS_PER_S + 1) * NS_PER_S
        ch = self.channel
        sent = ch.received + ch.lost
        refused = sum(self.stats.rejected.values())
        level, message = (D.WARN, f"{refused} state(s) refused") if refused else (D.OK, "running")
        values = {
            "t": f"{ns * 1e-9:.6f}",
            "received": str(ch.received),
            "lost": str(ch.lost),
            "loss_ratio": f"{ch.lost / sent:.3f}" if sent else "0",
            "age_s": f"{self.last_age:.3f}",
        }
        self.diagnostics.publish(ns, [D.status(self.node, "acoustic link", "link", level, message, values)])

    def close(self) -> None:
        """Add the packet counts to the stats line."""
        self.stats.extra["link_received"] = self.channel.received
        self.stats.extra["link_lost"] = self.channel.lost


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``link`` (``ros2 run auv_sync_ros link``)."""
    return run_node(NODE_NAME, LinkNode, argv)


if __name__ == "__main__":
    sys.exit(main())
