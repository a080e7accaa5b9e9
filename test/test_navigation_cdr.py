"""The sensor messages and the estimator's odometry as raw CDR (issue 20), in both frame conventions.

The plants write and the estimator reads them through ``ros/navigation.py`` over the codecs of
``interface/cdr.py`` (those against rclpy: ``test_nodes_cdr.py``). Here: what the plant writes is,
field by field (frames and covariances included), the message a driver following the conventions
of ``ros/navigation.py`` would publish, built here as rclpy message objects; the estimator reads
back the reading it was made from; and it reads a foreign publisher's message objects alike.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import FluidPressure, Imu, TimeReference

from auv_sync_ros.core.navigation.sensors import (
    GRAVITY,
    DepthParams,
    DepthReading,
    DvlReading,
    ImuReading,
    RelativeReading,
)
from auv_sync_ros.ros import navigation as N
from auv_sync_ros.ros.conversions import attitude_to_quaternion, ns_to_stamp, swap_pose_twist

WORLD, BODY = "world_ned", "auv_s/base_link_frd"
NS = 1_234_560_000
var = st.floats(1e-9, 10.0)
small = st.floats(-5.0, 5.0)
conventions = pytest.mark.parametrize("enu", [False, True], ids=["ned_frd", "enu_flu"])


def _close(a, b, tol: float = 1e-12) -> bool:
    return all(math.isclose(x, y, rel_tol=tol, abs_tol=tol) for x, y in zip(a, b, strict=True))


def _cov6(diag):
    return [diag[i] if i == j else 0.0 for i in range(6) for j in range(6)]


def _unknown_pose_cov(v3):
    return _cov6((*v3, N.UNKNOWN, N.UNKNOWN, N.UNKNOWN))


@conventions
@settings(max_examples=40, deadline=None)
@given(st.floats(-1.4, 1.4), st.floats(-3.1, 3.1), small, small, st.tuples(var, var, var, var))
def test_imu_written_as_a_driver_would_and_read_back(enu: bool, pitch, yaw, q, r, v) -> None:
    reading = ImuReading(pitch, yaw, q, r, v)
    data = N.SensorEncoder(WORLD, BODY, enu).imu(reading, NS)
    ref = Imu()
    ref.header.stamp, ref.header.frame_id = ns_to_stamp(NS), BODY
    pose, twist = (0.0, 0.0, 0.0, *attitude_to_quaternion(pitch, yaw)), (0.0, 0.0, 0.0, 0.0, q, r)
    if enu:  # REP-103: the attitude of FLU in ENU, the rates about FLU's axes
        pose, twist = swap_pose_twist(pose, twist)
    m = deserialize_message(data, Imu)
    assert (m.header.frame_id, m.header.stamp) == (ref.header.frame_id, ref.header.stamp)
    o, w = m.orientation, m.angular_velocity
    assert [o.x, o.y, o.z, o.w] == list(pose[3:7]) and [w.x, w.y, w.z] == list(twist[3:6])
    assert list(m.orientation_covariance) == [0.0, 0.0, 0.0, 0.0, v[0], 0.0, 0.0, 0.0, v[1]]
    assert list(m.angular_velocity_covariance) == [0.0, 0.0, 0.0, 0.0, v[2], 0.0, 0.0, 0.0, v[3]]
    assert m.linear_acceleration_covariance[0] == -1.0  # REP-145: not provided
    ns, back = N.imu_reading(data, enu)
    assert ns == NS and back.var == v
    assert _close((back.pitch, back.yaw, back.q, back.r), (pitch, yaw, q, r), 1e-9)
    # A foreign publisher's message object reads the same.
    assert N.imu_reading(serialize_message(m), enu) == (ns, back)


@conventions
@settings(max_examples=40, deadline=None)
@given(small, small, small, st.tuples(var, var, var))
def test_dvl_written_as_a_driver_would_and_read_back(enu: bool, u, v, w, variances) -> None:
    reading = DvlReading(u, v, w, variances)
    data = N.SensorEncoder(WORLD, BODY, enu).dvl(reading, NS)
    m = deserialize_message(data, TwistWithCovarianceStamped)
    assert m.header.frame_id == BODY and m.header.stamp == ns_to_stamp(NS)
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    assert [lin.x, lin.y, lin.z] == ([u, -v, -w] if enu else [u, v, w])  # FLU = (x, -y, -z) of FRD
    assert [ang.x, ang.y, ang.z] == [0.0, 0.0, 0.0]
    assert list(m.twist.covariance) == _unknown_pose_cov(variances)
    assert N.dvl_reading(data, enu) == (NS, reading)
    assert N.dvl_reading(serialize_message(m), enu) == (NS, reading)


@conventions
@settings(max_examples=40, deadline=None)
@given(st.tuples(small, small, small), st.tuples(var, var, var))
def test_position_and_depth_written_as_a_driver_would_and_read_back(enu: bool, xyz, v) -> None:
    enc = N.SensorEncoder(WORLD, BODY, enu)
    data = enc.position(xyz, v, NS)
    m = deserialize_message(data, PoseWithCovarianceStamped)
    assert m.header.frame_id == WORLD and m.header.stamp == ns_to_stamp(NS)
    p = m.pose.pose.position
    x, y, z = xyz
    assert [p.x, p.y, p.z] == ([y, x, -z] if enu else [x, y, z])  # ENU = (y, x, -z) of NED
    # The earth axes swap, so do the x and y variances.
    assert list(m.pose.covariance) == _unknown_pose_cov((v[1], v[0], v[2]) if enu else v)
    ns, fix = N.usbl_reading(data, enu, 10_000_000)
    assert ns == NS and fix.k == NS // 10_000_000 and (fix.x, fix.y, fix.z) == xyz and fix.var == v
    assert N.usbl_reading(serialize_message(m), enu, 10_000_000) == (ns, fix)
    depth = DepthReading(z, v[2])
    assert N.depth_reading(enc.depth(depth, NS), enu) == (NS, depth)
    pressure = deserialize_message(enc.pressure(depth, DepthParams(), NS), FluidPressure)
    g = DepthParams().fluid_density * GRAVITY
    assert pressure.header.frame_id == BODY
    assert pressure.fluid_pressure == DepthParams().atmospheric_pressure + g * z
    assert pressure.variance == g * g * v[2]


@pytest.mark.parametrize("sources", [[], ["imu"], ["imu", "dvl", "depth", "usbl"]])
def test_sample_marker(sources: list[str]) -> None:
    data = N.SensorEncoder(WORLD, BODY, False).sample(NS, sources, 770_000_000)
    m = deserialize_message(data, TimeReference)
    assert m.header.frame_id == WORLD and m.source == ",".join(sources)
    assert N.sample_marker(data) == N.sample_marker(serialize_message(m)) == (NS, set(sources), 770_000_000)


@conventions
def test_estimator_odometry_carries_the_filter_covariance(enu: bool) -> None:
    from auv_sync_ros.nodes.estimator import _OdometryOut

    rng = np.random.default_rng(3)
    a = rng.normal(size=(14, 14))
    cov = a @ a.T  # the 10-state and two gyro biases
    x = tuple(rng.normal(size=10) * 0.3)
    m = deserialize_message(_OdometryOut(WORLD, BODY, enu).odometry(NS, x, cov), Odometry)
    assert (m.header.frame_id, m.child_frame_id) == (WORLD, BODY)
    # ROS order x y z roll pitch yaw / u v w p q r; roll and p are not in the model (variance 0);
    # in ENU the covariance is J C J^T with J the Jacobian of NED/FRD -> ENU/FLU: x and y swap,
    # z, pitch and yaw (pi/2 - psi) change sign, and v, w, q, r in FLU.
    pose_idx = (1, 0, 2, None, 3, 4) if enu else (0, 1, 2, None, 3, 4)
    twist_idx = (5, 6, 7, None, 8, 9)
    pose_sign = (1, 1, -1, 1, -1, -1) if enu else (1,) * 6
    twist_sign = (1, -1, -1, 1, -1, -1) if enu else (1,) * 6
    blocks = ((m.pose.covariance, pose_idx, pose_sign), (m.twist.covariance, twist_idx, twist_sign))
    for got, idx, sg in blocks:
        want = [0.0 if i is None or j is None else sg[a] * sg[b] * cov[i, j]
                for a, i in enumerate(idx) for b, j in enumerate(idx)]
        assert list(got) == want


@conventions
def test_an_estimate_reads_back_as_its_state_and_position_covariance(enu: bool) -> None:
    """What AUV-S's estimator reads of AUV-M's estimate (the relative fix's frame) is what AUV-M's
    estimator wrote: the 10-state, the 3 x 3 position block and the heading's variance, in either
    convention."""
    from auv_sync_ros.nodes.estimator import _OdometryOut

    rng = np.random.default_rng(5)
    a = rng.normal(size=(14, 14))
    cov = a @ a.T
    x = (1.5, -2.0, 3.0, 0.2, 0.7, 0.9, -0.1, 0.05, 0.01, -0.02)
    ns, got, c3, yaw_var = N.odometry_estimate(_OdometryOut(WORLD, BODY, enu).odometry(NS, x, cov), enu)
    assert ns == NS
    np.testing.assert_allclose(got, x, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(np.reshape(c3, (3, 3)), cov[:3, :3])
    assert yaw_var == cov[4, 4]


@conventions
def test_relative_fix_round_trip(enu: bool) -> None:
    """AUV-S's relative fix (a difference of positions, earth axes) reads back as written, stamped
    at its instant (sample 77 at dt = 10 ms)."""
    enc = N.SensorEncoder(WORLD, BODY, enu)
    data = enc.position((0.25, -1.5, 0.75), (1e-4, 2e-4, 3e-4), 770_000_000)
    assert N.relative_reading(data, enu, 10_000_000) == (770_000_000, RelativeReading(77, 0.25, -1.5, 0.75,
                                                                                      (1e-4, 2e-4, 3e-4)))
