"""The QoS compatibility table of docs/ros-interface.md, live: one row per case.

Our nodes run alone (installed executables, no launcher: their own default QoS), each row in its
own namespace of one domain so the rows run side by side; the other side is an outside rclpy
node with the standard profiles (:mod:`test.faults.outside`). Each row checks the DDS match and
what the node did with the messages (refused NaN states and commands, steps on the clock, samples
received by the outside subscriber).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import topics as T
from test.faults.graphs import assert_clean_exit
from test.faults.injector import odometry_msg
from test.faults.outside import Outside, start_node, wait_matched

pytestmark = pytest.mark.graph

N_BAD = 20
NAN_STATE = (math.nan, *Scenario().x0_master[1:])

# (row, outside publisher profile, node, topic, extra --ros-args, matched?)
INPUT_ROWS = (
    ("odom_default", "default", "controller", T.ODOM_MASTER, (), True),
    ("odom_sensor", "sensor_data", "controller", T.ODOM_MASTER, (), True),
    ("odom_latched", "transient_local", "controller", T.ODOM_MASTER, (), True),
    # The launcher makes the graph's own subscriptions reliable: then a best-effort writer is not matched.
    ("odom_sensor_reliable", "sensor_data", "controller", T.ODOM_MASTER,
     ("-p", "qos_overrides./odom_sensor_reliable/auv_m/odom.subscription.reliability:=reliable"), False),
    ("cmd_default", "default", "plant", T.WRENCH_CMD, ("-p", "role:=slave"), True),
    ("cmd_sensor", "sensor_data", "plant", T.WRENCH_CMD, ("-p", "role:=slave"), True),
    ("clock_clockqos", "clock", "plant", T.CLOCK, (), True),
    ("clock_default", "default", "plant", T.CLOCK, (), True),
)  # fmt: skip


def _ns_args(row: str) -> tuple[str, ...]:
    # Each row in its own namespace; its clock too (as the launcher does for a namespaced graph).
    return ("-r", f"__ns:=/{row}", *T.clock_remap(f"/{row}"))


def test_compatibility_table(domain: int, tmp_path: Path) -> None:
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    from test.faults.injector import ns_to_stamp

    runs = {row: start_node(node, domain, tmp_path / f"{row}.log", *_ns_args(row), *extra)
            for row, _, node, topic, extra, _ in INPUT_ROWS}  # fmt: skip
    results: dict[str, tuple[int, dict]] = {}
    with Outside(domain) as out:
        # Our publishers x outside subscribers (the controller of row 1: its watchdog publishes
        # zero wrenches at 100 Hz while it has no state).
        ns = "/odom_default"
        subs = {p: out.subscription(WrenchStamped, T.in_namespace(T.WRENCH_CMD, ns), p, key=p)
                for p in ("default", "sensor_data", "transient_local")}  # fmt: skip
        pubs = {}
        for row, profile, _, topic, _, _ in INPUT_ROWS:
            msg_type = {T.ODOM_MASTER: Odometry, T.WRENCH_CMD: WrenchStamped, T.CLOCK: Clock}[topic]
            # The clock of a row is remapped into its namespace, like the launcher's.
            name = f"/{row}{T.CLOCK}" if topic == T.CLOCK else T.in_namespace(topic, f"/{row}")
            pubs[row] = out.publisher(msg_type, name, profile)
        matched = {row: wait_matched(pubs[row], 1, timeout=20.0 if want else 5.0)
                   for row, *_, want in INPUT_ROWS}  # fmt: skip
        for row, _, _, topic, _, _ in INPUT_ROWS:
            for k in range(N_BAD):
                if topic == T.ODOM_MASTER:
                    msg = odometry_msg(NAN_STATE, k * 10_000_000, T.FRAME_WORLD, T.FRAME_MASTER)
                elif topic == T.WRENCH_CMD:
                    msg = WrenchStamped()
                    msg.header.stamp = ns_to_stamp(k * 10_000_000)
                    msg.wrench.force.x = math.nan
                else:
                    msg = Clock()
                    msg.clock = ns_to_stamp(k * 10_000_000)
                pubs[row].publish(msg)
                time.sleep(0.002)  # a best-effort writer does not queue for a slow reader
        time.sleep(1.0)
        # A slow discovery (a loaded machine) may match after the wait above: count it then.
        matched = {row: max(n, pubs[row].get_subscription_count()) for row, n in matched.items()}
        got = {p: len(out.got(p)) for p in subs}
        sub_matched = {p: s.get_publisher_count() for p, s in subs.items()}
    for row, run in runs.items():
        results[row] = (run.stop(), run.stats())
    table = []
    for row, profile, node, topic, _, want in INPUT_ROWS:
        code, st = results[row]
        text = runs[row].output()
        assert code == 0, f"{row}: exit {code}: {text[-500:]}"
        received = st.get("received", {}).get(topic, 0)
        rejected = st.get("rejected", {}).get(topic, 0)
        table.append(f"{row}: {profile} -> {node} {topic}: matched {matched[row]}, received {received}, "
                     f"refused {rejected}, published {st.get('published', {})}")  # fmt: skip
        assert (matched[row] >= 1) == want, table[-1]
        if not want:
            assert received == 0, table[-1]
        elif topic == T.CLOCK:
            # The plant follows the outside clock: it publishes the states up to the last time.
            odom = T.ODOM_MASTER
            assert received >= 1 and st["published"].get(odom, 0) >= 2, table[-1]
        else:
            # Every NaN reached the fault handling: refused, counted, a WARN naming it.
            assert received >= N_BAD - 2 and rejected == received, table[-1]
            assert "non-finite" in text and "WARN" in text, text[-800:]
    table += [f"our /auv_s/wrench_cmd -> outside {p} subscriber: matched {sub_matched[p]}, received {got[p]}"
              for p in subs]  # fmt: skip
    print("\n".join(table))
    assert sub_matched["default"] == 1 and got["default"] > 0
    assert sub_matched["sensor_data"] == 1 and got["sensor_data"] > 0
    # A transient-local reader asks for more than a volatile writer offers: no match, nothing received.
    assert sub_matched["transient_local"] == 0 and got["transient_local"] == 0


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_sensor_data_publisher_in_the_launchers_graph(domain: int, tmp_path: Path, mode: str) -> None:
    """Issue 19.3, live: in realtime the graph's subscriptions keep their best-effort default, so an
    outside ``qos_profile_sensor_data`` writer of ``/auv_m/odom`` reaches the controller (its NaN
    states refused and counted); in lockstep they are reliable (that writer is not matched) and the
    loop loses nothing."""
    from nav_msgs.msg import Odometry

    from auv_sync_ros.launch import Graph

    duration = 8.0 if mode == "realtime" else 3.0
    g = Graph(duration=duration, mode=mode, domain_id=domain, work_dir=tmp_path / "graph", markers=False)
    with Outside(domain) as out:
        pub = out.publisher(Odometry, T.ODOM_MASTER, "sensor_data")
        try:
            g.start()
            g.wait_ready(60.0)
            matched = wait_matched(pub, 2, timeout=10.0 if mode == "realtime" else 3.0)
            for k in range(N_BAD):
                pub.publish(odometry_msg(NAN_STATE, k * 10_000_000, T.FRAME_WORLD, T.FRAME_MASTER))
                time.sleep(0.01)
            matched = max(matched, pub.get_subscription_count())
            g.wait(timeout=120.0)
        finally:
            g.stop()
    assert_clean_exit(g)
    ctrl, plant = g.stats["controller"], g.stats["auv_m_plant"]
    assert ctrl is not None and plant is not None
    refused = ctrl.get("rejected", {}).get(T.ODOM_MASTER, 0)
    print(f"{mode}: sensor-data writer matched {matched} readers; controller refused {refused} NaN states")
    if mode == "realtime":
        assert matched == 2  # the controller and the monitor
        assert refused >= N_BAD - 2
    else:
        assert matched == 0 and refused == 0
        n = round(duration / 0.01) + 1
        assert plant["published"][T.ODOM_MASTER] == n == ctrl["received"][T.ODOM_MASTER]
