"""The live view (`auv-sync launch --foxglove`): a real WebSocket client speaking foxglove.sdk.v1.

A realtime graph with the foxglove node; a client (the ``websockets`` package) reads serverInfo and
the advertised channels (every topic of the table, ``cdr`` with its ``ros2msg`` schema, the
layout's topics among them), subscribes, and decodes the MessageData frames' CDR with the
project's codec (odometry, wrench) and rclpy (markers, diagnostics). Latency publication ->
client is measured against a test tap (a direct DDS reader) on the same odometry, by stamp; then
the lockstep graph's real-time factor with the live view (and a client on every channel) as a
ratio to the same run without it. Both are printed, not asserted (timing lives in benchmarks).
"""

from __future__ import annotations

import json
import re
import socket
import statistics
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from auv_sync_ros.bag.msgdefs import full_definition
from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from test.conftest import lease_test_domain

pytestmark = pytest.mark.graph

LAYOUT = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
WANTED = (T.ODOM_SLAVE, T.MARKERS, T.DIAGNOSTICS, T.WRENCH_CMD)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Client(threading.Thread):
    """A foxglove.sdk.v1 client: advertise, subscribe to ``topics`` (None: all), collect frames."""

    def __init__(self, port: int, topics: tuple[str, ...] | None, seconds: float) -> None:
        super().__init__(daemon=True)
        self.port, self.topics, self.seconds = port, topics, seconds
        self.info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.frames: list[tuple[int, str, int, bytes]] = []  # (monotonic ns, topic, log time, payload)
        self.wall_rx: list[int] = []  # wall receive time - log time (the node's DDS receive), ns
        self.error: BaseException | None = None
        self.subprotocol: str | None = None

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        try:
            deadline = time.monotonic() + 60.0
            while True:  # the node starts its server a moment after the launcher starts it
                try:
                    ws = connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"],
                                 open_timeout=5)  # fmt: skip
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            with ws:
                self.subprotocol = ws.subprotocol
                while len(self.channels) < len(T.TOPICS):
                    msg = json.loads(ws.recv(timeout=30))
                    if msg["op"] == "serverInfo":
                        self.info = msg
                    elif msg["op"] == "advertise":
                        self.channels.update({c["topic"]: c for c in msg["channels"]})
                topics = self.topics or tuple(self.channels)
                by_sub = dict(enumerate(topics, start=1))
                subs = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in by_sub.items()]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                end = time.monotonic() + self.seconds
                while time.monotonic() < end:
                    try:
                        m = ws.recv(timeout=1.0)
                    except TimeoutError:
                        continue
                    except ConnectionClosed:  # the graph stopped
                        break
                    if isinstance(m, bytes) and m[0] == 1:  # MessageData
                        sub = int.from_bytes(m[1:5], "little")
                        log_time = int.from_bytes(m[5:13], "little")
                        self.frames.append((time.monotonic_ns(), by_sub[sub], log_time, m[13:]))
                        self.wall_rx.append(time.time_ns() - log_time)
        except BaseException as exc:  # reported by the test
            self.error = exc


def _layout_topics() -> set[str]:
    return set(re.findall(r'"(/[a-z_/]+?)(?:\.|")', LAYOUT.read_text(encoding="utf-8"))) & set(T.TOPICS)


def test_live_view_serves_every_topic_decodably_and_its_latency() -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    from auv_sync_ros.launch import Graph
    from test.faults.tap import Tap

    lease = lease_test_domain()
    port = _free_port()
    tap = Tap(lease.domain_id, capture=(T.ODOM_SLAVE,))
    graph = Graph(replace(Scenario(), duration=600.0), mode="realtime", record_dir=None,
                  domain_id=lease.domain_id, observers=tap.observers, foxglove=port)  # fmt: skip
    client = Client(port, WANTED, seconds=8.0)
    try:
        graph.start()
        client.start()
        graph.wait_ready(90.0)
        client.join(120.0)
    finally:
        graph.stop()
        tap.close()
        lease.release()
    assert client.error is None, repr(client.error)
    assert all(rc == 0 for rc in graph.exit_codes.values()), graph.exit_codes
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
    # latency publication -> client: the tap (a direct DDS reader) stands for the publication
    tapped = {cdr.decode_odometry(d)[0]: t for t, d in tap.captured[T.ODOM_SLAVE]}
    lat = sorted((rx - tapped[o[0]]) * 1e-6 for rx, o in odom if o[0] in tapped)
    assert len(lat) > 100
    p99 = lat[min(len(lat) - 1, round(0.99 * (len(lat) - 1)))]
    fwd = sorted(v * 1e-6 for v in client.wall_rx)
    print(f"live view latency, {len(lat)} odometry messages, tap (a DDS reader in the test process) -> "
          f"WebSocket client: p50 {statistics.median(lat):.2f} ms, p99 {p99:.2f} ms; foxglove node's "
          f"DDS receive -> client ({len(fwd)} messages): p50 {statistics.median(fwd):.2f} ms, "
          f"p99 {fwd[round(0.99 * (len(fwd) - 1))]:.2f} ms")


def _lockstep_wall(duration: float, foxglove: bool) -> float:
    from auv_sync_ros.launch import Graph

    lease = lease_test_domain()
    port = _free_port()
    graph = Graph(replace(Scenario(), duration=duration), mode="lockstep", record_dir=None,
                  domain_id=lease.domain_id, foxglove=port if foxglove else None)  # fmt: skip
    client = Client(port, None, seconds=duration * 2) if foxglove else None
    try:
        graph.start()
        if client is not None:
            client.start()
            while client.is_alive() and len(client.channels) < len(T.TOPICS):
                time.sleep(0.05)  # the client subscribed to everything before the mission starts
        graph.wait_ready(90.0)
        wall = graph.wait(300.0)
    finally:
        graph.stop()
        lease.release()
    assert all(rc == 0 for rc in graph.exit_codes.values()), graph.exit_codes
    if client is not None:
        assert client.error is None and client.frames, repr(client.error)
    return wall


def test_lockstep_real_time_factor_with_the_live_view_on_and_off() -> None:
    duration = 15.0
    walls: dict[bool, list[float]] = {False: [], True: []}
    for on in (False, True, False, True):  # interleaved: the machine's load drifts
        walls[on].append(_lockstep_wall(duration, foxglove=on))
    off_w, on_w = statistics.median(walls[False]), statistics.median(walls[True])
    print(f"lockstep {duration:g} s, walls off {walls[False]} on {walls[True]}: RTF {duration / off_w:.1f}x "
          f"without the live view, {duration / on_w:.1f}x with it (and a client on every channel): "
          f"ratio {off_w / on_w:.2f}")
