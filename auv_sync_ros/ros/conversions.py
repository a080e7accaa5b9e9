"""Conversions between core states (tuples of floats) and standard ROS messages.

Odometry convention (nav_msgs/Odometry): ``header.frame_id`` = ``world_ned`` and the pose is the
body's position and attitude in that NED earth frame; ``child_frame_id`` = ``auv_*/base_link_frd``
and the twist is expressed in that FRD body frame (linear u, v, w; angular p = 0, q, r).

Yaw: a quaternion carries psi only modulo 2 pi while the master yaws continuously on its helix.
:class:`YawUnwrapper` restores the continuous psi by choosing the 2 pi branch nearest the previous
sample; every subscriber of an odometry topic keeps one per topic. This is exact as long as psi
changes by less than pi between samples (the vehicles turn at ~0.05 rad/s, samples are 0.01 s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import MultiArrayDimension

from auv_sync_ros.interface import cdr

NS_PER_S = 1_000_000_000
TWO_PI = 2.0 * math.pi


def seconds_to_ns(t: float) -> int:
    """Seconds (float) to integer nanoseconds, rounded to the nearest ns."""
    return round(t * NS_PER_S)


def ns_to_stamp(ns: int) -> TimeMsg:
    """Integer nanoseconds to a builtin_interfaces/Time."""
    return TimeMsg(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_to_ns(stamp: TimeMsg) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def attitude_to_quaternion(theta: float, psi: float) -> tuple[float, float, float, float]:
    """Pitch theta and yaw psi (rad, roll = 0, ZYX order) to a unit quaternion ``(x, y, z, w)``."""
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (-sp * st, cp * st, sp * ct, cp * ct)


def quaternion_to_attitude(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Unit quaternion to ``(roll, pitch theta, yaw psi)`` (rad), ZYX order; psi in (-pi, pi]."""
    sinp = 2.0 * (w * y - z * x)
    # Clamp: rounding can push |sinp| a hair above 1 at +-90 deg.
    theta = math.asin(max(-1.0, min(1.0, sinp)))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return roll, theta, psi


class YawUnwrapper:
    """Turn the wrapped yaw of successive samples back into a continuous angle.

    Parameters
    ----------
    initial : float or None
        Reference yaw (rad) for the first sample; ``None`` takes the first sample as it is.
    """

    def __init__(self, initial: float | None = None) -> None:
        self._last = initial

    def __call__(self, psi_wrapped: float) -> float:
        """Return the yaw (rad) equal to ``psi_wrapped`` mod 2 pi nearest the previous output."""
        if self._last is None:
            self._last = psi_wrapped
            return psi_wrapped
        psi = psi_wrapped + TWO_PI * round((self._last - psi_wrapped) / TWO_PI)
        self._last = psi
        return psi

    def reset(self, initial: float | None = None) -> None:
        """Forget the history (used after a rejected sample)."""
        self._last = initial


def state_to_pose_twist(x: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Odometry pose (position, quaternion x, y, z, w) and twist (linear, angular) of a 10-state.

    Roll and p are zero (5-DOF model); covariances are left zero by the encoders: the state is exact.
    """
    qx, qy, qz, qw = attitude_to_quaternion(float(x[3]), float(x[4]))
    return (
        (float(x[0]), float(x[1]), float(x[2]), qx, qy, qz, qw),
        (float(x[5]), float(x[6]), float(x[7]), 0.0, float(x[8]), float(x[9])),
    )


def pose_twist_to_state(
    pose: Sequence[float], twist: Sequence[float], unwrap: YawUnwrapper | None = None
) -> tuple[float, ...]:
    """10-state ``(x, y, z, theta, psi, u, v, w, q, r)`` from Odometry pose/twist values; psi unwrapped.

    Roll and p are dropped. Call :func:`odometry_problem` first: nothing here rejects NaN.
    """
    _, theta, psi = quaternion_to_attitude(pose[3], pose[4], pose[5], pose[6])
    if unwrap is not None:
        psi = unwrap(psi)
    return (pose[0], pose[1], pose[2], theta, psi, twist[0], twist[1], twist[2], twist[4], twist[5])


def state_to_odometry(
    msg: Odometry, x: Sequence[float], stamp: TimeMsg, frame_id: str, child_frame_id: str
) -> Odometry:
    """Fill the Odometry ``msg`` from the 10-state ``x`` (message-object form of the nodes' encoding)."""
    pose, twist = state_to_pose_twist(x)
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    tl.x, tl.y, tl.z, ta.x, ta.y, ta.z = twist
    return msg


def wrench_to_msg(
    msg: WrenchStamped, wrench: Sequence[float], stamp: TimeMsg, frame_id: str
) -> WrenchStamped:
    """Fill the WrenchStamped ``msg`` from the body wrench ``[X, Y, Z, M, N]``; torque x = 0."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = wrench_to_force_torque(wrench)
    return msg


MAX_POSITION = 1.0e6
"""|position| (m) above which a state is absurd for this simulation."""
MAX_SPEED = 100.0
"""|u|, |v|, |w| (m/s) and |q|, |r| (rad/s) above which a state is absurd."""
MAX_THETA = math.radians(85.0)
"""|theta| (rad) at or above which a state is refused: the model's R is singular at 90 deg."""


def odometry_problem(pose: Sequence[float], twist: Sequence[float]) -> str | None:
    """Why Odometry pose/twist values cannot be a state (NaN/Inf, |theta| too large, absurd), or None."""
    if not all(math.isfinite(v) for v in pose) or not all(math.isfinite(v) for v in twist):
        return "non-finite value"
    qx, qy, qz, qw = pose[3], pose[4], pose[5], pose[6]
    n2 = qx * qx + qy * qy + qz * qz + qw * qw
    if abs(n2 - 1.0) > 1e-6:
        return f"quaternion not unit (|q|^2 = {n2:.6g})"
    if max(abs(pose[0]), abs(pose[1]), abs(pose[2])) > MAX_POSITION:
        return f"position beyond {MAX_POSITION:g} m"
    if max(abs(v) for v in twist) > MAX_SPEED:
        return f"velocity beyond {MAX_SPEED:g}"
    _, theta, _ = quaternion_to_attitude(qx, qy, qz, qw)
    if abs(theta) >= MAX_THETA:
        return f"|theta| = {math.degrees(abs(theta)):.1f} deg >= {math.degrees(MAX_THETA):.0f} deg"
    return None


def wrench_to_force_torque(wrench: Sequence[float]) -> tuple[float, ...]:
    """WrenchStamped force x, y, z and torque x, y, z of the body wrench ``[X, Y, Z, M, N]``; torque x = 0."""
    return (float(wrench[0]), float(wrench[1]), float(wrench[2]), 0.0, float(wrench[3]), float(wrench[4]))


def force_torque_to_wrench(ft: Sequence[float]) -> tuple[float, float, float, float, float]:
    """Body wrench ``[X, Y, Z, M, N]`` from WrenchStamped force/torque values (torque x ignored)."""
    return (ft[0], ft[1], ft[2], ft[4], ft[5])


def read_wrench(data: bytes, enu: bool) -> tuple[int, tuple[float, float, float, float, float]]:
    """``(stamp_ns, wrench)`` of a serialized WrenchStamped command: the body wrench ``[X, Y, Z, M, N]``
    in FRD (``enu``: the message is in FLU, the ``enu_flu`` wrench convention). The one place where
    the plant, the allocator and the estimator read the controller's command."""
    ns, ft = cdr.decode_wrench(data)
    return ns, force_torque_to_wrench(swap_force_torque(ft) if enu else ft)


def wrench_problem(wrench: Sequence[float], limit: Sequence[float]) -> str | None:
    """Why a body wrench must be refused (non-finite, or beyond ``limit`` per axis), or None."""
    names = ("X", "Y", "Z", "M", "N")
    for name, w, lim in zip(names, wrench, limit, strict=True):
        if not math.isfinite(w):
            return f"{name} is non-finite"
        # A hair of slack: the controller clips to exactly the limit.
        if abs(w) > lim * (1.0 + 1e-9) + 1e-12:
            return f"|{name}| = {abs(w):.6g} beyond the limit {lim:g}"
    return None


# Controller status: one Float64MultiArray whose layout has one dimension per field, in this order.
# label = field name, size = number of values, stride = offset of the field in data (so a reader can
# slice by label without knowing the order). This is a labelled record, not a multi-dimensional
# array: ``stride`` does not have its MultiArrayLayout meaning here.
STATUS_FIELDS_FIXED: tuple[tuple[str, int], ...] = (
    ("t", 1),  # stamp of the states used (s)
    ("s", 5),
    ("rho", 5),
    ("S", 5),
    ("tau", 5),
    ("wrench", 5),
    ("cost", 1),  # U
    ("critic", 1),  # J
    ("hjb", 1),  # H
    ("guard", 1),  # 1.0 if the envelope guard clamped |s| >= rho
    ("saturated", 1),  # 1.0 if the body wrench hit the limit
    ("adapting", 1),  # 0.0 while adaptation is frozen (stale input)
)


def status_dims(n_weights: int) -> list[tuple[str, int, int]]:
    """Layout dimensions ``(label, size, offset)`` of the controller status, ``weights`` last."""
    dims = []
    offset = 0
    for label, size in (*STATUS_FIELDS_FIXED, ("weights", n_weights)):
        dims.append((label, size, offset))
        offset += size
    return dims


def status_layout(n_weights: int) -> list[MultiArrayDimension]:
    """:func:`status_dims` as the ``MultiArrayDimension`` list of a Float64MultiArray's layout."""
    return [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in status_dims(n_weights)]


def envelope_dims(names: Sequence[str]) -> list[tuple[str, int, int]]:
    """Layout ``(label, size, offset)`` of ``auv_s/thrusters/envelope`` for the thrusters ``names``:
    ``t`` (s); ``envelope`` X Y Z M N (N, N m; ``axis_capacity`` with the known failures);
    ``failed,<names>`` 1 per failed thruster, else 0; ``thrust,<names>`` the thrust it is held at (N)."""
    n = len(names)
    joined = ",".join(names)
    return [("t", 1, 0), ("envelope", 5, 1), (f"failed,{joined}", n, 6), (f"thrust,{joined}", n, 6 + n)]


def envelope_of(
    dims: Sequence[tuple[str, int, int]], data: Sequence[float]
) -> tuple[float, tuple[float, ...], dict[str, float]] | None:
    """``(t, envelope (5,), {failed thruster: thrust held})`` of an envelope message
    (:func:`envelope_dims`), None if it does not have that layout or a value is not finite."""
    if len(dims) != 4 or [d[0].split(",", 1)[0] for d in dims] != ["t", "envelope", "failed", "thrust"]:
        return None
    names = dims[2][0].split(",")[1:]
    n = len(names)
    if [tuple(d[1:]) for d in dims] != [(1, 0), (5, 1), (n, 6), (n, 6 + n)] or len(data) != 6 + 2 * n:
        return None
    if not all(math.isfinite(x) for x in data):
        return None
    failed = {names[i]: float(data[6 + n + i]) for i in range(n) if data[6 + i] != 0.0}
    return float(data[0]), tuple(float(x) for x in data[1:6]), failed


DOF_LABEL = "dof_x_y_z_theta_psi"
"""Layout label of the 5-DOF vectors on ``/sync/*``."""


DOF_LAYOUT: tuple[tuple[str, int, int], ...] = ((DOF_LABEL, 5, 5),)
"""Layout of a plain 5-DOF vector (``/sync/e1`` etc.): one dimension of size 5."""


# ---------------------------------------------------------------------------------------------
# Axis conventions: the paper's NED earth / FRD body frames and REP-103's ENU / FLU.
#
# Earth: ENU = (y, x, -z) of NED; body: FLU = (x, -y, -z) of FRD. Both maps are their own inverse.
# Attitude: R_enu_flu = P R_ned_frd F with P = R(ENU <- NED), a half turn about (1, 1, 0)/sqrt(2),
# and F = R(FRD <- FLU), a half turn about x; as quaternions q' = q_P q q_F (Hamilton product).
# Positions, velocities and wrenches convert exactly (swaps and sign flips); the quaternion up to
# rounding (a few 1e-16: the factor sqrt(2)/2).

_H = math.sqrt(0.5)


def _qmul(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)  # fmt: skip


_Q_P = (_H, _H, 0.0, 0.0)
_Q_F = (1.0, 0.0, 0.0, 0.0)


def swap_pose_twist(
    pose: Sequence[float], twist: Sequence[float]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Odometry pose and twist values from NED/FRD to ENU/FLU, or back (the same map both ways).

    ``pose`` = position x, y, z + quaternion x, y, z, w (body in earth); ``twist`` = linear +
    angular, in the body frame. The quaternion of the result is a unit quaternion of the same
    rotation up to sign (q and -q: the attitude extraction does not care).
    """
    q = _qmul(_qmul(_Q_P, pose[3:7]), _Q_F)
    return ((pose[1], pose[0], -pose[2], *q),
            (twist[0], -twist[1], -twist[2], twist[3], -twist[4], -twist[5]))  # fmt: skip


def swap_force_torque(ft: Sequence[float]) -> tuple[float, ...]:
    """A body force/torque (fx, fy, fz, tx, ty, tz) from FRD to FLU, or back (exact)."""
    return (ft[0], -ft[1], -ft[2], ft[3], -ft[4], -ft[5])


class FrameCheck:
    """Does a serialized nav_msgs/Odometry carry ``frame_id`` and ``child_frame_id``?

    Compares the bytes after the stamp with the ones those frames serialize to (one slice
    comparison per message); :meth:`frames` decodes what a refused message had instead.
    """

    def __init__(self, frame_id: str, child_frame_id: str) -> None:
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        first = _cdr_str(frame_id)
        pad = b"\0" * (-(8 + len(first)) % 4)  # the child string is 4-aligned in the body
        self._expected = first + pad + _cdr_str(child_frame_id)

    def ok(self, data: bytes) -> bool:
        """True if ``data`` (little-endian CDR, with its 4-byte encapsulation) has the frames."""
        return data[12 : 12 + len(self._expected)] == self._expected

    @staticmethod
    def frames(data: bytes) -> tuple[str, str]:
        """``(header.frame_id, child_frame_id)`` of a serialized Odometry ('?' if unreadable)."""
        try:
            order: Literal["little", "big"] = "little" if data[1] == 1 else "big"
            n = int.from_bytes(data[12:16], order)
            frame = bytes(data[16 : 16 + n - 1]).decode("utf-8", "replace")
            off = 16 + n
            off += -(off - 4) % 4
            m = int.from_bytes(data[off : off + 4], order)
            child = bytes(data[off + 4 : off + 3 + m]).decode("utf-8", "replace")
            return frame, child
        except (IndexError, ValueError):
            return "?", "?"

    def problem(self, data: bytes) -> str:
        """The refusal's text, naming the frames found and the ones expected."""
        frame, child = self.frames(data)
        return (f"frames {frame!r} -> {child!r}, expected {self.frame_id!r} -> {self.child_frame_id!r} "
                "(parameters *frame_id, *child_frame_id)")


class OdometryInput:
    """One odometry input of a node: the frames it must carry and its axes (``ned_frd`` / ``enu_flu``).

    Built from a node's ``<role>_frame_id``, ``<role>_child_frame_id`` and ``<role>_convention``
    parameters (:meth:`of`); :meth:`read` is the one place where a serialized Odometry becomes a
    NED/FRD pose and twist or a refusal, for the controller, the monitor and the link alike.
    """

    def __init__(self, frame_id: str, child_frame_id: str, convention: str) -> None:
        self.frames = FrameCheck(frame_id, child_frame_id)
        self.enu = convention == "enu_flu"

    @classmethod
    def of(cls, values: dict[str, Any], role: str) -> OdometryInput:
        """The input of ``role`` (``master`` or ``slave``) from the node's parameter values."""
        return cls(values[f"{role}_frame_id"], values[f"{role}_child_frame_id"], values[f"{role}_convention"])

    def read(self, data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...], str | None]:
        """``(stamp_ns, pose, twist, problem)`` of serialized ``data``, pose and twist in NED/FRD;
        ``problem`` says why the message cannot be used (wrong frames, not a state), None if it can."""
        ns, pose, twist = cdr.decode_odometry(data)
        if not self.frames.ok(data):
            # Never mixed silently: a state in another frame would steer the slave wrongly.
            return ns, pose, twist, self.frames.problem(data)
        if self.enu:
            pose, twist = swap_pose_twist(pose, twist)
        return ns, pose, twist, odometry_problem(pose, twist)


def _cdr_str(s: str) -> bytes:
    raw = s.encode("utf-8") + b"\0"
    return len(raw).to_bytes(4, "little") + raw


def offset_of_pose(msg: Any, frame_id: str) -> tuple[tuple[float, float, float, float], int, str | None]:
    """A standoff goal from a ``geometry_msgs/PoseStamped`` (``auv_s/sync/offset``): the offset
    ``(x, y, z, yaw)`` in AUV-M's heading frame, the stamp to apply it from (ns; 0 = at once), and
    the problem if the message is refused (frame, quaternion; the offset itself is the core's)."""
    p, q = msg.pose.position, msg.pose.orientation
    ns = stamp_to_ns(msg.header.stamp)
    off = (float(p.x), float(p.y), float(p.z), 0.0)
    if msg.header.frame_id not in (frame_id, ""):
        return off, ns, f"frame_id must be {frame_id!r} (AUV-M's body frame), got {msg.header.frame_id!r}"
    quat = (float(q.x), float(q.y), float(q.z), float(q.w))
    if not all(math.isfinite(v) for v in quat) or abs(math.sqrt(sum(v * v for v in quat)) - 1.0) > 1e-3:
        return off, ns, f"orientation must be a unit quaternion, got {list(quat)}"
    _, _, yaw = quaternion_to_attitude(*quat)
    return (off[0], off[1], off[2], yaw), ns, None


def pose_of_offset(msg: Any, offset: Sequence[float], frame_id: str, stamp_ns: int) -> Any:
    """Fill the ``PoseStamped`` ``msg`` with the goal ``offset`` (inverse of :func:`offset_of_pose`)."""
    msg.header.frame_id = frame_id
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in offset[:3])
    half = 0.5 * float(offset[3])
    msg.pose.orientation.x, msg.pose.orientation.y = 0.0, 0.0
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(half), math.cos(half)
    return msg
