"""Sensor readings <-> the standard messages drivers and robot_localization use (docs/navigation.md).

* AHRS/IMU: ``sensor_msgs/Imu`` (orientation quaternion of (roll 0, pitch, yaw), angular velocity
  (0, q, r) in the body frame; ``linear_acceleration_covariance[0] = -1``: not provided, REP-145);
* DVL: ``geometry_msgs/TwistWithCovarianceStamped``, linear velocity in the body frame;
* depth: ``sensor_msgs/FluidPressure`` (``p_atm + rho g z``) and ``geometry_msgs/PoseWithCovarianceStamped``
  carrying z (the unmeasured x, y and attitude with variance :data:`UNKNOWN`);
* USBL: ``geometry_msgs/PoseWithCovarianceStamped``, stamped at the fix's instant;
* the per-sample marker ``sensor_msgs/TimeReference``: stamp t_k, ``source`` = the readings of the
  sample (``imu,dvl,depth,usbl``), ``time_ref`` = the USBL fix's stamp.

Frames: ``ned_frd`` (the paper's) or ``enu_flu`` (REP-103), converted with the odometry's own
:func:`~auv_sync_ros.ros.conversions.swap_pose_twist`; variances are unchanged by the swap but for
the order of x and y (the earth axes swap).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from sensor_msgs.msg import FluidPressure, Imu, TimeReference

from auv_sync_ros.core.navigation.sensors import (
    GRAVITY,
    DepthParams,
    DepthReading,
    DvlReading,
    ImuReading,
    SensorSuite,
    UsblReading,
)
from auv_sync_ros.ros.conversions import (
    attitude_to_quaternion,
    ns_to_stamp,
    quaternion_to_attitude,
    stamp_to_ns,
    swap_pose_twist,
)

UNKNOWN = 1e6
"""Variance of a component a message carries but the sensor does not measure."""

_ZERO_POSE = (0.0, 0.0, 0.0)


def _pose(xyz: Sequence[float], quat: Sequence[float], enu: bool) -> tuple[float, ...]:
    pose = (*xyz, *quat)
    return swap_pose_twist(pose, (0.0,) * 6)[0] if enu else pose


def _cov6(diag: Sequence[float]) -> list[float]:
    c = [0.0] * 36
    for i, v in enumerate(diag):
        c[7 * i] = v
    return c


def imu_msg(r: ImuReading, stamp_ns: int, frame: str, enu: bool) -> Imu:
    m = Imu()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.header.frame_id = frame
    pose: tuple[float, ...] = (0.0, 0.0, 0.0, *attitude_to_quaternion(r.pitch, r.yaw))
    twist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, r.q, r.r)
    if enu:
        pose, twist = swap_pose_twist(pose, twist)
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = pose[3:7]
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = twist[3:6]
    m.orientation_covariance = [0.0, 0.0, 0.0, 0.0, r.var[0], 0.0, 0.0, 0.0, r.var[1]]
    m.angular_velocity_covariance = [0.0, 0.0, 0.0, 0.0, r.var[2], 0.0, 0.0, 0.0, r.var[3]]
    m.linear_acceleration_covariance = [-1.0] + [0.0] * 8
    return m


def imu_reading(m: Imu, enu: bool) -> ImuReading:
    o, w = m.orientation, m.angular_velocity
    pose: tuple[float, ...] = (0.0, 0.0, 0.0, o.x, o.y, o.z, o.w)
    twist: tuple[float, ...] = (0.0, 0.0, 0.0, w.x, w.y, w.z)
    if enu:
        pose, twist = swap_pose_twist(pose, twist)
    _, pitch, yaw = quaternion_to_attitude(*pose[3:7])
    oc, wc = m.orientation_covariance, m.angular_velocity_covariance
    return ImuReading(pitch, yaw, twist[4], twist[5], (oc[4], oc[8], wc[4], wc[8]))


def dvl_msg(r: DvlReading, stamp_ns: int, frame: str, enu: bool) -> TwistWithCovarianceStamped:
    m = TwistWithCovarianceStamped()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.header.frame_id = frame
    v = (r.u, -r.v, -r.w) if enu else (r.u, r.v, r.w)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = v
    m.twist.covariance = _cov6((*r.var, UNKNOWN, UNKNOWN, UNKNOWN))
    return m


def dvl_reading(m: TwistWithCovarianceStamped, enu: bool) -> DvlReading:
    lin, c = m.twist.twist.linear, m.twist.covariance
    s = -1.0 if enu else 1.0
    return DvlReading(lin.x, s * lin.y, s * lin.z, (c[0], c[7], c[14]))


def depth_msgs(
    r: DepthReading, p: DepthParams, stamp_ns: int, frame: str, sensor_frame: str, enu: bool
) -> tuple[PoseWithCovarianceStamped, FluidPressure]:
    pose = pose_msg((0.0, 0.0, r.z), (UNKNOWN, UNKNOWN, r.var), stamp_ns, frame, enu)
    f = FluidPressure()
    f.header.stamp = ns_to_stamp(stamp_ns)
    f.header.frame_id = sensor_frame
    g = p.fluid_density * GRAVITY
    f.fluid_pressure = p.atmospheric_pressure + g * r.z
    f.variance = g * g * r.var
    return pose, f


def pose_msg(
    xyz: Sequence[float], var: Sequence[float], stamp_ns: int, frame: str, enu: bool
) -> PoseWithCovarianceStamped:
    """A position with its variances (the attitude identity, variance :data:`UNKNOWN`)."""
    m = PoseWithCovarianceStamped()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.header.frame_id = frame
    x, y, z, qx, qy, qz, qw = _pose(xyz, (0.0, 0.0, 0.0, 1.0), enu)
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = x, y, z
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
    v = (var[1], var[0], var[2]) if enu else tuple(var)
    m.pose.covariance = _cov6((*v, UNKNOWN, UNKNOWN, UNKNOWN))
    return m


def position(m: PoseWithCovarianceStamped, enu: bool) -> tuple[tuple[float, float, float], tuple[float, ...]]:
    """Position (NED) and its variances of a pose message."""
    p, c = m.pose.pose.position, m.pose.covariance
    if enu:
        return (p.y, p.x, -p.z), (c[7], c[0], c[14])
    return (p.x, p.y, p.z), (c[0], c[7], c[14])


def depth_reading(m: PoseWithCovarianceStamped, enu: bool) -> DepthReading:
    xyz, var = position(m, enu)
    return DepthReading(xyz[2], var[2])


def usbl_reading(m: PoseWithCovarianceStamped, enu: bool, dt_ns: int) -> UsblReading:
    xyz, var = position(m, enu)
    return UsblReading(round(stamp_to_ns(m.header.stamp) / dt_ns), *xyz, (var[0], var[1], var[2]))


def sample_msg(stamp_ns: int, sources: Sequence[str], usbl_ns: int, frame: str) -> TimeReference:
    m = TimeReference()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.header.frame_id = frame
    m.time_ref = ns_to_stamp(usbl_ns)
    m.source = ",".join(sources)
    return m


__all__ = [
    "UNKNOWN",
    "SensorPublisher",
    "depth_msgs",
    "depth_reading",
    "dvl_msg",
    "dvl_reading",
    "imu_msg",
    "imu_reading",
    "pose_msg",
    "position",
    "sample_msg",
    "usbl_reading",
]  # fmt: skip


class SensorPublisher:
    """The sensor messages of one plant, sample by sample (``nodes/plant.py`` calls :meth:`publish`).

    Readings come from :class:`~auv_sync_ros.core.navigation.sensors.SensorSuite`, the object
    ``simulate()`` samples; the marker goes last, so an estimator that has it and every reading it
    lists has everything of the sample.
    """

    def __init__(self, node: Any, role: str, suite: SensorSuite, frame_id: str, body_frame: str, enu: bool,
                 stats: Any) -> None:  # fmt: skip
        from auv_sync_ros.interface import topics as T
        from auv_sync_ros.ros import qos

        self.suite, self.frame, self.body, self.enu, self.stats = suite, frame_id, body_frame, enu, stats
        self.depth_params = suite.p.depth
        self.dt_ns = round(suite.dt * 1e9)
        self.topics = {"imu": T.IMU[role], "dvl": T.DVL[role], "depth": T.DEPTH[role],
                       "pressure": T.PRESSURE[role], "usbl": T.USBL[role],
                       "sample": T.SENSOR_SAMPLE[role]}  # fmt: skip
        types = {"imu": Imu, "dvl": TwistWithCovarianceStamped, "depth": PoseWithCovarianceStamped,
                 "pressure": FluidPressure, "usbl": PoseWithCovarianceStamped,
                 "sample": TimeReference}  # fmt: skip
        on = {"imu": suite.m_imu, "dvl": suite.m_dvl, "depth": suite.m_depth, "pressure": suite.m_depth,
              "usbl": suite.m_usbl, "sample": 1}  # fmt: skip
        self.pubs = {k: qos.create_publisher(node, types[k], self.topics[k]) for k in types if on[k]}

    def _send(self, key: str, msg: Any) -> None:
        self.pubs[key].publish(msg)
        self.stats.published[self.topics[key]] += 1

    def publish(self, k: int, t_ns: int, x: Sequence[float]) -> None:
        """Sample the sensors at k (true state ``x`` at ``t_ns``) and publish what they deliver."""
        r = self.suite.sample(k, x)
        sources = []
        if r.imu is not None:
            self._send("imu", imu_msg(r.imu, t_ns, self.body, self.enu))
            sources.append("imu")
        if r.dvl is not None:
            self._send("dvl", dvl_msg(r.dvl, t_ns, self.body, self.enu))
            sources.append("dvl")
        if r.depth is not None:
            pose, pressure = depth_msgs(r.depth, self.depth_params, t_ns, self.frame, self.body, self.enu)
            self._send("depth", pose)
            self._send("pressure", pressure)
            sources.append("depth")
        usbl_ns = 0
        if r.usbl is not None:
            usbl_ns = r.usbl.k * self.dt_ns
            self._send(
                "usbl", pose_msg((r.usbl.x, r.usbl.y, r.usbl.z), r.usbl.var, usbl_ns, self.frame, self.enu)
            )
            sources.append("usbl")
        self._send("sample", sample_msg(t_ns, sources, usbl_ns, self.frame))
