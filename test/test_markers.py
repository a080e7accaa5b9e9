"""The 3-D view: the markers node's MarkerArrays, decoded from a recorded bag, against the odometry.

The bag is the session's recorded lockstep run (``conftest.lockstep_run``: the launcher spawns the
markers node). It is read with rosbags from the schemas the recorder wrote (``bag/msgdefs``), so a
wrong MarkerArray definition fails here too. A second test feeds the node alone malformed and bad
odometry from a tap and checks every one is refused, counted and never drawn.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros.conversions import seconds_to_ns, state_to_pose_twist
from auv_sync_ros.ros.markers import MarkersSettings, Throttle, Trail
from auv_sync_ros.ros.protocol import STATS_PREFIX
from test.faults.injector import BAD_ODOMETRY_KINDS, bad_odometry, wait_until_quiet
from test.faults.tap import Tap

SETTINGS = MarkersSettings()
PERIOD_NS = seconds_to_ns(SETTINGS.period)
TRAIL_NS = seconds_to_ns(SETTINGS.trail_period)
ROLES = {T.ODOM_MASTER: "master", T.ODOM_SLAVE: "slave"}
HULL = {"master": SETTINGS.master_hull, "slave": SETTINGS.slave_hull}


def _earth_frame() -> str:
    """The earth frame the plants publish (their ``frame_id`` parameter, as the launcher sets it)."""
    frames = {P.scenario_values(Scenario(), "plant", role=r)["frame_id"] for r in ("master", "slave")}
    assert len(frames) == 1, frames
    return frames.pop()


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _read_bag(bag: Path) -> tuple[dict[tuple[str, int], Any], list[Any]]:
    from rosbags.highlevel import AnyReader

    odom: dict[tuple[str, int], Any] = {}
    arrays = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic in (*ROLES, T.MARKERS)]
        for con, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, con.msgtype)
            if con.topic == T.MARKERS:
                arrays.append(msg)
            else:
                odom[(con.topic, _ns(msg.header.stamp))] = msg
    return odom, arrays


def _xyz(p: Any) -> tuple[float, float, float]:
    return (p.x, p.y, p.z)


@pytest.mark.graph
def test_markers_in_the_bag_match_the_odometry(lockstep_run: Any) -> None:
    assert lockstep_run.error is None, lockstep_run.error
    odom, arrays = _read_bag(lockstep_run.bag)
    frame = _earth_frame()
    duration_ns = seconds_to_ns(lockstep_run.scenario.duration)
    # One per 0.1 s of sim time, at exactly t = 0, 0.1, ..., 20 s: 10 Hz, decided on the stamps.
    stamps = [_ns(a.markers[0].header.stamp) for a in arrays]
    assert stamps == list(range(0, duration_ns + 1, PERIOD_NS)), stamps[:5]
    worst = 0.0
    for a, ns in zip(arrays, stamps, strict=True):
        by_ns = {m.ns: m for m in a.markers}
        assert set(by_ns) == {"master/hull", "slave/hull", "master/trail", "slave/trail", "e1"}
        assert all(m.header.frame_id == frame and _ns(m.header.stamp) == ns for m in a.markers)
        pos = {}
        for topic, role in ROLES.items():
            o = odom[(topic, ns)]
            assert o.header.frame_id == frame
            pose = o.pose.pose
            hull = by_ns[f"{role}/hull"]
            assert hull.type == 2  # SPHERE scaled to an ellipsoid along body x
            assert (hull.scale.x, hull.scale.y, hull.scale.z) == (HULL[role][0], HULL[role][1], HULL[role][1])
            got = (*_xyz(hull.pose.position), *_xyz(hull.pose.orientation), hull.pose.orientation.w)
            want = (*_xyz(pose.position), *_xyz(pose.orientation), pose.orientation.w)
            worst = max(worst, *(abs(g - w) for g, w in zip(got, want, strict=True)))
            pos[role] = _xyz(pose.position)
            # The trail: the positions at t_j = 0, 0.5, 1, ... s up to 60 s back, then the current one.
            trail = [_xyz(p) for p in by_ns[f"{role}/trail"].points]
            first = max(0, ns - seconds_to_ns(SETTINGS.trail_duration))
            past = [_xyz(odom[(topic, t)].pose.pose.position)
                    for t in range(-(-first // TRAIL_NS) * TRAIL_NS, ns + 1, TRAIL_NS)]  # fmt: skip
            if past[-1] != pos[role]:
                past.append(pos[role])
            assert trail == past, (role, ns)
        arrow = by_ns["e1"]
        assert arrow.type == 0 and [_xyz(p) for p in arrow.points] == [pos["master"], pos["slave"]]
    assert worst == 0.0, f"hull pose differs from the odometry by {worst}"
    # A leaf: it read every state (the zero-loss accounting of the graph includes it).
    st = lockstep_run.graph.stats["markers"]
    n = round(lockstep_run.scenario.duration / lockstep_run.scenario.dt) + 1
    assert st["received"] == {T.ODOM_MASTER: n, T.ODOM_SLAVE: n}
    assert st["published"] == {T.MARKERS: len(arrays)} and "rejected" not in st


def test_throttle_takes_the_first_stamp_of_each_bin_once_accepted() -> None:
    th = Throttle(100)
    assert th.due("a", 0)
    th.take("a", 0)
    assert not th.due("a", 50) and th.due("b", 50) and th.due("a", 130)
    assert th.due("a", 130)  # not taken (a refused state): the bin stays open
    th.take("a", 150)
    assert not th.due("a", 199) and th.due("a", 200)


def test_trail_keeps_one_point_per_period_within_its_duration() -> None:
    tr = Trail(period_ns=10, duration_ns=30)
    for ns in range(0, 100, 5):
        tr.add(ns, (float(ns), 0.0, 0.0))
    assert [ns for ns, _ in tr.points] == [70, 80, 90]
    assert tr.line((95.0, 0.0, 0.0))[-1] == (95.0, 0.0, 0.0) and len(tr.line((90.0, 0.0, 0.0))) == 3
    off = Trail(period_ns=10, duration_ns=0)
    off.add(0, (0.0, 0.0, 0.0))
    assert off.line((1.0, 0.0, 0.0)) == []


def _stats(out: str) -> dict[str, Any]:
    lines = [ln for ln in out.splitlines() if ln.startswith(STATS_PREFIX)]
    assert lines, out
    return json.loads(lines[-1].split(" ", 1)[1])


def _feed(frame: str, child: dict[str, str], n_bins: int) -> tuple[list[tuple[str, bytes]], dict[str, int]]:
    """Good states of both vehicles at 100 Hz over ``n_bins`` periods, and bad ones ahead of them.

    Ahead of each bin's first good state (bin 0 aside), on one stream (alternating), one bad
    message: every kind of :func:`bad_odometry`, a message cut after its encapsulation header, one
    cut inside its body. In the last bin the slave's state is valid but in another earth frame.
    Returns the messages in publishing order and how many of each stream must be refused.
    """
    sc = Scenario()
    x0 = {T.ODOM_MASTER: sc.x0_master, T.ODOM_SLAVE: sc.x0_slave}
    enc = {t: cdr.OdometryEncoder(frame, child[t]) for t in ROLES}
    kinds = (*BAD_ODOMETRY_KINDS, "header_only", "cut_body")
    dt_ns = seconds_to_ns(sc.dt)
    out: list[tuple[str, bytes]] = []
    refused = dict.fromkeys(ROLES, 0)
    for k in range(n_bins * PERIOD_NS // dt_ns):
        ns, b = k * dt_ns, k * dt_ns // PERIOD_NS
        opens = ns % PERIOD_NS == 0
        for topic in ROLES:
            good = enc[topic].encode(ns, *state_to_pose_twist(x0[topic]))
            if opens and b >= 1 and (topic == T.ODOM_SLAVE) == (b % 2 == 0):
                kind = kinds[(b - 1) % len(kinds)]
                if kind == "header_only":
                    bad = good[:4]
                elif kind == "cut_body":
                    bad = good[:60]
                else:
                    bad = serialize_message(bad_odometry(kind, x0[topic], ns, frame, child[topic]))
                out.append((topic, bad))
                refused[topic] += 1
            if opens and b == n_bins - 1 and topic == T.ODOM_SLAVE:
                good = cdr.OdometryEncoder("odom", child[topic]).encode(ns, *state_to_pose_twist(x0[topic]))
                refused[topic] += 1
            out.append((topic, good))
    return out, refused


@pytest.mark.graph
def test_bad_odometry_never_crashes_the_markers_node(domain: int, ros_env: dict[str, str]) -> None:
    from visualization_msgs.msg import MarkerArray

    frame = _earth_frame()
    child = {t: P.scenario_values(Scenario(), "plant", role=r)["child_frame_id"] for t, r in ROLES.items()}
    n_bins = 12
    feed, refused = _feed(frame, child, n_bins)
    assert set(refused.values()) == {6}  # both streams, every kind of bad input
    with Tap(domain, capture=(T.MARKERS,), publish=tuple(ROLES)) as tap:
        # Reliable, as the launcher makes it: the node's own default (best effort) may drop a burst.
        reliable = [a for t in ROLES for a in ("-p", f"qos_overrides.{t}.subscription.reliability:=reliable")]
        node = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.nodes.markers", "--ros-args", *reliable],
                                env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
        try:
            # The first good pair (bin 0) until it is drawn: then the node hears both streams.
            assert tap.handshake(feed[:2], T.MARKERS, timeout=60.0), "the markers node never drew"
            for topic, data in feed[2:]:
                tap.publish(topic, data, match_timeout=60.0)
            wait_until_quiet(lambda: len(tap.captured[T.MARKERS]), 1.0, 30.0)
        finally:
            time.sleep(0.2)
            node.send_signal(signal.SIGINT)
            out, err = node.communicate(timeout=30)
    assert node.returncode == 0, err
    assert "Traceback" not in err, err
    st = _stats(out)
    assert st["rejected"] == refused, (st, err)
    # Every bin drawn once from its good pair, but the last, whose slave state was in another frame.
    arrays = [deserialize_message(data, MarkerArray) for _, data in tap.captured[T.MARKERS]]
    drawn = sorted(_ns(a.markers[0].header.stamp) for a in arrays)
    assert drawn == [b * PERIOD_NS for b in range(n_bins - 1)], drawn
    assert st["published"] == {T.MARKERS: n_bins - 1}
    assert "refused odometry on" in err and "'odom' differs" in err
