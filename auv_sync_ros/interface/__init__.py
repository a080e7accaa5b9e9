"""The graph's interface as data: the topic table (names, types, QoS profile names, endpoints,
frames) and the CDR wire format of its messages.

Standard library only, below both sides that need it: the rclpy layers (``ros``, ``nodes``,
``launch``) and the ROS-free ones that read bags (``analysis``).
"""
