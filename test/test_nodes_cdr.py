"""The nodes' direct CDR codec against rclpy's own (de)serialization, and the state conversions."""

from __future__ import annotations

import itertools
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from auv_sync_ros.interface import cdr
from auv_sync_ros.ros.conversions import (
    YawUnwrapper,
    attitude_to_quaternion,
    odometry_problem,
    pose_twist_to_state,
    quaternion_to_attitude,
    state_to_pose_twist,
    status_dims,
)

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
frames = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/", max_size=24)
stamps = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)


@settings(max_examples=60, deadline=None)
@given(stamps, frames, frames, st.lists(floats, min_size=13, max_size=13))
def test_odometry_round_trip(ns: int, frame: str, child: str, values: list[float]) -> None:
    data = cdr.OdometryEncoder(frame, child).encode(ns, values[:7], values[7:])
    msg = deserialize_message(data, Odometry)
    assert msg.header.frame_id == frame and msg.child_frame_id == child
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == ns
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w] == values[:7]
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    assert [tl.x, tl.y, tl.z, ta.x, ta.y, ta.z] == values[7:]
    # And our decoder reads what rclpy writes.
    assert cdr.decode_odometry(serialize_message(msg)) == (ns, tuple(values[:7]), tuple(values[7:]))


@settings(max_examples=60, deadline=None)
@given(stamps, frames, st.lists(floats, min_size=6, max_size=6))
def test_wrench_round_trip(ns: int, frame: str, values: list[float]) -> None:
    data = cdr.WrenchEncoder(frame).encode(ns, values)
    msg = deserialize_message(data, WrenchStamped)
    assert msg.header.frame_id == frame
    f, t = msg.wrench.force, msg.wrench.torque
    assert [f.x, f.y, f.z, t.x, t.y, t.z] == values
    ref = WrenchStamped()
    ref.header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    ref.header.frame_id = frame
    ref.wrench.force.x, ref.wrench.force.y, ref.wrench.force.z = values[:3]
    ref.wrench.torque.x, ref.wrench.torque.y, ref.wrench.torque.z = values[3:]
    assert cdr.decode_wrench(serialize_message(ref)) == (ns, tuple(values))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(frames, st.integers(0, 50), st.integers(0, 50)), max_size=4),
    st.lists(floats, max_size=20),
)
def test_float64_array_round_trip(dims: list[tuple[str, int, int]], data: list[float]) -> None:
    raw = cdr.Float64ArrayEncoder(dims).encode(data)
    msg = deserialize_message(raw, Float64MultiArray)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == dims
    assert list(msg.data) == data
    ref = Float64MultiArray()
    ref.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
    ref.data = data
    assert cdr.decode_float64_array(serialize_message(ref)) == (dims, tuple(data))
    first = cdr.Float64ArrayReader().first(serialize_message(ref))
    assert first == data[0] if data else math.isnan(first)


@settings(max_examples=20, deadline=None)
@given(
    st.lists(st.tuples(frames, st.integers(0, 50), st.integers(0, 50)), max_size=4),
    st.lists(st.lists(floats, min_size=3, max_size=3), min_size=1, max_size=4),
    st.lists(floats, max_size=5),
)
def test_float64_array_reader_follows_a_changed_layout(
    dims: list[tuple[str, int, int]], same: list[list[float]], other: list[float]
) -> None:
    reader = cdr.Float64ArrayReader()
    for data in same:  # fixed layout: the cached path
        raw = serialize_message(Float64MultiArray(
            layout=MultiArrayLayout(dim=[MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]),
            data=data))  # fmt: skip
        assert reader.read(raw) == (dims, tuple(data))
        assert reader.first(raw) == data[0]
    changed = [("changed", 1, 0)]
    raw = serialize_message(Float64MultiArray(
        layout=MultiArrayLayout(dim=[MultiArrayDimension(label="changed", size=1, stride=0)]),
        data=other))  # fmt: skip
    assert reader.read(raw) == (changed, tuple(other))
    first = reader.first(raw)
    assert first == other[0] if other else math.isnan(first)


def test_clock_and_stamp() -> None:
    raw = cdr.encode_clock(12 * 10**9 + 345)
    msg = deserialize_message(raw, Clock)
    assert (msg.clock.sec, msg.clock.nanosec) == (12, 345)
    assert cdr.stamp_ns(serialize_message(msg)) == 12 * 10**9 + 345


def test_status_dims_is_contiguous() -> None:
    dims = status_dims(10)
    assert dims[0] == ("t", 1, 0)
    assert dims[-1][0] == "weights" and dims[-1][1] == 10
    for (_, size, off), (_, _, nxt) in itertools.pairwise(dims):
        assert off + size == nxt


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.45, 1.45), st.floats(-50.0, 50.0))
def test_quaternion_round_trip_and_unwrap(theta: float, psi: float) -> None:
    q = attitude_to_quaternion(theta, psi)
    assert math.isclose(sum(v * v for v in q), 1.0, rel_tol=1e-12)
    roll, th, ps = quaternion_to_attitude(*q)
    assert abs(roll) < 1e-9
    assert abs(th - theta) < 1e-9
    # The quaternion carries psi mod 2 pi; unwrapping against a nearby reference restores it.
    assert abs(YawUnwrapper(psi + 0.3)(ps) - psi) < 1e-9


def test_unwrap_follows_a_continuous_yaw() -> None:
    unwrap = YawUnwrapper()
    for k in range(2000):
        psi = 0.05 * k  # ten turns
        _, _, wrapped = quaternion_to_attitude(*attitude_to_quaternion(0.1, psi))
        assert abs(unwrap(wrapped) - psi) < 1e-9


def test_state_round_trip_and_problems() -> None:
    x = (1.0, -2.0, 3.0, 0.2, 7.0, 0.5, -0.1, 0.05, 0.01, -0.02)
    pose, twist = state_to_pose_twist(x)
    back = pose_twist_to_state(pose, twist, YawUnwrapper(7.0))
    assert max(abs(a - b) for a, b in zip(back, x, strict=True)) < 1e-12
    assert odometry_problem(pose, twist) is None
    assert "non-finite" in str(odometry_problem((math.nan, *pose[1:]), twist))
    assert "theta" in str(odometry_problem(state_to_pose_twist((0, 0, 0, 1.53, 0, 0, 0, 0, 0, 0))[0], twist))
    assert "velocity" in str(odometry_problem(pose, (1e3, 0, 0, 0, 0, 0)))
    assert "quaternion" in str(odometry_problem((*pose[:3], 0.0, 0.0, 0.0, 0.5), twist))


# -- the navigation messages (the plants' sensors, the estimator's odometry) --------------------

cov9 = st.lists(floats, min_size=9, max_size=9)
cov36 = st.lists(floats, min_size=36, max_size=36)


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


@settings(max_examples=60, deadline=None)
@given(stamps, frames, st.lists(floats, min_size=10, max_size=10), cov9, cov9, cov9)
def test_imu_codec_against_rclpy(ns: int, frame: str, v: list[float], oc: list[float], wc: list[float],
                                 ac: list[float]) -> None:  # fmt: skip
    from sensor_msgs.msg import Imu

    data = cdr.ImuEncoder(frame).encode(ns, v[0:4], oc, v[4:7], wc, v[7:10], ac)
    m = deserialize_message(data, Imu)
    assert (m.header.frame_id, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) == (frame, ns)
    o, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
    assert [o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z] == v
    assert list(m.orientation_covariance) == oc and list(m.angular_velocity_covariance) == wc
    assert list(m.linear_acceleration_covariance) == ac
    # rclpy's bytes of a message built field by field read back the same fields.
    ref = Imu()
    ref.header.stamp, ref.header.frame_id = _stamp(ns), frame
    ref.orientation.x, ref.orientation.y, ref.orientation.z, ref.orientation.w = v[0:4]
    ref.angular_velocity.x, ref.angular_velocity.y, ref.angular_velocity.z = v[4:7]
    ref.linear_acceleration.x, ref.linear_acceleration.y, ref.linear_acceleration.z = v[7:10]
    ref.orientation_covariance, ref.angular_velocity_covariance = oc, wc
    ref.linear_acceleration_covariance = ac
    assert cdr.decode_imu(serialize_message(ref)) == cdr.ImuMsg(
        ns, frame, tuple(v[0:4]), tuple(oc), tuple(v[4:7]), tuple(wc), tuple(v[7:10]), tuple(ac))  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(stamps, frames, st.lists(floats, min_size=6, max_size=6), cov36)
def test_twist_with_covariance_codec_against_rclpy(ns: int, frame: str, v: list[float],
                                                   c: list[float]) -> None:  # fmt: skip
    from geometry_msgs.msg import TwistWithCovarianceStamped

    data = cdr.TwistWithCovarianceEncoder(frame).encode(ns, v, c)
    m = deserialize_message(data, TwistWithCovarianceStamped)
    assert (m.header.frame_id, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) == (frame, ns)
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    assert [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z] == v and list(m.twist.covariance) == c
    ref = TwistWithCovarianceStamped()
    ref.header.stamp, ref.header.frame_id = _stamp(ns), frame
    t = ref.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v
    ref.twist.covariance = c
    assert cdr.decode_twist_with_covariance(serialize_message(ref)) == (ns, frame, tuple(v), tuple(c))


@settings(max_examples=60, deadline=None)
@given(stamps, frames, st.lists(floats, min_size=7, max_size=7), cov36)
def test_pose_with_covariance_codec_against_rclpy(ns: int, frame: str, v: list[float],
                                                  c: list[float]) -> None:  # fmt: skip
    from geometry_msgs.msg import PoseWithCovarianceStamped

    m = deserialize_message(cdr.PoseWithCovarianceEncoder(frame).encode(ns, v, c), PoseWithCovarianceStamped)
    assert (m.header.frame_id, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) == (frame, ns)
    p, o = m.pose.pose.position, m.pose.pose.orientation
    assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w] == v and list(m.pose.covariance) == c
    ref = PoseWithCovarianceStamped()
    ref.header.stamp, ref.header.frame_id = _stamp(ns), frame
    q = ref.pose.pose
    q.position.x, q.position.y, q.position.z = v[0:3]
    q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w = v[3:7]
    ref.pose.covariance = c
    assert cdr.decode_pose_with_covariance(serialize_message(ref)) == (ns, frame, tuple(v), tuple(c))


@settings(max_examples=40, deadline=None)
@given(stamps, frames, floats, floats)
def test_fluid_pressure_codec_against_rclpy(ns: int, frame: str, p: float, var: float) -> None:
    from sensor_msgs.msg import FluidPressure

    m = deserialize_message(cdr.FluidPressureEncoder(frame).encode(ns, p, var), FluidPressure)
    assert (m.header.frame_id, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) == (frame, ns)
    assert (m.fluid_pressure, m.variance) == (p, var)
    ref = FluidPressure(fluid_pressure=p, variance=var)
    ref.header.stamp, ref.header.frame_id = _stamp(ns), frame
    assert cdr.decode_fluid_pressure(serialize_message(ref)) == (ns, frame, p, var)


@settings(max_examples=60, deadline=None)
@given(stamps, frames, stamps, st.text(alphabet="abcdefghijklmnopqrstuvwxyz,", max_size=30))
def test_time_reference_codec_against_rclpy(ns: int, frame: str, ref_ns: int, source: str) -> None:
    from sensor_msgs.msg import TimeReference

    m = deserialize_message(cdr.TimeReferenceEncoder(frame).encode(ns, ref_ns, source), TimeReference)
    assert (m.header.frame_id, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) == (frame, ns)
    assert (m.time_ref.sec * 10**9 + m.time_ref.nanosec, m.source) == (ref_ns, source)
    ref = TimeReference(time_ref=_stamp(ref_ns), source=source)
    ref.header.stamp, ref.header.frame_id = _stamp(ns), frame
    assert cdr.decode_time_reference(serialize_message(ref)) == (ns, frame, ref_ns, source)


@settings(max_examples=40, deadline=None)
@given(stamps, frames, frames, st.lists(floats, min_size=13, max_size=13), cov36, cov36)
def test_odometry_with_covariances_per_message(ns: int, frame: str, child: str, v: list[float],
                                                pc: list[float], tc: list[float]) -> None:  # fmt: skip
    enc = cdr.OdometryEncoder(frame, child, [1.0] * 36, [2.0] * 36)
    m = deserialize_message(enc.encode(ns, v[:7], v[7:], pc, tc), Odometry)
    assert (m.header.frame_id, m.child_frame_id) == (frame, child)
    assert list(m.pose.covariance) == pc and list(m.twist.covariance) == tc
    p, o = m.pose.pose.position, m.pose.pose.orientation
    assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w] == v[:7]
    # Without them, the encoder's fixed ones.
    m = deserialize_message(enc.encode(ns, v[:7], v[7:]), Odometry)
    assert list(m.pose.covariance) == [1.0] * 36 and list(m.twist.covariance) == [2.0] * 36
