"""Units of the interoperability layer: names in namespaces, the graph's QoS overrides, axis
conventions and frame checks (no DDS)."""

from __future__ import annotations

import math
import random

import pytest

from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import protocol
from auv_sync_ros.ros.conversions import (
    FrameCheck,
    pose_twist_to_state,
    quaternion_to_attitude,
    state_to_pose_twist,
    swap_force_torque,
    swap_pose_twist,
)


def test_names_relative_but_the_clock() -> None:
    assert T.rel(T.ODOM_MASTER) == "auv_m/odom" and T.rel(T.DIAGNOSTICS) == "diagnostics"
    assert T.rel(T.CLOCK) == "/clock"
    assert T.in_namespace(T.ODOM_SLAVE, "/team_a") == "/team_a/auv_s/odom"
    assert T.in_namespace(T.ODOM_SLAVE, "/") == T.ODOM_SLAVE
    assert T.in_namespace(T.CLOCK, "/team_a") == "/clock"  # remapped, not namespaced
    assert T.clock_remap("/team_a") == ["-r", "/clock:=/team_a/clock"] and T.clock_remap("") == []
    assert T.check_namespace("team_a") == "/team_a" == T.check_namespace("/team_a/")
    assert T.check_namespace("a/b_2") == "/a/b_2" and T.check_namespace("") == ""
    for bad in ("9team", "team-a", "a//b", "a b"):
        with pytest.raises(ValueError, match="not a ROS namespace"):
            T.check_namespace(bad)


def test_graph_overrides_make_every_table_subscription_reliable() -> None:
    from auv_sync_ros.ros.qos import graph_overrides

    ctrl = graph_overrides("controller", "/team_a", lockstep=True)
    ns = "qos_overrides./team_a"
    assert ctrl == {f"{ns}/auv_m/odom.subscription.reliability": "reliable",
                    f"{ns}/auv_s/odom.subscription.reliability": "reliable",
                    f"{ns}/auv_s/sync/offset.subscription.reliability": "reliable"}  # fmt: skip
    # Its /clock reader is rclpy's time source, which takes no override; the plants' is their own.
    assert "qos_overrides./clock.subscription.reliability" in graph_overrides("auv_s_plant", "/", True)
    # The clock reads the monitor's progress in lockstep only.
    assert "qos_overrides./sync/progress.subscription.reliability" in graph_overrides("clock", "/", True)
    # Realtime: every subscription keeps its best-effort default (an outside sensor-data writer matches).
    for node in (*T.NODES, T.RECORDER):
        assert graph_overrides(node, "/", False, graph=(*T.NODES, T.RECORDER)) == {}, node
    old = graph_overrides("auv_s_plant", "/", True, durability="transient_local")
    assert old["qos_overrides./auv_s/odom.publisher.durability"] == "transient_local"
    assert old["qos_overrides./auv_s/wrench_cmd.subscription.durability"] == "transient_local"


def test_observers_round_trip() -> None:
    text = protocol.observers_text({T.WRENCH_CMD: 1, T.ODOM_MASTER: 2})
    assert protocol.parse_observers(text + " junk =x") == {T.WRENCH_CMD: 1, T.ODOM_MASTER: 2}


def test_enu_flu_conversion_exact_and_its_own_inverse() -> None:
    rng = random.Random(11)
    for _ in range(200):
        x = [rng.uniform(-50, 50) for _ in range(3)] + [rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)]
        x += [rng.uniform(-2, 2) for _ in range(5)]
        pose, twist = state_to_pose_twist(x)
        enu, flu = swap_pose_twist(pose, twist)
        assert enu[:3] == (pose[1], pose[0], -pose[2])  # exact: a swap and a sign
        assert flu == (twist[0], -twist[1], -twist[2], twist[3], -twist[4], -twist[5])
        back = pose_twist_to_state(*swap_pose_twist(enu, flu))
        diff = [abs(a - b) for a, b in zip(back, x, strict=True)]
        diff[4] = abs(math.remainder(back[4] - x[4], 2 * math.pi))
        assert max(diff) < 1e-13
    # NED yaw 0 (north) is ENU yaw pi/2; pitch nose-up (FRD +theta) stays nose-up in FLU (-pitch about y).
    pose, twist = state_to_pose_twist((0, 0, 0, 0.3, 0.0, 0, 0, 0, 0, 0))
    roll, pitch, yaw = quaternion_to_attitude(*swap_pose_twist(pose, twist)[0][3:])
    assert (roll, pitch, yaw) == pytest.approx((0.0, -0.3, math.pi / 2), abs=1e-12)
    ft = (1.0, 2.0, 3.0, 0.0, 5.0, 6.0)
    assert swap_force_torque(ft) == (1.0, -2.0, -3.0, 0.0, -5.0, -6.0)
    assert swap_force_torque(swap_force_torque(ft)) == ft


def test_frame_check_names_both_frames() -> None:
    pose, twist = state_to_pose_twist((0,) * 10)
    data = cdr.OdometryEncoder("odom", "auv_m/base_link").encode(7, pose, twist)
    assert FrameCheck("odom", "auv_m/base_link").ok(data)
    for frame, child in (("world_ned", "auv_m/base_link"), ("odom", "auv_m/base_link_frd"), ("odo", "m")):
        check = FrameCheck(frame, child)
        assert not check.ok(data)
        assert check.problem(data) == (f"frames 'odom' -> 'auv_m/base_link', expected {frame!r} -> {child!r} "
                                       "(parameters *frame_id, *child_frame_id)")  # fmt: skip
