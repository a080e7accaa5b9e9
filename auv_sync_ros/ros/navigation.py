"""Sensor readings <-> the standard messages drivers and robot_localization use (docs/navigation.md).

* AHRS/IMU: ``sensor_msgs/Imu`` (orientation quaternion of (roll 0, pitch, yaw), angular velocity
  (0, q, r) in the body frame; ``linear_acceleration_covariance[0] = -1``: not provided, REP-145);
* DVL: ``geometry_msgs/TwistWithCovarianceStamped``, linear velocity in the body frame;
* depth: ``sensor_msgs/FluidPressure`` (``p_atm + rho g z``) and ``geometry_msgs/PoseWithCovarianceStamped``
  carrying z (the unmeasured x, y and attitude with variance :data:`UNKNOWN`);
* USBL: ``geometry_msgs/PoseWithCovarianceStamped``, stamped at the fix's instant;
* AUV-S's relative fix: ``geometry_msgs/PoseWithCovarianceStamped`` in the earth frame's axes,
  position = AUV-S's minus AUV-M's, stamped at the fix's instant;
* the per-sample marker ``sensor_msgs/TimeReference``: stamp t_k, ``source`` = the readings of the
  sample (``imu,dvl,depth,usbl,relative``), ``time_ref`` = the USBL fix's stamp (the relative
  fix's is ``t_k`` less its latency: fixed, the sensor's ``latency``).

Frames: ``ned_frd`` (the paper's) or ``enu_flu`` (REP-103), converted with the odometry's own
:func:`~auv_sync_ros.ros.conversions.swap_pose_twist`; variances are unchanged by the swap but for
the order of x and y (the earth axes swap).

The plants write and the estimator reads these messages as raw CDR (``interface/cdr.py``, one codec
per message type): as message objects they cost the estimator graph more than its filter
(docs/performance.md, "Navigation graph"). :class:`SensorEncoder` writes them, the ``*_reading``
functions read them; the message-object builders (``imu_msg``, ...; for publishers off the hot
path: tests, a user's tool) are rclpy's reading of the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import FluidPressure, Imu, TimeReference

from auv_sync_ros.core.navigation.sensors import (
    GRAVITY,
    DepthParams,
    DepthReading,
    DvlReading,
    ImuReading,
    RelativeReading,
    SensorSuite,
    UsblReading,
)
from auv_sync_ros.interface import cdr
from auv_sync_ros.ros.conversions import (
    attitude_to_quaternion,
    pose_twist_to_state,
    quaternion_to_attitude,
    swap_pose_twist,
)

UNKNOWN = 1e6
"""Variance of a component a message carries but the sensor does not measure."""

_ZERO3 = (0.0, 0.0, 0.0)
_NO_ACCELERATION = (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # REP-145: not provided
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _cov6(diag: Sequence[float]) -> list[float]:
    c = [0.0] * 36
    for i, v in enumerate(diag):
        c[7 * i] = v
    return c


class SensorEncoder:
    """One vehicle's sensor messages as CDR bytes: the frames fixed, the convention (``enu``) applied.

    ``frame`` is the earth frame of the positions (depth, USBL) and of the per-sample marker,
    ``body_frame`` the frame of the IMU, the DVL and the pressure sensor.
    """

    def __init__(self, frame: str, body_frame: str, enu: bool) -> None:
        self.enu = enu
        self._imu = cdr.ImuEncoder(body_frame)
        self._dvl = cdr.TwistWithCovarianceEncoder(body_frame)
        self._pose = cdr.PoseWithCovarianceEncoder(frame)
        self._pressure = cdr.FluidPressureEncoder(body_frame)
        self._sample = cdr.TimeReferenceEncoder(frame)

    def imu(self, r: ImuReading, stamp_ns: int) -> bytes:
        """``sensor_msgs/Imu``: the attitude (roll 0, pitch, yaw) and rates (0, q, r) with their variances."""
        pose: tuple[float, ...] = (0.0, 0.0, 0.0, *attitude_to_quaternion(r.pitch, r.yaw))
        twist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, r.q, r.r)
        if self.enu:
            pose, twist = swap_pose_twist(pose, twist)
        return self._imu.encode(stamp_ns, pose[3:7], (0.0, 0.0, 0.0, 0.0, r.var[0], 0.0, 0.0, 0.0, r.var[1]),
                                twist[3:6], (0.0, 0.0, 0.0, 0.0, r.var[2], 0.0, 0.0, 0.0, r.var[3]),
                                _ZERO3, _NO_ACCELERATION)  # fmt: skip

    def dvl(self, r: DvlReading, stamp_ns: int) -> bytes:
        """``geometry_msgs/TwistWithCovarianceStamped``: the body velocity (angular unknown)."""
        v = (r.u, -r.v, -r.w) if self.enu else (r.u, r.v, r.w)
        return self._dvl.encode(stamp_ns, (*v, 0.0, 0.0, 0.0), _cov6((*r.var, UNKNOWN, UNKNOWN, UNKNOWN)))

    def position(self, xyz: Sequence[float], var: Sequence[float], stamp_ns: int) -> bytes:
        """``geometry_msgs/PoseWithCovarianceStamped``: a position (NED given) with its variances, the
        attitude identity with variance :data:`UNKNOWN`."""
        pose: tuple[float, ...] = (*xyz, *_IDENTITY)
        if self.enu:
            pose = swap_pose_twist(pose, (0.0,) * 6)[0]
        v = (var[1], var[0], var[2]) if self.enu else tuple(var)
        return self._pose.encode(stamp_ns, pose, _cov6((*v, UNKNOWN, UNKNOWN, UNKNOWN)))

    def depth(self, r: DepthReading, stamp_ns: int) -> bytes:
        """The depth as a ``PoseWithCovarianceStamped`` carrying z (x and y variance :data:`UNKNOWN`)."""
        return self.position((0.0, 0.0, r.z), (UNKNOWN, UNKNOWN, r.var), stamp_ns)

    def pressure(self, r: DepthReading, p: DepthParams, stamp_ns: int) -> bytes:
        """The depth as a ``sensor_msgs/FluidPressure``, ``p_atm + rho g z`` (Pa)."""
        g = p.fluid_density * GRAVITY
        return self._pressure.encode(stamp_ns, p.atmospheric_pressure + g * r.z, g * g * r.var)

    def sample(self, stamp_ns: int, sources: Sequence[str], usbl_ns: int) -> bytes:
        """The per-sample marker (``sensor_msgs/TimeReference``; the module docstring)."""
        return self._sample.encode(stamp_ns, usbl_ns, ",".join(sources))


# -- reading (the estimator's inputs); each returns (stamp ns, reading) ----------------------------


def imu_reading(data: bytes, enu: bool) -> tuple[int, ImuReading]:
    m = cdr.decode_imu(data)
    pose: tuple[float, ...] = (0.0, 0.0, 0.0, *m.orientation)
    twist: tuple[float, ...] = (0.0, 0.0, 0.0, *m.angular_velocity)
    if enu:
        pose, twist = swap_pose_twist(pose, twist)
    _, pitch, yaw = quaternion_to_attitude(*pose[3:7])
    oc, wc = m.orientation_covariance, m.angular_velocity_covariance
    return m.stamp_ns, ImuReading(pitch, yaw, twist[4], twist[5], (oc[4], oc[8], wc[4], wc[8]))


def dvl_reading(data: bytes, enu: bool) -> tuple[int, DvlReading]:
    m = cdr.decode_twist_with_covariance(data)
    lin, c = m.twist, m.covariance
    s = -1.0 if enu else 1.0
    return m.stamp_ns, DvlReading(lin[0], s * lin[1], s * lin[2], (c[0], c[7], c[14]))


def position(m: cdr.PoseWithCovarianceMsg, enu: bool) -> tuple[tuple[float, float, float], tuple[float, ...]]:
    """Position (NED) and its variances of a pose message."""
    p, c = m.pose, m.covariance
    if enu:
        return (p[1], p[0], -p[2]), (c[7], c[0], c[14])
    return (p[0], p[1], p[2]), (c[0], c[7], c[14])


def depth_reading(data: bytes, enu: bool) -> tuple[int, DepthReading]:
    m = cdr.decode_pose_with_covariance(data)
    xyz, var = position(m, enu)
    return m.stamp_ns, DepthReading(xyz[2], var[2])


def usbl_reading(data: bytes, enu: bool, dt_ns: int) -> tuple[int, UsblReading]:
    m = cdr.decode_pose_with_covariance(data)
    xyz, var = position(m, enu)
    return m.stamp_ns, UsblReading(round(m.stamp_ns / dt_ns), *xyz, (var[0], var[1], var[2]))


def relative_reading(data: bytes, enu: bool, dt_ns: int) -> tuple[int, RelativeReading]:
    """The same message as a USBL fix's (a position stamped at its instant), read as AUV-S's relative fix."""
    ns, fix = usbl_reading(data, enu, dt_ns)
    return ns, RelativeReading(*fix)


def odometry_estimate(data: bytes, enu: bool) -> tuple[int, tuple[float, ...], tuple[float, ...], float]:
    """``(stamp ns, 10-state (NED/FRD), 3 x 3 position covariance (NED, row-major), heading variance)``
    of an estimate's nav_msgs/Odometry published in ``enu`` or NED (the estimator's own output:
    AUV-M's, the frame of AUV-S's relative fix); ENU's yaw, pi/2 - psi, has psi's variance."""
    ns, pose, cov, twist = cdr.decode_odometry_pose_covariance(data)
    if enu:  # x and y swap, z changes sign: C_ned = P C_enu P with P the same map
        pose, twist = swap_pose_twist(pose, twist)
        c3 = (cov[7], cov[6], -cov[8], cov[1], cov[0], -cov[2], -cov[13], -cov[12], cov[14])
    else:
        c3 = (cov[0], cov[1], cov[2], cov[6], cov[7], cov[8], cov[12], cov[13], cov[14])
    return ns, pose_twist_to_state(pose, twist), c3, cov[35]


def sample_marker(data: bytes) -> tuple[int, set[str], int]:
    """``(stamp ns, the readings of the sample, the USBL fix's stamp ns)`` of a marker."""
    m = cdr.decode_time_reference(data)
    return m.stamp_ns, {s for s in m.source.split(",") if s}, m.time_ref_ns


# -- message objects of the same bytes (publishers off the hot path) ------------------------------


def imu_msg(r: ImuReading, stamp_ns: int, frame: str, enu: bool) -> Imu:
    return deserialize_message(SensorEncoder(frame, frame, enu).imu(r, stamp_ns), Imu)


def dvl_msg(r: DvlReading, stamp_ns: int, frame: str, enu: bool) -> TwistWithCovarianceStamped:
    return deserialize_message(SensorEncoder(frame, frame, enu).dvl(r, stamp_ns), TwistWithCovarianceStamped)


def depth_msgs(
    r: DepthReading, p: DepthParams, stamp_ns: int, frame: str, sensor_frame: str, enu: bool
) -> tuple[PoseWithCovarianceStamped, FluidPressure]:
    enc = SensorEncoder(frame, sensor_frame, enu)
    return (deserialize_message(enc.depth(r, stamp_ns), PoseWithCovarianceStamped),
            deserialize_message(enc.pressure(r, p, stamp_ns), FluidPressure))  # fmt: skip


def pose_msg(
    xyz: Sequence[float], var: Sequence[float], stamp_ns: int, frame: str, enu: bool
) -> PoseWithCovarianceStamped:
    """A position with its variances (the attitude identity, variance :data:`UNKNOWN`)."""
    return deserialize_message(SensorEncoder(frame, frame, enu).position(xyz, var, stamp_ns),
                               PoseWithCovarianceStamped)  # fmt: skip


def sample_msg(stamp_ns: int, sources: Sequence[str], usbl_ns: int, frame: str) -> TimeReference:
    return deserialize_message(SensorEncoder(frame, frame, False).sample(stamp_ns, sources, usbl_ns),
                               TimeReference)  # fmt: skip


__all__ = [
    "UNKNOWN",
    "SensorEncoder",
    "SensorPublisher",
    "depth_msgs",
    "depth_reading",
    "dvl_msg",
    "dvl_reading",
    "imu_msg",
    "imu_reading",
    "odometry_estimate",
    "pose_msg",
    "position",
    "relative_reading",
    "sample_marker",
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

        self.suite, self.stats = suite, stats
        self.encoder = SensorEncoder(frame_id, body_frame, enu)
        self.depth_params = suite.p.depth
        self.dt_ns = round(suite.dt * 1e9)
        self.topics = {"imu": T.IMU[role], "dvl": T.DVL[role], "depth": T.DEPTH[role],
                       "pressure": T.PRESSURE[role], "usbl": T.USBL[role], "relative": T.USBL_RELATIVE,
                       "sample": T.SENSOR_SAMPLE[role]}  # fmt: skip
        types = {"imu": Imu, "dvl": TwistWithCovarianceStamped, "depth": PoseWithCovarianceStamped,
                 "pressure": FluidPressure, "usbl": PoseWithCovarianceStamped,
                 "relative": PoseWithCovarianceStamped, "sample": TimeReference}  # fmt: skip
        on = {"imu": suite.m_imu, "dvl": suite.m_dvl, "depth": suite.m_depth, "pressure": suite.m_depth,
              "usbl": suite.m_usbl, "relative": suite.m_rel, "sample": 1}  # fmt: skip
        self.pubs = {k: qos.create_publisher(node, types[k], self.topics[k]) for k in types if on[k]}

    def _send(self, key: str, data: bytes) -> None:
        self.pubs[key].publish(data)
        self.stats.published[self.topics[key]] += 1

    def publish(self, k: int, t_ns: int, x: Sequence[float],
                peer: Callable[[int], Sequence[float] | None] | None = None) -> None:  # fmt: skip
        """Sample the sensors at k (true state ``x`` at ``t_ns``; ``peer``: AUV-M's true state by
        sample, for the relative fix) and publish what they deliver."""
        r = self.suite.sample(k, x, peer)
        enc = self.encoder
        sources = []
        if r.imu is not None:
            self._send("imu", enc.imu(r.imu, t_ns))
            sources.append("imu")
        if r.dvl is not None:
            self._send("dvl", enc.dvl(r.dvl, t_ns))
            sources.append("dvl")
        if r.depth is not None:
            self._send("depth", enc.depth(r.depth, t_ns))
            self._send("pressure", enc.pressure(r.depth, self.depth_params, t_ns))
            sources.append("depth")
        usbl_ns = 0
        if r.usbl is not None:
            usbl_ns = r.usbl.k * self.dt_ns
            self._send("usbl", enc.position((r.usbl.x, r.usbl.y, r.usbl.z), r.usbl.var, usbl_ns))
            sources.append("usbl")
        if r.relative is not None:
            rel = r.relative
            self._send("relative", enc.position((rel.x, rel.y, rel.z), rel.var, rel.k * self.dt_ns))
            sources.append("relative")
        self._send("sample", enc.sample(t_ns, sources, usbl_ns))
