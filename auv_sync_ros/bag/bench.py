"""Benchmarks of the bag side, as functions returning plain dicts (the bench command calls them).

* :func:`recorder_max_rate` - the highest synthetic publisher rate the recorder records without
  losing a message (each rate: a fresh recorder, N messages, counts compared with the bag).
* :func:`analyze_speed` - the time to analyse a 200-s bag (read + metrics + report, and with the
  figure set), on a bag written from an offline simulation.
* :func:`writer_speed` - raw throughput of the stdlib MCAP writer (no DDS).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_sync_ros.bag import harness as h
from auv_sync_ros.bag.synthetic import DEFAULT_TOPICS

NOMINAL_RATE_HZ = 100.0 * 10
"""Messages/s of the nominal graph: ~10 topics at the 100 Hz sample rate (diagnostics far less)."""


def _bag_counts(bag: Path) -> dict[str, int]:
    from auv_sync_ros.bag.reader import read_raw

    bc = read_raw(bag)
    return {t: len(v) for t, v in bc.raw.items()}


def recorder_trial(rate: float, seconds: float = 3.0, domain_id: int = 65,
                   topics: Sequence[str] = DEFAULT_TOPICS) -> dict[str, Any]:
    """Record a synthetic publisher at ``rate`` msgs/s (total over ``topics``) for ~``seconds``.

    Returns
    -------
    dict
        ``rate_hz`` asked, ``achieved_hz`` (publisher), ``published``/``recorded`` totals,
        ``lost`` (published - in bag) and ``recorder_cpu_s``.
    """
    env = h.ros_env(domain_id)
    per_topic = max(1, int(rate * seconds / len(topics))) if rate > 0 else int(5000 * seconds)
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        bag = Path(tmp) / "bag"
        rec = h.start_recorder(bag, env, topics=list(topics))
        try:
            pub = h.run_synthetic(env, per_topic, rate, topics=topics)
        finally:
            rc, _, err = h.stop(rec)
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


def analyze_speed(duration: float = 200.0, figures: bool = True) -> dict[str, Any]:
    """Time ``analyze_bag`` on a bag of a ``duration``-s offline run (the bag is written first, untimed)."""
    from auv_sync_ros.bag.analyze import analyze_bag
    from auv_sync_ros.bag.synthetic import trajectory_to_bag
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
            t2 = time.perf_counter()
            res = analyze_bag(bag, Path(tmp) / "out2", figures=True)
            out["analyze_with_figures_s"] = time.perf_counter() - t2
            out["breakdown_with_figures_s"] = res["timings_s"]
    return out


def writer_speed(messages: int = 200_000, size: int = 700) -> dict[str, Any]:
    """Messages/s and MB/s of :class:`~auv_sync_ros.bag.rosbag2.Rosbag2Writer` alone."""
    from auv_sync_ros.bag.rosbag2 import Rosbag2Writer

    payload = b"\x00\x01\x00\x00" + bytes(size - 4)
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_") as tmp:
        w = Rosbag2Writer(Path(tmp) / "bag")
        cid = w.add_topic("/auv_m/odom", "nav_msgs/msg/Odometry")
        t0 = time.perf_counter()
        for i in range(messages):
            w.write(cid, i * 1000, payload)
        w.close()
        dt = time.perf_counter() - t0
    return {"messages": messages, "msg_per_s": messages / dt, "mb_per_s": messages * size / dt / 1e6}


if __name__ == "__main__":
    import json

    print(json.dumps({"writer": writer_speed(), "analyze": analyze_speed(), "recorder": recorder_max_rate()},
                     indent=2))
