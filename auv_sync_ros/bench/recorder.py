"""Benchmarks of the recorder and of ``auv-sync analyze``, as functions returning plain dicts.

* :func:`recorder_max_rate` - the highest synthetic publisher rate the recorder records without
  losing a message (each rate: a fresh recorder with zstd chunks, N messages, counts compared with
  the bag).
* :func:`analyze_speed` - the time to analyse a 200-s bag (read + metrics + report, and with the
  figure set), on a zstd bag written from an offline simulation.
* :func:`writer_speed` - raw throughput of :class:`~auv_sync_ros.bag.writer.Rosbag2Writer` (no DDS).

The process helpers (:func:`start_recorder`, :func:`run_synthetic`, ...) start the recorder and the
synthetic publisher (:mod:`auv_sync_ros.bench.synthetic`) on a private loopback-only domain; the
recorder tests use them too.
"""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_sync_ros.bench.synthetic import DEFAULT_TOPICS
from auv_sync_ros.ros import protocol
from auv_sync_ros.ros.dds import graph_env

NOMINAL_RATE_HZ = 100.0 * 10
"""Messages/s of the nominal graph: ~10 topics at the 100 Hz sample rate (diagnostics far less)."""

def parse_stats(text: str) -> list[dict[str, Any]]:
    """Every ``auv_sync_ros.stats {json}`` line in ``text``."""
    return protocol.parse(text, protocol.STATS_PREFIX)


def start_recorder(bag: Path, env: dict[str, str], topics: Sequence[str] | None = None,
                   params: dict[str, str] | None = None, use_sim_time: bool = False,
                   params_file: Path | None = None) -> subprocess.Popen[str]:
    """Start the ``recorder`` node by module, as the launcher does (stdout/stderr captured); ``-p``
    overrides ``params_file``."""
    cmd = [sys.executable, "-m", "auv_sync_ros.nodes.recorder", "--ros-args"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    cmd += ["-p", f"bag_path:={bag}", "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    if topics is not None:
        cmd += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in topics) + "]"]
    for k, v in (params or {}).items():
        cmd += ["-p", f"{k}:={v}"]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT,
         timeout: float = 30.0) -> tuple[int, str, str]:
    """Send ``sig``, wait, return (exit code, stdout, stderr); kills the process if it hangs."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def run_synthetic(env: dict[str, str], count: int, rate: float, topics: Sequence[str] = (),
                  clock_dt: float = 0.0, timeout: float = 300.0) -> dict[str, Any]:
    """Run the synthetic publisher to completion; returns its stats mapping."""
    cmd = [sys.executable, "-m", "auv_sync_ros.bench.synthetic", "--count", str(count), "--rate", str(rate)]
    for t in topics:
        cmd += ["--topic", t]
    if clock_dt > 0:
        cmd += ["--clock-dt", str(clock_dt)]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    stats = parse_stats(p.stdout)
    if p.returncode != 0 or not stats:
        raise RuntimeError(f"synthetic publisher failed (rc {p.returncode}): {p.stderr.strip()[-500:]}")
    return stats[0]


def _bag_counts(bag: Path) -> dict[str, int]:
    from auv_sync_ros.bag.reader import BagReader

    return BagReader(bag).counts


def recorder_trial(rate: float, seconds: float = 3.0, domain_id: int = 65,
                   topics: Sequence[str] = DEFAULT_TOPICS) -> dict[str, Any]:
    """Record a synthetic publisher at ``rate`` msgs/s (total over ``topics``) for ~``seconds``.

    Returns
    -------
    dict
        ``rate_hz`` asked, ``achieved_hz`` (publisher), ``published``/``recorded`` totals,
        ``lost`` (published - in bag) and ``recorder_cpu_s``.
    """
    env = graph_env(domain_id)
    per_topic = max(1, int(rate * seconds / len(topics))) if rate > 0 else int(5000 * seconds)
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        bag = Path(tmp) / "bag"
        rec = start_recorder(bag, env, topics=list(topics))
        try:
            pub = run_synthetic(env, per_topic, rate, topics=topics)
        finally:
            rc, _, err = stop(rec)
        if rc != 0:
            raise RuntimeError(f"recorder failed (rc {rc}): {err.strip()[-300:]}")
        counts = _bag_counts(bag)
    published = sum(pub["published"].values())
    recorded = sum(counts.get(t, 0) for t in pub["published"])
    return {"rate_hz": rate, "achieved_hz": pub["rate_hz"], "published": published, "recorded": recorded,
            "lost": published - recorded, "acked": pub["acked"]}


def recorder_max_rate(rates: Sequence[float] = (1000.0, 5000.0, 10000.0, 15000.0, 20000.0, 30000.0, 0.0),
                      seconds: float = 3.0,
                      domain_id: int = 65) -> dict[str, Any]:
    """Try ``rates`` in order (0 = unpaced, as fast as the publisher goes); the highest loss-free one.

    Returns
    -------
    dict
        ``trials`` (each :func:`recorder_trial`), ``max_loss_free_hz`` (highest achieved rate with
        zero loss), ``nominal_hz`` and ``factor_over_nominal``.
    """
    trials = []
    best = 0.0
    for r in rates:
        trial = recorder_trial(r, seconds, domain_id)
        trials.append(trial)
        if trial["lost"] == 0:
            best = max(best, float(trial["achieved_hz"]))
        else:
            break
    return {"trials": trials, "max_loss_free_hz": best, "nominal_hz": NOMINAL_RATE_HZ,
            "factor_over_nominal": best / NOMINAL_RATE_HZ}


def sigkill_loss(runs: int = 5, rate: float = 1000.0, domain_id: int = 66,
                 params: dict[str, str] | None = None) -> dict[str, Any]:
    """What a SIGKILL of the recorder loses, with its default chunking (``flush_period`` 1 s).

    Each run records a synthetic publisher on ``/auv_m/odom`` at ``rate`` msgs/s, kills the
    recorder with SIGKILL after a random 2-4 s, recovers the bag with
    :func:`auv_sync_ros.bag.recover.recover_bag` and compares: ``lost_s`` = wall time of the kill
    minus the log time (wall clock: no sim time here) of the last recovered message, and
    ``lost_messages`` = messages the recorder had been sent before the kill (by the stamps
    k of the publisher, ``rate`` per second) that the recovered bag lacks. The recovered stamps must
    be a gapless prefix 0..n-1.
    """
    import random

    from auv_sync_ros.bag.reader import BagReader
    from auv_sync_ros.bag.recover import recover_bag
    from auv_sync_ros.interface import cdr
    from auv_sync_ros.interface import topics as T

    env = graph_env(domain_id)
    out = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
            bag = Path(tmp) / "bag"
            rec = start_recorder(bag, env, topics=[T.ODOM_MASTER], params=params)
            pub = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.bench.synthetic", "--topic",
                                    T.ODOM_MASTER, "--count", "1000000", "--rate", str(rate)], env=env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            try:
                deadline = time.monotonic() + 30
                while time.monotonic() < deadline and not any(bag.glob("*.mcap")):
                    time.sleep(0.05)
                time.sleep(2.0 + 2.0 * random.random())
                rec.kill()
                kill_ns = time.time_ns()
                rec.communicate(timeout=10)
            finally:
                pub.kill()
                pub.communicate(timeout=10)
            recover_bag(bag)
            reader = BagReader(bag)
            last_log, stamps = 0, []
            for _, log_time, data in reader.messages([T.ODOM_MASTER]):
                last_log = max(last_log, log_time)
                stamps.append(cdr.stamp_ns(data) // 1_000_000)  # the publisher's k, see synthetic
            gapless = stamps == list(range(len(stamps)))
            out.append({"lost_s": (kill_ns - last_log) / 1e9, "kept": len(stamps), "gapless": gapless})
    worst = max(r["lost_s"] for r in out)
    return {"runs": out, "max_lost_s": worst, "rate_hz": rate, "params": params or {}}


def analyze_speed(duration: float = 200.0, figures: bool = True) -> dict[str, Any]:
    """Time ``auv-sync analyze`` on a zstd bag of a ``duration``-s offline run (written first, untimed).

    ``analyze_no_figures_s`` (and its ``breakdown_s``: read, metrics, write) is
    :func:`~auv_sync_ros.analysis.compare.analyze_bag` in this process; ``analyze_with_figures_s``
    is the whole command line, ``auv-sync analyze BAG --out DIR``, in a fresh process as a user
    runs it (interpreter start and imports included). A fresh process matters: this one has rclpy
    loaded (the bag's messages are serialized with it), which makes the figure set render in
    spawned rather than forked processes.
    """
    from auv_sync_ros.analysis.compare import analyze_bag
    from auv_sync_ros.bench.synthetic import trajectory_to_bag
    from auv_sync_ros.core import Scenario, simulate

    traj = simulate(dataclasses.replace(Scenario(), duration=duration))
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        bag = Path(tmp) / "bag"
        counts = trajectory_to_bag(traj, bag)
        size = sum(p.stat().st_size for p in bag.iterdir())
        t0 = time.perf_counter()
        res = analyze_bag(bag, Path(tmp) / "out", figures=False)
        t1 = time.perf_counter()
        out: dict[str, Any] = {"duration_s": duration, "messages": sum(counts.values()), "bag_bytes": size,
                               "analyze_no_figures_s": t1 - t0, "breakdown_s": res["timings_s"]}
        if figures:
            cmd = [str(Path(sys.executable).with_name("auv-sync")), "analyze", str(bag), "--out",
                   str(Path(tmp) / "out2")]
            t2 = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True, check=False)
            out["analyze_with_figures_s"] = time.perf_counter() - t2
            if p.returncode != 0:
                raise RuntimeError(f"auv-sync analyze failed (rc {p.returncode}): {p.stderr.strip()[-300:]}")
    return out


_READ_PEAK = """
import json, resource, sys, time
import numpy as np
from auv_sync_ros.analysis.read import read_trajectory
from auv_sync_ros.core import compute_metrics
def rss():
    with open("/proc/self/status") as f:
        return next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith("VmRSS"))
before = rss()
t0 = time.perf_counter(); traj, _ = read_trajectory(sys.argv[1]); compute_metrics(traj)
wall = time.perf_counter() - t0
arrays = sum(v.nbytes for v in vars(traj).values() if isinstance(v, np.ndarray))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"rows": len(traj.t), "read_and_metrics_s": wall, "arrays_bytes": arrays,
                  "rss_before_bytes": before, "peak_rss_bytes": peak}))
"""


def analyze_memory(duration: float = 3600.0, bag: Path | None = None) -> dict[str, Any]:
    """Peak memory of reading a ``duration``-s bag into a Trajectory (+ metrics), in a fresh process.

    ``ratio`` = (peak RSS - RSS after the imports) / bytes of the trajectory's arrays: what the
    streaming reader costs beyond the result itself. ``bag``: an existing bag to read instead of
    one written from an offline run (untimed).
    """
    from auv_sync_ros.bench.synthetic import trajectory_to_bag
    from auv_sync_ros.core import Scenario, simulate

    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        if bag is None:
            bag = Path(tmp) / "bag"
            trajectory_to_bag(simulate(dataclasses.replace(Scenario(), duration=duration)), bag)
        size = sum(p.stat().st_size for p in Path(bag).glob("*.mcap"))
        p = subprocess.run([sys.executable, "-c", _READ_PEAK, str(bag)], capture_output=True, text=True,
                           check=False)
    if p.returncode != 0:
        raise RuntimeError(f"reading the bag failed: {p.stderr.strip()[-300:]}")
    res: dict[str, Any] = json.loads(p.stdout.strip().splitlines()[-1])
    res["bag_bytes"] = size
    res["ratio"] = (res["peak_rss_bytes"] - res["rss_before_bytes"]) / res["arrays_bytes"]
    return res


def writer_speed(messages: int = 200_000, size: int = 700) -> dict[str, Any]:
    """Messages/s and MB/s of :class:`~auv_sync_ros.bag.rosbag2.Rosbag2Writer` alone."""
    from auv_sync_ros.bag.writer import Rosbag2Writer

    payload = b"\x00\x01\x00\x00" + bytes(size - 4)
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        w = Rosbag2Writer(Path(tmp) / "bag")
        w.add_topic("/auv_m/odom", "nav_msgs/msg/Odometry")
        t0 = time.perf_counter()
        for i in range(messages):
            w.write("/auv_m/odom", i * 1000, payload)
        w.close()
        dt = time.perf_counter() - t0
    return {"messages": messages, "msg_per_s": messages / dt, "mb_per_s": messages * size / dt / 1e6}


if __name__ == "__main__":
    import json

    print(json.dumps({"writer": writer_speed(), "analyze": analyze_speed(), "recorder": recorder_max_rate(),
                      "sigkill": sigkill_loss()}, indent=2))
