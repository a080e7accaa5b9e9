"""The launcher: start, watch and stop the whole ROS 2 graph.

:mod:`~auv_sync_ros.launch.process` (spawn, priorities, stop), :mod:`~auv_sync_ros.launch.probe`
(readiness, the launcher's own node), :mod:`~auv_sync_ros.launch.graph` (the graph of a mission).
"""

from auv_sync_ros.launch.graph import Graph, Progress, running
from auv_sync_ros.launch.process import NodeProcess

__all__ = ["Graph", "NodeProcess", "Progress", "running"]
