"""The live view (`auv-sync launch --foxglove`): a real WebSocket client speaking foxglove.sdk.v1.

A realtime graph with the foxglove node; a client (``bench/liveview.Client``, the ``websockets``
package) reads serverInfo and the advertised channels (every topic of the table, ``cdr`` with its
``ros2msg`` schema, the layout's topics among them), subscribes, and decodes the MessageData
frames' CDR with the project's codec (odometry, wrench) and rclpy (markers, diagnostics). Then a
lockstep mission with the live view and a client on every channel: it runs to the end (the live
view is a leaf) and the client gets the loop's topics. The latency and the real-time factor ratio
are measured by ``auv-sync bench`` (``bench/liveview.py``), not here.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest

from auv_sync_ros.bag.msgdefs import full_definition
from auv_sync_ros.bench.liveview import Client, free_port, lockstep_with_view, wrench_stamps
from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from test.conftest import lease_test_domain
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph

LAYOUT = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
WANTED = (T.ODOM_SLAVE, T.MARKERS, T.DIAGNOSTICS, T.WRENCH_CMD)


def _layout_topics() -> set[str]:
    return set(re.findall(r'"(/[a-z_/]+?)(?:\.|")', LAYOUT.read_text(encoding="utf-8"))) & set(T.TOPICS)


def test_live_view_serves_every_topic_decodably() -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    from auv_sync_ros.launch import Graph

    lease = lease_test_domain()
    port = free_port()
    graph = Graph(replace(Scenario(), duration=600.0), mode="realtime", record_dir=None,
                  domain_id=lease.domain_id, foxglove=port)  # fmt: skip
    client = Client(port, WANTED, seconds=8.0)
    try:
        graph.start()
        client.start()
        graph.wait_ready(90.0)
        client.join(120.0)
    finally:
        graph.stop()
        lease.release()
    assert client.error is None, repr(client.error)
    assert_clean_exit(graph)
    assert client.subprotocol == "foxglove.sdk.v1"
    assert client.info.get("op") == "serverInfo"
    # every topic of the table, cdr with the full ros2msg definition the bags carry
    assert set(client.channels) == set(T.TOPICS)
    for name, c in client.channels.items():
        t = T.TOPICS[name]
        assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", t.type_name), c
        assert c["schema"] == full_definition(t.type_name)
    assert _layout_topics() and _layout_topics() <= set(client.channels)  # the layout's panels have data
    got: dict[str, list[tuple[int, int, bytes]]] = {t: [] for t in WANTED}
    for rx, topic, log_time, payload in client.frames:
        got[topic].append((rx, log_time, payload))
    assert all(got[t] for t in WANTED), {t: len(v) for t, v in got.items()}
    odom = [(rx, cdr.decode_odometry(p)) for rx, _, p in got[T.ODOM_SLAVE]]
    stamps = [o[0] for _, o in odom]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert all(len(o[1]) == 7 and len(o[2]) == 6 for _, o in odom)
    assert all(len(cdr.decode_wrench(p)[1]) == 6 for _, _, p in got[T.WRENCH_CMD])
    markers = deserialize_message(got[T.MARKERS][-1][2], MarkerArray)
    assert {m.ns for m in markers.markers} >= {"master", "slave"} or len(markers.markers) >= 3, markers
    diag = deserialize_message(got[T.DIAGNOSTICS][-1][2], DiagnosticArray)
    assert diag.status and all(s.name for s in diag.status)


def test_a_lockstep_mission_with_the_live_view_runs_to_the_end() -> None:
    """The live view is a leaf: the lockstep mission completes with it (and a client on every
    channel), the controller commands every sample, and the client receives the loop's topics."""
    sc = replace(Scenario(), duration=5.0)
    lease = lease_test_domain()
    try:
        graph, client = lockstep_with_view(sc, True, lease.domain_id)
    finally:
        lease.release()
    assert_clean_exit(graph)
    assert client is not None and client.error is None, repr(client and client.error)
    assert graph.stats["controller"]["published"][T.WRENCH_CMD] == sc.steps + 1
    got = {topic for _, topic, _, _ in client.frames}
    assert {T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS, T.CLOCK} <= got, got
    # Best effort by design: how many frames arrive depends on the load (a benchmark figure,
    # liveview.lockstep_wrench_share); what must hold is that they arrive in order over the whole
    # mission: from its first second and its last.
    stamps = wrench_stamps(client)
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps), "frames out of order or repeated"
    assert stamps[0] <= 1e9 and stamps[-1] >= (sc.duration - 1.0) * 1e9, (stamps[0], stamps[-1], len(stamps))
