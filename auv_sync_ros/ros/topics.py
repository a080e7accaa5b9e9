"""Names and types of every topic in the graph: the single table nodes, recorder and analysis share."""

from __future__ import annotations

CLOCK = "/clock"
ODOM_MASTER = "/auv_m/odom"
ODOM_SLAVE = "/auv_s/odom"
WRENCH_CMD = "/auv_s/wrench_cmd"
CONTROLLER_STATUS = "/auv_s/controller/status"
DIAGNOSTICS = "/diagnostics"

# Monitor outputs, each a std_msgs/Float64MultiArray of the 5 DOF (x, y, z, theta, psi).
SYNC_E1 = "/sync/e1"
SYNC_E2 = "/sync/e2"
SYNC_S = "/sync/s"
SYNC_RHO = "/sync/rho"
# rosgraph_msgs/Clock: the latest t_k for which the monitor has published its outputs and received
# the controller's status (at most every few ms of wall time); the lockstep clock follows it.
SYNC_PROGRESS = "/sync/progress"

FRAME_WORLD = "world_ned"
FRAME_MASTER = "auv_m/base_link_frd"
FRAME_SLAVE = "auv_s/base_link_frd"

# ROS type names as they appear in bags (rosbag2 style, with /msg/).
TOPIC_TYPES: dict[str, str] = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    ODOM_MASTER: "nav_msgs/msg/Odometry",
    ODOM_SLAVE: "nav_msgs/msg/Odometry",
    WRENCH_CMD: "geometry_msgs/msg/WrenchStamped",
    CONTROLLER_STATUS: "std_msgs/msg/Float64MultiArray",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    SYNC_E1: "std_msgs/msg/Float64MultiArray",
    SYNC_E2: "std_msgs/msg/Float64MultiArray",
    SYNC_S: "std_msgs/msg/Float64MultiArray",
    SYNC_RHO: "std_msgs/msg/Float64MultiArray",
    SYNC_PROGRESS: "rosgraph_msgs/msg/Clock",
}
"""Every topic the graph publishes; the recorder records all of them by default."""
