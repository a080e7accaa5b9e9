"""The realtime graph's command period beside a bare rclpy 100 Hz timer, as an outside reader sees both.

The reader is the timestamp probe (:mod:`auv_sync_ros.bench.probe`, a separate process at normal
priority, default QoS of the command topic). One repetition is a realtime graph (no recorder) and
then, in a fresh domain, :func:`bare_timer`, a node that does nothing but publish a
``WrenchStamped`` on ``auv_s/wrench_cmd`` from an rclpy timer every ``dt``, under the controller's
scheduling (the same SCHED_RR priority), so the two differ only by what the graph does between
the clock and the command. Repetitions are interleaved (graph, timer, graph, timer, ...) so a
change of the machine's load hits both; the figure is the median over repetitions of the ratio
graph p99 / timer p99 of ``|period - dt|``, on the reader's reception timestamps.

``python -m auv_sync_ros.bench.jitter --reps 3 --length 20 [--no-markers] [--rt-priority 0]
[--hold S] [--compare-unpaced]`` prints each repetition (the investigation in docs/performance.md
used it). ``--hold`` sets the controller's ``command_hold`` (ros/pacing.py; 0: each command published
as soon as computed, the protocol before 2026-12-18); ``--compare-unpaced`` adds, in each repetition,
a graph with ``command_hold`` 0 to the default one, so old and new protocol are measured side by side.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.interface import topics

RATIO_TARGET = 1.5
"""Graph p99 over the bare timer's, side by side (issue 19 item 5)."""


def period_jitter_ms(rec: dict[str, list[int]], dt: float, key: str = "received_ns") -> NDArray[np.float64]:
    """``|period - dt|`` (ms) between the first copies of consecutive stamps.

    ``key``: ``received_ns`` (the reader's reception time) or ``source_ns`` (the writer's).
    """
    first: dict[int, int] = {}
    for s, t in zip(rec["stamp_ns"], rec[key], strict=True):
        first.setdefault(int(s), int(t))
    stamps = np.array(sorted(first), dtype=np.int64)
    if stamps.size < 3:
        return np.zeros(0)
    times = np.array([first[int(s)] for s in stamps], dtype=np.int64)
    nominal = round(dt * 1e9)
    consecutive = np.diff(stamps) == nominal
    return np.abs(np.diff(times)[consecutive] - nominal) / 1e6


def bare_timer(dt: float, length: float) -> int:
    """Publish ``WrenchStamped`` (stamp k dt) on :data:`topics.WRENCH_CMD` each ``dt`` (rclpy timer)."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.signals import SignalHandlerOptions

    from auv_sync_ros.ros.qos import qos_for

    stop: list[int] = []
    signal.signal(signal.SIGINT, lambda s, f: stop.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: stop.append(s))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bare_timer")
    pub = node.create_publisher(WrenchStamped, topics.WRENCH_CMD, qos_for(topics.WRENCH_CMD))
    k = [0]
    dt_ns = round(dt * 1e9)

    def tick() -> None:
        msg = WrenchStamped()
        ns = k[0] * dt_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        pub.publish(msg)
        k[0] += 1

    while pub.get_subscription_count() == 0 and not stop:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.create_timer(dt, tick)
    end = time.monotonic() + length
    while not stop and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


READER_PRIORITY = 30
"""SCHED_RR priority of the reader, above every node of the graph: under load a reader at normal
priority measured its own wake-ups (p99 of 4-6 ms for the graph and the bare timer alike)."""


def _raise_reader(pid: int, priority: int) -> None:
    """Every thread of ``pid`` (the DDS threads exist by now) to SCHED_RR ``priority`` (0: leave it)."""
    if priority <= 0:
        return
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            os.sched_setscheduler(int(task), os.SCHED_RR, os.sched_param(priority))
        except OSError:
            pass


def _p99(x: NDArray[np.float64]) -> float:
    return float(np.percentile(x, 99)) if x.size >= 10 else float("nan")


def graph_run(length: float, dt: float, *, markers: bool = True, rt_priority: int | None = None,
              env: dict[str, str] | None = None, reader_priority: int = READER_PRIORITY,
              domain_id: int | None = None, hold: float | None = None,
              controller_priority: int | None = None) -> dict[str, Any]:
    """One realtime graph (no recorder) of ``length`` s probed on the command topic.

    ``hold``: the controller's ``command_hold`` (s); None: the launcher's. ``controller_priority``:
    the controller's SCHED_RR priority set once the graph is ready (None: the launcher's)."""
    from auv_sync_ros.bench.procs import Probe
    from auv_sync_ros.core import Scenario
    from auv_sync_ros.launch.graph import Graph

    saved = dict(os.environ)
    os.environ.update(env or {})  # the nodes' environment is this process's at start()
    node_params = {} if hold is None else {"controller": {"command_hold": float(hold)}}
    g = Graph(Scenario(), duration=length, mode="realtime", markers=markers, rt_priority=rt_priority,
              domain_id=domain_id, node_params=node_params)
    try:
        g.start()
        with Probe(g.env, [topics.WRENCH_CMD]) as p:
            _raise_reader(p.pid, reader_priority)
            g.wait_ready(120.0)
            controller_sched = g.nodes["controller"].scheduling
            if controller_priority is not None and (proc := g.nodes["controller"].proc) is not None:
                _raise_reader(proc.pid, controller_priority)
                controller_sched = f"SCHED_RR {controller_priority} (set by the bench)"
            g.wait(length + 60.0)
            rec = p.stop()[topics.WRENCH_CMD]
    finally:
        g.stop()
        os.environ.clear()
        os.environ.update(saved)
    return {"received": period_jitter_ms(rec, dt), "source": period_jitter_ms(rec, dt, "source_ns"),
            "scheduling": {n: node.scheduling for n, node in g.nodes.items()},
            "paced": (g.stats.get("controller") or {}).get("paced"),
            "latency": ((g.stats.get("monitor") or {}).get("timing") or {}).get("state_to_command_ms"),
            "controller_scheduling": controller_sched}  # fmt: skip


def timer_run(length: float, dt: float, rt_priority: int, reader_priority: int = READER_PRIORITY,
              domain_id: int | None = None) -> dict[str, Any]:
    """The bare timer for ``length`` s in its own domain, probed like the graph."""
    from auv_sync_ros.bench.procs import Probe
    from auv_sync_ros.ros import dds

    with dds.DomainLease(domain_id) as lease:
        env = dds.graph_env(lease.domain_id)
        with Probe(env, [topics.WRENCH_CMD]) as p:
            _raise_reader(p.pid, reader_priority)
            cmd = [sys.executable, "-m", "auv_sync_ros.bench.jitter", "--bare-timer", "--length", str(length),
                   "--dt", str(dt)]  # fmt: skip
            proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    text=True)
            sched = "normal"
            if rt_priority > 0:
                try:
                    os.sched_setscheduler(proc.pid, os.SCHED_RR, os.sched_param(rt_priority))
                    sched = f"SCHED_RR {rt_priority}"
                except OSError:
                    pass
            try:
                _, err = proc.communicate(timeout=length + 60.0)
            finally:
                if proc.poll() is None:
                    proc.kill()
            if proc.returncode != 0:
                raise RuntimeError(f"bare timer exited {proc.returncode}: {err.strip()[-300:]}")
            rec = p.stop()[topics.WRENCH_CMD]
    return {"received": period_jitter_ms(rec, dt), "source": period_jitter_ms(rec, dt, "source_ns"),
            "scheduling": sched}


def interleaved(reps: int, length: float, dt: float = 0.01, log: Callable[[str], None] = print,
                compare_unpaced: bool = False, **graph_kw: Any) -> list[dict[str, Any]]:
    """``reps`` x (graph, bare timer); per repetition both p99s (reader and writer time) and the ratio.

    ``compare_unpaced``: each repetition also runs, first, the graph of the protocol before
    2026-12-18: ``command_hold`` 0 (each command published as soon as computed) and the controller
    at its old priority, below the plants (``rt_priority`` + 1); ``unpaced_*`` in its row."""
    from auv_sync_ros.launch.process import REALTIME_CHAIN, REALTIME_PRIORITY

    prio = graph_kw.get("rt_priority")
    prio = REALTIME_PRIORITY if prio is None else prio
    timer_prio = min(99, prio + REALTIME_CHAIN["controller"]) if prio > 0 else 0
    out = []
    for i in range(reps):
        old = {"hold": 0.0, "controller_priority": prio + 1 if prio > 0 else None}
        u = graph_run(length, dt, **{**graph_kw, **old}) if compare_unpaced else None
        g = graph_run(length, dt, **graph_kw)
        t = timer_run(length, dt, timer_prio, graph_kw.get("reader_priority", READER_PRIORITY),
                      graph_kw.get("domain_id"))
        row = {"graph_p99_ms": _p99(g["received"]), "timer_p99_ms": _p99(t["received"]),
               "graph_src_p99_ms": _p99(g["source"]), "timer_src_p99_ms": _p99(t["source"]),
               "graph_n": int(g["received"].size), "timer_n": int(t["received"].size),
               "timer_scheduling": t["scheduling"], "graph_scheduling": g["scheduling"]}  # fmt: skip
        row["ratio"] = row["graph_p99_ms"] / row["timer_p99_ms"]
        row["paced"] = g["paced"]
        row["monitor_latency_ms"] = g["latency"]
        unpaced = ""
        if u is not None:
            row["unpaced_p99_ms"] = _p99(u["received"])
            row["unpaced_ratio"] = row["unpaced_p99_ms"] / row["timer_p99_ms"]
            unpaced = f"unpaced graph p99 {row['unpaced_p99_ms']:.3f} ms (ratio {row['unpaced_ratio']:.2f}), "
        log(f"rep {i + 1}/{reps}: {unpaced}graph p99 {row['graph_p99_ms']:.3f} ms "
            f"(writer {row['graph_src_p99_ms']:.3f}, n={row['graph_n']}), "
            f"timer p99 {row['timer_p99_ms']:.3f} ms "
            f"(writer {row['timer_src_p99_ms']:.3f}, n={row['timer_n']}), "
            f"ratio {row['ratio']:.2f}; paced {row['paced']}; monitor's state-to-command "
            f"{row['monitor_latency_ms']}; load {os.getloadavg()[0]:.1f}")
        out.append(row)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="auv_sync_ros.bench.jitter")
    p.add_argument("--bare-timer", action="store_true", help="be the bare timer publisher")
    p.add_argument("--length", type=float, default=20.0)
    p.add_argument("--dt", type=float, default=0.01)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--no-markers", action="store_true")
    p.add_argument("--rt-priority", type=int)
    p.add_argument("--reader-priority", type=int, default=READER_PRIORITY)
    p.add_argument("--hold", type=float, help="the controller's command_hold (s); default the launcher's")
    p.add_argument("--compare-unpaced", action="store_true", help="also command_hold 0, each rep")
    p.add_argument("--env", action="append", default=[], metavar="VAR=VALUE", help="for the graph's nodes")
    a = p.parse_args(argv)
    if a.bare_timer:
        return bare_timer(a.dt, a.length)
    env = dict(kv.split("=", 1) for kv in a.env)
    rows = interleaved(a.reps, a.length, a.dt, markers=not a.no_markers, rt_priority=a.rt_priority, env=env,
                       reader_priority=a.reader_priority, hold=a.hold, compare_unpaced=a.compare_unpaced)
    if a.compare_unpaced:
        print(f"unpaced median ratio {float(np.median([r['unpaced_ratio'] for r in rows])):.2f}")
    print(f"median ratio {float(np.median([r['ratio'] for r in rows])):.2f}; "
          f"scheduling {rows[0]['graph_scheduling']}, timer {rows[0]['timer_scheduling']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
