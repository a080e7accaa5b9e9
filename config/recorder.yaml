# ROS 2 parameters of the recorder node (auv_sync_ros/nodes/recorder.py).
#   ros2 run auv_sync_ros recorder --ros-args --params-file config/recorder.yaml -p bag_path:=runs/x/bag
# bag_path has no default on purpose: every run records into a new directory (an existing one is refused).
recorder:
  ros__parameters:
    use_sim_time: true
    # Every graph topic (auv_sync_ros.interface.topics.TOPIC_TYPES); add "*" to also record topics
    # discovered at run time (except /rosout and /parameter_events).
    topics:
      - /clock
      - /auv_m/odom
      - /auv_s/odom
      - /auv_m/odom/ground_truth
      - /auv_s/odom/ground_truth
      - /auv_s/master_link
      - /auv_s/wrench_cmd
      - /auv_s/thrusters/cmd
      - /auv_s/wrench_allocated
      - /auv_s/thrusters/envelope
      - /auv_s/controller/status
      - /sync/e1
      - /sync/e2
      - /sync/s
      - /sync/rho
      - /sync/progress
      - /diagnostics
      - /sync/markers
      - /auv_s/sync/offset
      - /sync/docking
      - /auv_s/controller/standoff
      - /auv_m/imu/data
      - /auv_m/dvl/twist
      - /auv_m/depth/pose
      - /auv_m/depth/pressure
      - /auv_m/usbl/pose
      - /auv_m/sensors/sample
      - /auv_m/odometry/filtered
      - /auv_s/imu/data
      - /auv_s/dvl/twist
      - /auv_s/depth/pose
      - /auv_s/depth/pressure
      - /auv_s/usbl/pose
      - /auv_s/sensors/sample
      - /auv_s/odometry/filtered
      - /auv_s/usbl/relative
    # MCAP chunk size (bytes): a chunk is written and flushed when it reaches this size...
    chunk_size: 1048576
    # ... or after this many wall-clock seconds, whichever comes first: a SIGKILL loses at most
    # this much (`auv-sync bag recover` restores everything before it).
    flush_period: 1.0
