<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>auv_sync_ros</name>
  <version>0.1.0</version>
  <description>
    Master-slave synchronization control of two AUVs for dynamic underwater recovery: the
    optimal-sliding-mode ADP controller of Chai et al. (J. Mar. Sci. Eng. 2025, 13, 1687) and its
    single-critic ADP baseline, as rclpy nodes over a ROS-free numerical core, with a launcher,
    an MCAP recorder, bag replay and offline analysis.
  </description>
  <maintainer email="maintainers@auv-sync.invalid">auv_sync_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Bags. The recorder writes with the `mcap` library (its zstd/lz4 chunks need the `zstandard`
       and `lz4` modules, which `pip install mcap` brings); analysis and replay read with rosbags and
       mcap. rosdep has pip keys for mcap-ros2-support (which depends on mcap) and rosbags, none for
       mcap alone, zstandard or lz4: docs/bags.md says how a native install gets them. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- Thrust allocation (core/actuation/allocation.py) solves its QPs with DAQP: rosdep has no key
       for it, so it comes from requirements.txt (pip), like the ROS wheels themselves. -->
  <!-- The compiled mission (core/fast.py, campaigns); the nodes never import it. -->
  <exec_depend>python3-numba</exec_depend>
  <!-- Campaigns (docs/campaigns.md) need pyarrow, and dask + distributed for a cluster: rosdep has no
       key for any of the three (rosdistro rosdep/python.yaml and base.yaml, checked 2026-12), so they
       come from requirements.txt (pip), like the ROS wheels themselves. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- test/test_colcon.py builds and tests a copy of the package with colcon. -->
  <test_depend>python3-colcon-common-extensions</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
