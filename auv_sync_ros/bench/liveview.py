"""Operating a graph (docs/operations.md): the live view's latency and cost, `auv-sync ctl`'s round trip.

``liveview_figures`` (a section of the full ``auv-sync bench``; each graph takes tens of seconds,
so the quick suite lists the figures as not available):

* **latency publication -> WebSocket client**: a realtime graph with the live view
  (``--foxglove``) and a client (:class:`Client`, the ``websockets`` package speaking
  ``foxglove.sdk.v1``) subscribed to every channel; a publisher in a process of its own
  (``python -m auv_sync_ros.bench.liveview``, default QoS, as a foreign node would) writes
  ``auv_s/wrench_allocated`` (read by nobody in a graph without thrusters) with the wall-clock
  publication time as the header stamp; the client decodes the CDR and subtracts that stamp from
  its own wall-clock receive time (same machine, same clock): p50, p99.
* **``auv-sync ctl`` round trip**: in the same graph, ``auv-sync ctl state`` run as a user runs it
  (a process of its own); the service call's round trip it prints (p50).
* **lockstep real-time factor with the live view on / off**: the lockstep graph with the live view
  and a client subscribed to every channel, and without, run alternately (off, on, off, on, ...)
  so both see the same machine load; the figure is the ratio of their real-time factors.
* **share of a lockstep mission's wrench commands the client receives**: in those runs with the
  view. The view is best effort on purpose (a leaf: it drops frames rather than slow the loop), so
  the share depends on the machine's load; a benchmark figure, not a test bound.
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from auv_sync_ros.bench.graph import _clock_wall_s, _commands_sent
from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import AuvSyncError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget

STAMPED = T.WRENCH_ALLOCATED
"""The topic the latency publisher writes (a table topic, so the live view serves it; no node of a
graph without a thruster layout reads or writes it)."""
STAMP_RATE_HZ = 100.0
LATENCY_S = 8.0
CTL_CALLS = 3
_GROUP_VIEW = "live view (auv-sync launch --foxglove)"
_GROUP_CTL = "auv-sync ctl"
IDS = ("liveview.latency_p50_ms", "liveview.latency_p99_ms", "liveview.lockstep_rtf_ratio", "ctl.rtt_p50_ms",
       "liveview.lockstep_wrench_share")
_SHARE = "lockstep wrench commands the client received (best effort)"


def free_port() -> int:
    """A free TCP port on 127.0.0.1 (for the live view's server)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ctl_rtt_ms(line: str) -> float:
    """The round trip ``auv-sync ctl`` prints at the end of its line (``... (4.5 ms)``)."""
    m = re.search(r"\(([0-9.]+) ms\)$", line)
    if m is None:
        raise ValueError(f"no round trip in ctl's line {line!r}")
    return float(m.group(1))


class Client(threading.Thread):
    """A foxglove.sdk.v1 client: read the advertisements, subscribe to ``topics`` (None: every
    channel), collect the MessageData frames for ``seconds`` (or until the server closes)."""

    def __init__(self, port: int, topics: tuple[str, ...] | None, seconds: float) -> None:
        super().__init__(daemon=True)
        self.port, self.topics, self.seconds = port, topics, seconds
        self.info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.frames: list[tuple[int, str, int, bytes]] = []  # (wall ns at receive, topic, log time, payload)
        self.subscribed = threading.Event()
        self.error: BaseException | None = None
        self.subprotocol: str | None = None

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        try:
            deadline = time.monotonic() + 60.0
            while True:  # the node starts its server a moment after the launcher starts it
                try:
                    ws = connect(f"ws://127.0.0.1:{self.port}",
                                 subprotocols=["foxglove.sdk.v1"],  # type: ignore[list-item]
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
                self.subscribed.set()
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
                        self.frames.append((time.time_ns(), by_sub[sub], log_time, m[13:]))
        except BaseException as exc:  # reported by the caller
            self.error = exc
        finally:
            self.subscribed.set()


def stamped_latencies_ms(client: Client) -> list[float]:
    """Publication (the header stamp the publisher wrote) -> client receive, ms, of :data:`STAMPED`."""
    return [(rx - cdr.decode_wrench(p)[0]) * 1e-6 for rx, topic, _, p in client.frames if topic == STAMPED]


def lockstep_with_view(sc: Scenario, view: bool, domain_id: int | None = None,
                       ready_timeout: float = 90.0) -> tuple[Any, Client | None]:  # fmt: skip
    """One lockstep mission of ``sc``, with the live view and a client on every channel (``view``)
    or without; returns the stopped Graph (stats, exit codes) and the client."""
    from auv_sync_ros.launch import Graph

    port = free_port()
    graph = Graph(sc, mode="lockstep", record_dir=None, domain_id=domain_id, foxglove=port if view else None)
    client = Client(port, None, seconds=sc.duration * 5 + 60.0) if view else None
    try:
        graph.start()
        if client is not None:
            client.start()
            client.subscribed.wait(90.0)  # subscribed to everything before the mission starts
        graph.wait_ready(ready_timeout)
        graph.wait(10.0 * sc.duration + 120.0)
    finally:
        graph.stop()
    if client is not None:
        client.join(10.0)
    return graph, client


def _na(reason: str) -> list[Figure]:
    return [
        not_available(IDS[0], _GROUP_VIEW, "latency publication -> WebSocket client, p50", "ms", reason),
        not_available(IDS[1], _GROUP_VIEW, "latency publication -> WebSocket client, p99", "ms", reason),
        not_available(IDS[2], _GROUP_VIEW, "lockstep real-time factor with the live view / without", "x",
                      reason),
        not_available(IDS[3], _GROUP_CTL, "service round trip (ctl state), p50", "ms", reason),
        not_available(IDS[4], _GROUP_VIEW, _SHARE, "1", reason),
    ]  # fmt: skip


def wrench_stamps(client: Client) -> list[int]:
    """The header stamps (ns) of the controller's wrench commands the client received, in order."""
    return [cdr.decode_wrench(p)[0] for _, topic, _, p in client.frames if topic == T.WRENCH_CMD]


def _latency_and_ctl(domain_id: int | None, ready_timeout: float,
                     log: Callable[[str], None]) -> tuple[list[float], list[float]]:  # fmt: skip
    """The realtime graph with the live view: stamped latencies (ms) and ctl round trips (ms)."""
    from auv_sync_ros.launch import Graph
    from auv_sync_ros.ros import dds

    port = free_port()
    graph = Graph(replace(Scenario(), duration=600.0), mode="realtime", record_dir=None, domain_id=domain_id,
                  foxglove=port)  # fmt: skip
    client = Client(port, None, seconds=LATENCY_S + 30.0)
    rtts: list[float] = []
    try:
        graph.start()
        client.start()
        graph.wait_ready(ready_timeout)
        if not client.subscribed.wait(60.0) or client.error is not None:
            raise AuvSyncError(f"live view client: {client.error!r}")
        env = dds.graph_env(graph.domain_id)
        log(f"live view: a publisher process stamping {STAMPED} at {STAMP_RATE_HZ:g} Hz, {LATENCY_S:g} s")
        stamper = [sys.executable, "-m", "auv_sync_ros.bench.liveview", "--seconds", str(LATENCY_S),
                   "--rate", str(STAMP_RATE_HZ)]  # fmt: skip
        pub = subprocess.run(stamper, env=env, capture_output=True, text=True, timeout=LATENCY_S + 90.0,
                             check=False)  # fmt: skip
        if pub.returncode != 0:
            raise AuvSyncError(f"stamping publisher exited {pub.returncode}: {pub.stderr.strip()[-300:]}")
        time.sleep(0.5)  # the last frames in flight
        lat = stamped_latencies_ms(client)
        for i in range(CTL_CALLS):
            log(f"auv-sync ctl state, call {i + 1}/{CTL_CALLS} (a process of its own)")
            ctl = [sys.executable, "-m", "auv_sync_ros", "ctl", "--domain-id", str(graph.domain_id),
                   "--timeout", "30", "state"]  # fmt: skip
            p = subprocess.run(ctl, capture_output=True, text=True, timeout=120, check=False)
            if p.returncode != 0:
                raise AuvSyncError(f"auv-sync ctl state exited {p.returncode}: {p.stderr.strip()[-300:]}")
            rtts.append(ctl_rtt_ms(p.stdout.strip()))
    finally:
        graph.stop()
    return lat, rtts


def liveview_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                     log: Callable[[str], None]) -> list[Figure]:  # fmt: skip
    """The live view's latency and lockstep cost, and ctl's round trip (or why not)."""
    if budget.quick:
        return _na("measured by the full bench only (its graphs take over 30 s)")
    t0 = time.perf_counter()
    try:
        log("live view: realtime graph, stamped publisher -> WebSocket client; then auv-sync ctl")
        lat, rtts = _latency_and_ctl(domain_id, max(budget.ready_timeout_s, 60.0), log)
        if len(lat) < 0.5 * STAMP_RATE_HZ * LATENCY_S:
            return _na(f"the client received {len(lat)} of ~{STAMP_RATE_HZ * LATENCY_S:.0f} stamped messages")
        mission = min(budget.lockstep_mission_s, sc.duration)
        msc = replace(sc, duration=mission)
        rtf: dict[bool, list[float]] = {False: [], True: []}
        share: list[float] = []
        for i in range(budget.lockstep_runs):
            for view in (False, True):  # alternately: the machine's load drifts
                log(f"lockstep {mission:.0f}-s mission, live view {'on' if view else 'off'}, run "
                    f"{i + 1}/{budget.lockstep_runs}")
                graph, client = lockstep_with_view(msc, view, domain_id, max(budget.ready_timeout_s, 60.0))
                wall = _clock_wall_s(graph.stats.get("clock"))
                bad = {n: rc for n, rc in graph.exit_codes.items() if rc != 0}
                if wall is None or bad or (client is not None and (client.error or not client.frames)):
                    what = "on" if view else "off"
                    return _na(f"lockstep graph (live view {what}) did not run: exit codes {bad}, "
                               f"client {client.error if client else None!r}")
                rtf[view].append(mission / wall)
                sent = _commands_sent(graph.stats)
                if client is not None and sent:
                    share.append(len(wrench_stamps(client)) / sent)
    except (AuvSyncError, OSError, RuntimeError, subprocess.TimeoutExpired) as exc:
        log(f"graph failed: {exc}")
        return _na(f"{type(exc).__name__}: {exc}")
    ratios = [on / off for on, off in zip(rtf[True], rtf[False], strict=True)]
    sp = spread(lat, percentiles=(99,))
    lat_cond = {"publisher": f"a process of its own, default QoS, {STAMP_RATE_HZ:g} Hz on {STAMPED}, "
                "header stamp = wall-clock publication time", "client": "websockets, foxglove.sdk.v1, "
                "subscribed to every channel", "graph": "realtime, the paper's scenario",
                "messages": len(lat), "section_wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    rtf_cond = {"mission_s": mission, "runs": budget.lockstep_runs, "order": "off, on, alternately",
                "rtf_off": rtf[False], "rtf_on": rtf[True], "client": "subscribed to every channel",
                "timed_by": "the clock node's stats (as lockstep.rtf)"}  # fmt: skip
    ctl_cond = {"calls": len(rtts), "how": "auv-sync ctl state, each a process of its own, in the realtime "
                "graph with the live view", "rtts_ms": rtts}  # fmt: skip
    return [
        figure(IDS[0], _GROUP_VIEW, "latency publication -> WebSocket client, p50", "ms", sp["median"],
               spread_=sp, conditions=lat_cond),
        figure(IDS[1], _GROUP_VIEW, "latency publication -> WebSocket client, p99", "ms", sp["p99"],
               spread_=sp, conditions=lat_cond),
        figure(IDS[2], _GROUP_VIEW, "lockstep real-time factor with the live view / without", "x",
               statistics.median(ratios), spread_=spread(ratios), conditions=rtf_cond),
        figure(IDS[3], _GROUP_CTL, "service round trip (ctl state), p50", "ms", statistics.median(rtts),
               spread_=spread(rtts), conditions=ctl_cond),
        figure(IDS[4], _GROUP_VIEW, _SHARE, "1", statistics.median(share), spread_=spread(share),
               conditions={**rtf_cond, "shares": share}),
    ]  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m auv_sync_ros.bench.liveview``: publish :data:`STAMPED` stamped with the wall clock
    (in the DDS environment it is started in) once a reader matched; exit 1 if none does in 60 s."""
    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.bench.liveview", description=main.__doc__)
    ap.add_argument("--seconds", type=float, default=LATENCY_S)
    ap.add_argument("--rate", type=float, default=STAMP_RATE_HZ)
    args = ap.parse_args(argv)
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    rclpy.init(args=[])
    node = rclpy.create_node("bench_stamper")
    try:
        pub = node.create_publisher(WrenchStamped, T.rel(STAMPED), 10)  # default QoS, a foreign publisher
        deadline = time.monotonic() + 60.0
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print(f"no reader of {STAMPED} within 60 s", file=sys.stderr)
                return 1
            time.sleep(0.05)
        time.sleep(0.5)  # discovery settles on both sides
        msg = WrenchStamped()
        msg.header.frame_id = T.FRAME_SLAVE
        period = 1.0 / args.rate
        nxt = time.monotonic()
        end = nxt + args.seconds
        while nxt < end:
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            pub.publish(msg)
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
