"""``foxglove`` node: the running graph served live to the Foxglove app (``auv-sync launch --foxglove``).

Through the ``foxglove-sdk`` package's WebSocket server (protocol ``foxglove.sdk.v1``, which the app
speaks), bound to ``host`` (127.0.0.1 unless the launcher was given ``--network``) on ``port``. One
channel per topic of the table (:data:`~auv_sync_ros.interface.topics.TOPICS`, the 3-D markers
included), named as the table names it (``/auv_m/odom``: what ``config/foxglove_layout.json`` and
every bag use, whatever the graph's namespace), message encoding ``cdr`` with the ``ros2msg``
schema of its type (the full definition the bags carry, ``bag/msgdefs.full_definition``).

Each topic is read raw (the serialized CDR bytes are forwarded as they are, never decoded) with
the table's best-effort subscription profile: a live view never slows the loop (no
acknowledgements; it is not one of the graph's readers, so nothing waits for it). The log time of
a message is its receive time (wall clock, ns). A leaf: it publishes nothing on DDS.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.node import Node

from auv_sync_ros.bag.msgdefs import full_definition
from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import ParameterError
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import qos
from auv_sync_ros.ros.runtime import Stats, run_node

NODE_NAME = "foxglove"


class FoxgloveNode:
    """Forwards every topic of the table to a foxglove-sdk WebSocket server (module docstring)."""

    def __init__(self) -> None:
        import foxglove

        self.node = Node(NODE_NAME)
        self.stats = Stats(NODE_NAME)
        v = P.declare(self.node, P.foxglove_specs(Scenario()))
        self.channels: dict[str, Any] = {}
        for name, t in T.TOPICS.items():
            schema = foxglove.Schema(name=t.type_name, encoding="ros2msg",
                                     data=full_definition(t.type_name).encode())  # fmt: skip
            self.channels[name] = foxglove.Channel(name, schema=schema, message_encoding="cdr")
        try:
            self.server = foxglove.start_server(name="auv_sync_ros", host=v["host"], port=int(v["port"]))
        except Exception as exc:  # the port taken, a bad host: one line and exit 2 (run_node)
            raise ParameterError("port", f"cannot serve on {v['host']}:{v['port']}: {exc}") from None
        for name, t in T.TOPICS.items():
            qos.create_subscription(self.node, T.message_class(t.type_name), name, self._forward(name))
        self.node.get_logger().info(f"live view on ws://{v['host']}:{self.server.port} ({len(self.channels)} "
                                    "topics; Foxglove: Open connection -> Foxglove WebSocket)")  # fmt: skip

    def _forward(self, topic: str) -> Callable[[bytes], None]:
        channel = self.channels[topic]
        received = self.stats.received

        def on_raw(data: bytes) -> None:
            received[topic] += 1
            channel.log(bytes(data), log_time=time.time_ns())

        return on_raw

    def close(self) -> None:
        self.server.stop()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``foxglove`` (``ros2 run auv_sync_ros foxglove``)."""
    return run_node(NODE_NAME, FoxgloveNode, argv)


if __name__ == "__main__":
    sys.exit(main())
