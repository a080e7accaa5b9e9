"""auv_sync_ros: OSM-ADP master-slave synchronization of two AUVs (Chai et al., 2025) for ROS 2."""

__version__ = "0.1.0"
