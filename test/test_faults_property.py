"""Property test (fault table rows 2-4): random and adversarial odometry never yields a bad command.

The controller node exposes no pure (Odometry, Odometry) -> command function (its callbacks live on
an rclpy node), so this drives the exact chain its ``_on_state``/``_step`` run: the serialized
message (``rclpy.serialization``, as it arrives with ``raw=True``) -> ``interface.cdr.decode_odometry`` ->
``ros.conversions.odometry_problem`` -> ``pose_twist_to_state`` (yaw unwrapped per topic) ->
``core.make_controller(...).step``. Whatever the two messages hold (NaN, Inf, huge or
subnormal numbers, non-unit quaternions, pitch at or past 90 deg, envelope violations), either the
pair is refused before it can reach the controller, or the command is finite and within bounds
and the weights stay finite and within their limit. Sequences carry the weights from step to step
as the node does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from auv_sync_ros.core import THETA_LIMIT, Scenario, make_controller
from auv_sync_ros.interface import cdr
from auv_sync_ros.ros.conversions import (
    MAX_POSITION,
    MAX_SPEED,
    YawUnwrapper,
    attitude_to_quaternion,
    odometry_problem,
    pose_twist_to_state,
)
from test.faults.injector import odometry_msg

SC = Scenario()


def command_path(ctrl: object):  # type: ignore[no-untyped-def]
    """The controller node's input path: (t, Odometry_M, Odometry_S, weights) -> (StepResult | None, weights).

    Refused pairs return ``(None, state)``: nothing of them reaches ``step`` or the weights.
    """
    unwrap_m, unwrap_s = YawUnwrapper(), YawUnwrapper()

    def step(t: float, om: Odometry, os_: Odometry, state: object) -> tuple[object, object]:
        _, pm, tm = decoded(om)
        _, ps, ts = decoded(os_)
        if odometry_problem(pm, tm) is not None or odometry_problem(ps, ts) is not None:
            return None, state
        xm = pose_twist_to_state(pm, tm, unwrap_m)
        xs = pose_twist_to_state(ps, ts, unwrap_s)
        res = ctrl.step(t, xm, xs, state)  # type: ignore[attr-defined]
        return res, res.state

    return step

def values_of(msg: Odometry) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """Stamp, pose and twist read straight from the message object (the reference for the decoder)."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return ns, (p.x, p.y, p.z, o.x, o.y, o.z, o.w), (tl.x, tl.y, tl.z, ta.x, ta.y, ta.z)


def decoded(msg: Odometry) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """What the controller node sees: its raw-CDR decoder applied to the serialized message.

    Checked bit for bit against the message object, NaN payloads included, so a decoder that
    misreads a field (frame-id alignment, covariance skip) fails here.
    """
    got = cdr.decode_odometry(serialize_message(msg))
    want = values_of(msg)
    assert got[0] == want[0]
    for a, b in zip((*got[1], *got[2]), (*want[1], *want[2]), strict=True):
        assert a == b or (math.isnan(a) and math.isnan(b)), (got, want)
    return got


edge = st.sampled_from([
    0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e300, -1e300, math.inf, -math.inf, math.nan,
    MAX_POSITION, -MAX_POSITION, MAX_POSITION * (1 + 1e-12), MAX_SPEED, -MAX_SPEED, MAX_SPEED * (1 + 1e-12),
])  # fmt: skip
anyfloat = st.one_of(st.floats(allow_nan=True, allow_infinity=True), edge)
position = st.one_of(st.floats(-2 * MAX_POSITION, 2 * MAX_POSITION), anyfloat)
speed = st.one_of(st.floats(-2 * MAX_SPEED, 2 * MAX_SPEED), st.floats(-3.0, 3.0), anyfloat)
near_limit = st.floats(THETA_LIMIT - 1e-3, math.pi / 2 + 1e-3)
theta = st.one_of(st.floats(-math.pi, math.pi), near_limit, near_limit.map(lambda v: -v))


@st.composite
def quaternions(draw: st.DrawFn) -> tuple[float, float, float, float]:
    """Valid attitudes (any pitch, including >= 90 deg), raw 4-vectors, or near-unit ones."""
    kind = draw(st.sampled_from(["attitude", "raw", "scaled"]))
    if kind == "raw":
        return (draw(anyfloat), draw(anyfloat), draw(anyfloat), draw(anyfloat))
    q = attitude_to_quaternion(draw(theta), draw(st.floats(-1e3, 1e3)))
    if kind == "scaled":
        k = draw(st.sampled_from([1 + 1e-7, 1 - 1e-7, 1 + 1e-5, 0.5, 2.0, 0.0]))
        q = (q[0] * k, q[1] * k, q[2] * k, q[3] * k)
    return q


@st.composite
def odometries(draw: st.DrawFn, near: Sequence[float] | None = None) -> Odometry:
    """An adversarial Odometry; with ``near``, most fields are small offsets from that state."""
    msg = Odometry()
    # Frame ids of any length move every later field's CDR alignment.
    msg.header.frame_id = draw(st.text(max_size=12))
    msg.child_frame_id = draw(st.text(max_size=12))
    msg.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    p = msg.pose.pose.position
    if near is not None and draw(st.booleans()):
        off = st.floats(-20.0, 20.0)
        p.x, p.y, p.z = near[0] + draw(off), near[1] + draw(off), near[2] + draw(off)
    else:
        p.x, p.y, p.z = draw(position), draw(position), draw(position)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = draw(quaternions())
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    tl.x, tl.y, tl.z = draw(speed), draw(speed), draw(speed)
    ta.x, ta.y, ta.z = draw(speed), draw(speed), draw(speed)
    return msg


def _finite_fields(msg: Odometry) -> bool:
    _, pose, twist = values_of(msg)
    return all(math.isfinite(v) for v in (*pose, *twist))


def _check_result(name: str, res: object) -> None:
    limit = SC.wrench_limit
    gamma = SC.osm_adp.gamma if name == "osm_adp" else SC.adp.gamma
    wrench = res.wrench  # type: ignore[attr-defined]
    tau = res.tau  # type: ignore[attr-defined]
    weights = res.state.weights  # type: ignore[attr-defined]
    wl = SC.osm_adp.weight_limit if name == "osm_adp" else SC.adp.weight_limit
    assert all(math.isfinite(v) for v in wrench), wrench
    assert all(abs(v) <= m for v, m in zip(wrench, limit, strict=True)), (wrench, limit)
    assert all(math.isfinite(v) for v in tau), tau
    if name == "osm_adp":
        assert all(abs(v) < g for v, g in zip(tau, gamma, strict=True)), (tau, gamma)
    else:
        assert all(abs(v) <= g for v, g in zip(tau, gamma, strict=True)), (tau, gamma)
    assert all(math.isfinite(v) and abs(v) <= wl for v in weights), weights


@pytest.mark.slow  # 400 examples: 8-16 s of CPU per controller on an idle machine
@pytest.mark.parametrize("name", ["osm_adp", "adp"])
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_adversarial_odometry_never_gives_a_bad_command(name: str, data: st.DataObject) -> None:
    ctrl = make_controller(name, SC)  # type: ignore[arg-type]
    state = ctrl.initial_state()
    path = command_path(ctrl)
    steps = data.draw(st.integers(1, 6), label="steps")
    t = data.draw(st.floats(0.0, 1e4), label="t0")
    near = SC.x0_master
    for _ in range(steps):
        om = data.draw(odometries(near), label="master")
        os_ = data.draw(odometries(near), label="slave")
        refused = any(odometry_problem(*values_of(m)[1:]) is not None for m in (om, os_))
        # The plausibility check must catch every non-finite field: nothing else guards the core.
        if not (_finite_fields(om) and _finite_fields(os_)):
            assert refused
        res, state_next = path(t, om, os_, state)
        if refused:
            assert res is None, "a refused state reached the controller"
            assert state_next == state, "a refused state changed the weights"
        else:
            assert res is not None
            _check_result(name, res)
            state = state_next
        t += SC.dt


@pytest.mark.parametrize("name", ["osm_adp", "adp"])
@settings(max_examples=200, deadline=None)
@given(
    offset=st.lists(st.floats(-1e5, 1e5), min_size=5, max_size=5),
    rates=st.lists(st.floats(-MAX_SPEED, MAX_SPEED), min_size=5, max_size=5),
    pitch=st.floats(-THETA_LIMIT + 1e-9, THETA_LIMIT - 1e-9),
    t=st.floats(0.0, 1e3),
)
def test_plausible_but_extreme_states_give_bounded_commands(
    name: str, offset: list[float], rates: list[float], pitch: float, t: float
) -> None:
    """States the check accepts, pushed to its limits: |s| >> rho (the envelope guard), pitch near 85 deg."""
    ctrl = make_controller(name, SC)  # type: ignore[arg-type]
    xm = SC.x0_master
    xs = (xm[0] + offset[0], xm[1] + offset[1], xm[2] + offset[2], pitch, offset[4] * 1e-3, *rates)
    om = odometry_msg(xm, 0, "world_ned", "auv_m/base_link_frd")
    os_ = odometry_msg(xs, 0, "world_ned", "auv_s/base_link_frd")
    # Only the |theta| check may trip here, within rounding of the limit.
    if odometry_problem(*values_of(os_)[1:]) is not None:
        assert abs(pitch) > THETA_LIMIT - 1e-6
        return
    res, _ = command_path(ctrl)(t, om, os_, ctrl.initial_state())
    assert res is not None
    _check_result(name, res)
    if name == "osm_adp" and max(abs(o) for o in offset[:3]) > 10.0 * max(SC.osm_adp.rho0):
        assert res.guard, "|s| far beyond rho must go through the documented guard"
