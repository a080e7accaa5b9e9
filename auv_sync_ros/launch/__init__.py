"""The launcher: start, watch and stop the whole ROS 2 graph (see :mod:`auv_sync_ros.launch.graph`)."""

from auv_sync_ros.launch.graph import Graph, NodeProcess, Progress, running

__all__ = ["Graph", "NodeProcess", "Progress", "running"]
