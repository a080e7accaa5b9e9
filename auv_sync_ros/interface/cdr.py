"""Direct CDR encoding and decoding of the graph's hot messages (stdlib ``struct`` only).

Why: in rclpy, turning a message into Python objects is the dominant cost of the lockstep loop
(numbers in docs/performance.md, "Measurement notes"). The nodes therefore subscribe with
``raw=True`` and publish ``bytes``, and this module reads and writes the few fields they use.
The wire format is the one rmw_fastrtps uses for ROS 2 messages: XCDR1
little-endian (encapsulation ``00 01 00 00``), primitives aligned to their size relative to the
first byte after the 4-byte encapsulation header, strings as ``uint32`` length (with the NUL) +
bytes + NUL. ``test/test_nodes_cdr.py`` checks every function against rclpy's own
``serialize_message``/``deserialize_message`` on random messages.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import NamedTuple

ENCAPSULATION = b"\x00\x01\x00\x00"
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_ODOM_VALUES = struct.Struct("<7d")
_TWIST_VALUES = struct.Struct("<6d")
_COV36 = struct.Struct("<36d")
_ZERO36 = bytes(36 * 8)

MALFORMED = (struct.error, ValueError, IndexError)
"""What the decoders here raise on bytes that are not their type's (too short, a bad string length)."""
NS = 1_000_000_000


def _pad(n: int, align: int) -> int:
    return (-n) % align


def _cdr_string(s: str, offset: int) -> bytes:
    """CDR string at body ``offset`` (already 4-aligned): length, bytes, NUL."""
    raw = s.encode() + b"\x00"
    return _U32.pack(len(raw)) + raw


def _skip_string(data: bytes | memoryview, off: int) -> int:
    """Body offset just past the string whose 4-aligned length field is at body ``off``."""
    off += _pad(off, 4)
    (n,) = _U32.unpack_from(data, off)
    return off + 4 + n


def stamp_ns(data: bytes) -> int:
    """``header.stamp`` (ns) of any message whose first field is a std_msgs/Header (or a Clock)."""
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * NS + nsec


def _stamp_bytes(ns: int) -> bytes:
    sec, nsec = divmod(ns, NS)
    return _STAMP.pack(sec, nsec)


def encode_clock(ns: int) -> bytes:
    """A rosgraph_msgs/Clock at ``ns``."""
    return ENCAPSULATION + _stamp_bytes(ns)


class _HeaderedLayout:
    """Precomputed bytes of a message that starts with a Header with a fixed frame_id (and child frame)."""

    def __init__(self, frames: Sequence[str]) -> None:
        body = bytearray()
        off = 8  # after the stamp
        for f in frames:
            pad = _pad(off, 4)
            body += bytes(pad)
            off += pad
            s = _cdr_string(f, off)
            body += s
            off += len(s)
        pad = _pad(off, 8)
        body += bytes(pad)
        self.after_stamp = bytes(body)
        self.values_offset = off + pad  # body offset of the first double


class OdometryEncoder:
    """nav_msgs/Odometry bytes for fixed ``frame_id``, ``child_frame_id`` and covariances (row-major
    6x6, 36 floats each; zero by default: an exact state)."""

    def __init__(self, frame_id: str, child_frame_id: str, pose_covariance: Sequence[float] | None = None,
                 twist_covariance: Sequence[float] | None = None) -> None:
        self._layout = _HeaderedLayout((frame_id, child_frame_id))
        self._pose_cov = _ZERO36 if pose_covariance is None else struct.pack("<36d", *pose_covariance)
        self._twist_cov = _ZERO36 if twist_covariance is None else struct.pack("<36d", *twist_covariance)

    def encode(self, ns: int, pose: Sequence[float], twist: Sequence[float],
               pose_covariance: Sequence[float] | None = None,
               twist_covariance: Sequence[float] | None = None) -> bytes:  # fmt: skip
        """Serialized message; ``pose`` = position + quaternion (x, y, z, w), ``twist`` = linear + angular;
        covariances given here (36 floats each, row-major) replace the encoder's fixed ones."""
        return b"".join(
            (
                ENCAPSULATION,
                _stamp_bytes(ns),
                self._layout.after_stamp,
                _ODOM_VALUES.pack(*pose),
                self._pose_cov if pose_covariance is None else _COV36.pack(*pose_covariance),
                _TWIST_VALUES.pack(*twist),
                self._twist_cov if twist_covariance is None else _COV36.pack(*twist_covariance),
            )
        )


def _odometry_pose_at(data: bytes) -> tuple[memoryview, int]:
    """The body of a serialized nav_msgs/Odometry and the offset of its pose (after both frame ids)."""
    body = memoryview(data)[4:]
    off = _skip_string(body, 8)
    off = _skip_string(body, off)
    return body, off + _pad(off, 8)


def decode_odometry(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """``(stamp ns, pose 7 values, twist 6 values)`` of a serialized nav_msgs/Odometry (no covariances)."""
    body, off = _odometry_pose_at(data)
    pose = _ODOM_VALUES.unpack_from(body, off)
    twist = _TWIST_VALUES.unpack_from(body, off + 7 * 8 + 36 * 8)
    return stamp_ns(data), pose, twist


def decode_odometry_pose_covariance(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...],
                                                           tuple[float, ...]]:  # fmt: skip
    """``(stamp ns, pose 7 values, pose covariance 36 values, twist 6 values)`` of a nav_msgs/Odometry."""
    body, off = _odometry_pose_at(data)
    pose = _ODOM_VALUES.unpack_from(body, off)
    cov = _COV36.unpack_from(body, off + 7 * 8)
    twist = _TWIST_VALUES.unpack_from(body, off + 7 * 8 + 36 * 8)
    return stamp_ns(data), pose, cov, twist


class _FrameEncoder:
    """Bytes of a message that is a std_msgs/Header with a fixed ``frame_id``, then doubles only:
    the bytes after the stamp precomputed; each subclass packs its own fields."""

    def __init__(self, frame_id: str) -> None:
        self._after_stamp = _HeaderedLayout((frame_id,)).after_stamp

    def _message(self, ns: int, values: bytes) -> bytes:
        return b"".join((ENCAPSULATION, _stamp_bytes(ns), self._after_stamp, values))


class WrenchEncoder(_FrameEncoder):
    """geometry_msgs/WrenchStamped bytes for a fixed ``frame_id``."""

    def encode(self, ns: int, force_torque: Sequence[float]) -> bytes:
        """``force_torque`` = force x, y, z + torque x, y, z."""
        return self._message(ns, _TWIST_VALUES.pack(*force_torque))


def decode_wrench(data: bytes) -> tuple[int, tuple[float, ...]]:
    """``(stamp ns, (fx, fy, fz, tx, ty, tz))`` of a serialized geometry_msgs/WrenchStamped."""
    body = memoryview(data)[4:]
    off = _skip_string(body, 8)
    off += _pad(off, 8)
    return stamp_ns(data), _TWIST_VALUES.unpack_from(body, off)


def _header(data: bytes) -> tuple[str, int]:
    """``(frame_id, body offset just past it)`` of a message that starts with a std_msgs/Header."""
    body = memoryview(data)[4:]
    (n,) = _U32.unpack_from(body, 8)
    return bytes(body[12 : 11 + n]).decode(), 12 + n


def _doubles_after_header(data: bytes, values: struct.Struct) -> tuple[int, str, tuple[float, ...]]:
    """``(stamp ns, frame_id, the doubles)`` of a message that is a Header then only doubles."""
    frame, off = _header(data)
    return stamp_ns(data), frame, values.unpack_from(data, 4 + off + _pad(off, 8))


# Messages that are a std_msgs/Header followed by doubles only (every nested field a double or a
# fixed array of them, so the doubles are contiguous after one alignment to 8): one encoder class
# (fixed frame_id: the bytes after the stamp precomputed) and one decoder each.
_IMU_VALUES = struct.Struct("<37d")  # orientation 4, cov 9, angular velocity 3, cov 9, linear acc 3, cov 9
_TWIST_COV_VALUES = struct.Struct("<42d")  # twist: linear 3, angular 3; covariance 36
_POSE_COV_VALUES = struct.Struct("<43d")  # pose: position 3, orientation 4; covariance 36
_PRESSURE_VALUES = struct.Struct("<2d")  # fluid_pressure, variance


class ImuMsg(NamedTuple):
    """The fields of a sensor_msgs/Imu (covariances row-major 3x3)."""

    stamp_ns: int
    frame_id: str
    orientation: tuple[float, ...]  # x, y, z, w
    orientation_covariance: tuple[float, ...]
    angular_velocity: tuple[float, ...]
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration: tuple[float, ...]
    linear_acceleration_covariance: tuple[float, ...]


class ImuEncoder(_FrameEncoder):
    """sensor_msgs/Imu bytes for a fixed ``frame_id``."""

    def encode(self, ns: int, orientation: Sequence[float], orientation_covariance: Sequence[float],
               angular_velocity: Sequence[float], angular_velocity_covariance: Sequence[float],
               linear_acceleration: Sequence[float],
               linear_acceleration_covariance: Sequence[float]) -> bytes:  # fmt: skip
        """The message; ``orientation`` = quaternion (x, y, z, w), vectors (x, y, z), covariances 9 each."""
        values = _IMU_VALUES.pack(*orientation, *orientation_covariance, *angular_velocity,
                                  *angular_velocity_covariance, *linear_acceleration,
                                  *linear_acceleration_covariance)  # fmt: skip
        return self._message(ns, values)


def decode_imu(data: bytes) -> ImuMsg:
    """The fields of a serialized sensor_msgs/Imu."""
    ns, frame, v = _doubles_after_header(data, _IMU_VALUES)
    return ImuMsg(ns, frame, v[0:4], v[4:13], v[13:16], v[16:25], v[25:28], v[28:37])


class TwistWithCovarianceMsg(NamedTuple):
    """The fields of a geometry_msgs/TwistWithCovarianceStamped (covariance row-major 6x6)."""

    stamp_ns: int
    frame_id: str
    twist: tuple[float, ...]  # linear x, y, z, angular x, y, z
    covariance: tuple[float, ...]


class TwistWithCovarianceEncoder(_FrameEncoder):
    """geometry_msgs/TwistWithCovarianceStamped bytes for a fixed ``frame_id``."""

    def encode(self, ns: int, twist: Sequence[float], covariance: Sequence[float]) -> bytes:
        """``twist`` = linear + angular (6), ``covariance`` 36 floats."""
        values = _TWIST_COV_VALUES.pack(*twist, *covariance)
        return self._message(ns, values)


def decode_twist_with_covariance(data: bytes) -> TwistWithCovarianceMsg:
    """The fields of a serialized geometry_msgs/TwistWithCovarianceStamped."""
    ns, frame, v = _doubles_after_header(data, _TWIST_COV_VALUES)
    return TwistWithCovarianceMsg(ns, frame, v[0:6], v[6:42])


class PoseWithCovarianceMsg(NamedTuple):
    """The fields of a geometry_msgs/PoseWithCovarianceStamped (covariance row-major 6x6)."""

    stamp_ns: int
    frame_id: str
    pose: tuple[float, ...]  # position x, y, z, orientation x, y, z, w
    covariance: tuple[float, ...]


class PoseWithCovarianceEncoder(_FrameEncoder):
    """geometry_msgs/PoseWithCovarianceStamped bytes for a fixed ``frame_id``."""

    def encode(self, ns: int, pose: Sequence[float], covariance: Sequence[float]) -> bytes:
        """``pose`` = position + quaternion (x, y, z, w) (7), ``covariance`` 36 floats."""
        values = _POSE_COV_VALUES.pack(*pose, *covariance)
        return self._message(ns, values)


def decode_pose_with_covariance(data: bytes) -> PoseWithCovarianceMsg:
    """The fields of a serialized geometry_msgs/PoseWithCovarianceStamped."""
    ns, frame, v = _doubles_after_header(data, _POSE_COV_VALUES)
    return PoseWithCovarianceMsg(ns, frame, v[0:7], v[7:43])


class FluidPressureMsg(NamedTuple):
    """The fields of a sensor_msgs/FluidPressure."""

    stamp_ns: int
    frame_id: str
    fluid_pressure: float  # Pa
    variance: float  # Pa^2


class FluidPressureEncoder(_FrameEncoder):
    """sensor_msgs/FluidPressure bytes for a fixed ``frame_id``."""

    def encode(self, ns: int, fluid_pressure: float, variance: float) -> bytes:
        """The message (Pa, Pa^2)."""
        values = _PRESSURE_VALUES.pack(fluid_pressure, variance)
        return self._message(ns, values)


def decode_fluid_pressure(data: bytes) -> FluidPressureMsg:
    """The fields of a serialized sensor_msgs/FluidPressure."""
    ns, frame, v = _doubles_after_header(data, _PRESSURE_VALUES)
    return FluidPressureMsg(ns, frame, v[0], v[1])


class TimeReferenceMsg(NamedTuple):
    """The fields of a sensor_msgs/TimeReference."""

    stamp_ns: int
    frame_id: str
    time_ref_ns: int
    source: str


class TimeReferenceEncoder:
    """sensor_msgs/TimeReference bytes for a fixed ``frame_id``."""

    def __init__(self, frame_id: str) -> None:
        s = _cdr_string(frame_id, 8)
        self._after_stamp = s + bytes(_pad(8 + len(s), 4))  # time_ref: two 4-byte integers

    def encode(self, ns: int, time_ref_ns: int, source: str) -> bytes:
        """The message; ``source`` any string (its length follows the 4-aligned time_ref)."""
        ref = _stamp_bytes(time_ref_ns)
        return b"".join((ENCAPSULATION, _stamp_bytes(ns), self._after_stamp, ref, _cdr_string(source, 0)))


def decode_time_reference(data: bytes) -> TimeReferenceMsg:
    """The fields of a serialized sensor_msgs/TimeReference."""
    body = memoryview(data)[4:]
    frame, off = _header(data)
    off += _pad(off, 4)
    sec, nsec = _STAMP.unpack_from(body, off)
    off += 8
    (n,) = _U32.unpack_from(body, off)
    source = bytes(body[off + 4 : off + 3 + n]).decode()
    return TimeReferenceMsg(stamp_ns(data), frame, sec * NS + nsec, source)


class Float64ArrayEncoder:
    """std_msgs/Float64MultiArray bytes for a fixed layout of ``(label, size, stride)`` dimensions."""

    def __init__(self, dims: Sequence[tuple[str, int, int]], data_offset: int = 0) -> None:
        body = bytearray(_U32.pack(len(dims)))
        for label, size, stride in dims:
            body += bytes(_pad(len(body), 4))
            body += _cdr_string(label, len(body))
            body += bytes(_pad(len(body), 4))
            body += struct.pack("<II", size, stride)
        body += bytes(_pad(len(body), 4))
        body += _U32.pack(data_offset)
        self._prefix = bytes(body)
        self._count_offset = len(body)  # 4-aligned: the data sequence length goes here

    def encode(self, data: Sequence[float]) -> bytes:
        """The message with ``data``."""
        n = len(data)
        head = self._prefix + _U32.pack(n)
        return b"".join((ENCAPSULATION, head, bytes(_pad(len(head), 8)), struct.pack(f"<{n}d", *data)))


class Float64ArrayReader:
    """Decode std_msgs/Float64MultiArray messages from one publisher with a fixed layout, fast.

    The layout (labels, sizes, strides and the data length) is parsed once and kept with the bytes
    it came from; a message whose leading bytes differ is parsed anew, so a changed layout is never
    misread.
    """

    def __init__(self) -> None:
        self._prefix = b""
        self._dims: list[tuple[str, int, int]] = []
        self._values = struct.Struct("<0d")
        self._values_at = 0

    def read(self, data: bytes) -> tuple[list[tuple[str, int, int]], tuple[float, ...]]:
        """``(dims, data)`` as :func:`decode_float64_array`."""
        self._follow(data)
        return self._dims, self._values.unpack_from(data, self._values_at)

    def first(self, data: bytes) -> float:
        """``data[0]``, NaN if the data is empty (:meth:`read` without unpacking the rest)."""
        self._follow(data)
        return _F64.unpack_from(data, self._values_at)[0] if self._values.size else math.nan

    def _follow(self, data: bytes) -> None:
        if not (self._prefix and data.startswith(self._prefix)):
            dims, count_at, values_at = _float64_array_layout(data)
            (count,) = _U32.unpack_from(data, count_at)
            self._prefix = bytes(data[: count_at + 4])
            self._dims = dims
            self._values = struct.Struct(f"<{count}d")
            self._values_at = values_at


def _float64_array_layout(data: bytes) -> tuple[list[tuple[str, int, int]], int, int]:
    """Dims, and the offsets in ``data`` of the data length and of the first double."""
    body = memoryview(data)[4:]
    (ndim,) = _U32.unpack_from(body, 0)
    off = 4
    dims = []
    for _ in range(ndim):
        off += _pad(off, 4)
        (n,) = _U32.unpack_from(body, off)
        label = bytes(body[off + 4 : off + 4 + n - 1]).decode()
        off += 4 + n
        off += _pad(off, 4)
        size, stride = struct.unpack_from("<II", body, off)
        off += 8
        dims.append((label, size, stride))
    off += _pad(off, 4)
    off += 4  # data_offset
    count_at = off
    off += 4
    off += _pad(off, 8)
    return dims, count_at + 4, off + 4


def decode_float64_array(data: bytes) -> tuple[list[tuple[str, int, int]], tuple[float, ...]]:
    """``(dims as (label, size, stride), data)`` of a serialized std_msgs/Float64MultiArray."""
    dims, count_at, values_at = _float64_array_layout(data)
    (count,) = _U32.unpack_from(data, count_at)
    return dims, struct.unpack_from(f"<{count}d", data, values_at)
