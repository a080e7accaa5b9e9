"""The long-mission benchmark: does any node's memory or cost grow with the mission's length?

``auv-sync bench --long SECONDS`` runs one lockstep mission of that length with the recorder (the
launcher's graph, as ``auv-sync launch --duration SECONDS``) and prints, per tenth of the mission,
the real-time factor and each node's CPU per step, and each node's resident memory (``VmRSS``) at
10 % and at 100 % of the mission. Flat memory and a flat rtf are the goal (docs/performance.md).
Not in the quick set: the hour takes about 7 minutes of wall time.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from auv_sync_ros.bench.procs import cpu_seconds, status_mib
from auv_sync_ros.bench.recorder import analyze_memory
from auv_sync_ros.core import Scenario

SAMPLE_S = 0.1
"""Sampling period of the progress and of /proc (s of wall time)."""
TENTHS = 10


class _Sampler:
    """Samples (wall, sim time, RSS and CPU per node) every :data:`SAMPLE_S` on a thread."""

    def __init__(self, graph: Any) -> None:
        self.graph = graph
        self.rows: list[tuple[float, float, dict[str, float], dict[str, float]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="long-bench", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def sample(self) -> None:
        rss: dict[str, float] = {}
        cpu: dict[str, float] = {}
        for name, n in self.graph.nodes.items():
            if n.proc is None or n.proc.poll() is not None:
                continue
            r = status_mib(n.proc.pid, "VmRSS")
            c = cpu_seconds(n.proc.pid)
            if r is not None and c is not None:
                rss[name], cpu[name] = r, c
        self.rows.append((time.monotonic(), self.graph.progress.sim_time, rss, cpu))

    def _run(self) -> None:
        while not self._stop.wait(SAMPLE_S):
            self.sample()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


def _at(rows: list[tuple[float, float, dict[str, float], dict[str, float]]], sim: float) -> int:
    """Index of the first sample at or past ``sim`` seconds of the mission (the last if none)."""
    for i, row in enumerate(rows):
        if row[1] >= sim:
            return i
    return len(rows) - 1


def summarize(rows: list[tuple[float, float, dict[str, float], dict[str, float]]], duration: float,
              dt: float) -> dict[str, Any]:
    """Per tenth: rtf and CPU ms per step of each node; RSS of each node at 10 % and 100 %."""
    marks = [_at(rows, duration * k / TENTHS) for k in range(TENTHS + 1)]
    tenths = []
    for k in range(TENTHS):
        a, b = rows[marks[k]], rows[marks[k + 1]]
        wall = b[0] - a[0]
        sim = b[1] - a[1]
        steps = sim / dt
        cpu = {n: round((b[3][n] - a[3][n]) / steps * 1e3, 4) for n in b[3] if n in a[3] and steps > 0}
        tenths.append({"tenth": k + 1, "sim_s": round(sim, 2), "wall_s": round(wall, 2),
                       "rtf": round(sim / wall, 3) if wall > 0 else None, "cpu_ms_per_step": cpu,
                       "rss_mib_end": {n: round(v, 1) for n, v in b[2].items()}})
    rss10 = rows[marks[1]][2]
    # At 100 %: each node's last reading while alive (the clock exits at the end of the mission).
    rss100: dict[str, float] = {}
    for _, _, rss, _ in rows:
        rss100.update(rss)
    return {"tenths": tenths, "rss_mib_10pct": rss10, "rss_mib_100pct": rss100}


def long_mission(seconds: float, scenario: Scenario | None = None, domain_id: int | None = None,
                 log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the long lockstep mission with the recorder; returns the summary (see :func:`summarize`)."""
    from auv_sync_ros.launch.graph import Graph

    sc = replace(scenario or Scenario(), duration=float(seconds))
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_long_") as tmp:
        bag = Path(tmp) / "bag"
        g = Graph(sc, mode="lockstep", record_dir=bag, domain_id=domain_id)
        sampler = _Sampler(g)
        try:
            g.start()
            startup = g.wait_ready(120.0)
            log(f"long mission: {seconds:g} s of sim time, graph connected in {startup:.1f} s")
            sampler.start()
            wall = g.wait(timeout=seconds * 2.0 + 120.0)
            sampler.sample()
        finally:
            sampler.stop()
            g.stop()
        bag_mib = sum(f.stat().st_size for f in bag.glob("*")) / 2**20 if bag.is_dir() else 0.0
        stats = g.stats
        log("long mission: analysing the bag (auv-sync analyze, figures included)")
        analysis = analyze_figures(bag, Path(tmp) / "analysis")
        reading = analyze_memory(bag=bag)
    rec = (stats.get("recorder") or {}).get("received", {})
    out = summarize(sampler.rows, sc.duration, sc.dt)
    out.update(mission_s=sc.duration, wall_s=round(wall, 2), rtf=round(sc.duration / wall, 3),
               bag_mib=round(bag_mib, 1), recorded=rec, exit_codes=g.exit_codes,
               analyze_s=round(analysis["wall_s"], 2),
               analyze_peak_rss_mib=round(analysis["peak_rss_mib"], 1),
               read_peak_over_arrays=round(reading["ratio"], 2),
               arrays_mib=round(reading["arrays_bytes"] / 2**20, 1))  # fmt: skip
    return out


_ANALYZE = """
import json, resource, sys, time
from auv_sync_ros.cli import main
t0 = time.perf_counter()
rc = main(["analyze", sys.argv[1], "--out", sys.argv[2]])
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"rc": rc, "wall_s": wall, "peak_rss_mib": peak}))
"""


def analyze_figures(bag: Path, out: Path) -> dict[str, Any]:
    """Wall time and peak RSS of ``auv-sync analyze BAG --out OUT`` (figures included), in a fresh process."""
    p = subprocess.run([sys.executable, "-c", _ANALYZE, str(bag), str(out)], capture_output=True, text=True,
                       check=False)  # fmt: skip
    if p.returncode != 0:
        raise RuntimeError(f"auv-sync analyze failed: {p.stderr.strip()[-300:]}")
    res: dict[str, Any] = json.loads(p.stdout.strip().splitlines()[-1])
    if res["rc"] != 0:
        raise RuntimeError(f"auv-sync analyze exited {res['rc']}: {p.stderr.strip()[-300:]}")
    return res


def render(result: dict[str, Any]) -> str:
    """The summary as a plain-text table."""
    lines = [f"long lockstep mission: {result['mission_s']:g} s of sim time in {result['wall_s']:.1f} s "
             f"wall ({result['rtf']:.2f}x), bag {result['bag_mib']:.1f} MiB",
             f"auv-sync analyze of the bag (figures included): {result['analyze_s']:.1f} s, peak RSS "
             f"{result['analyze_peak_rss_mib']:.0f} MiB; reading it into the trajectory peaks at "
             f"{result['read_peak_over_arrays']:.2f}x the {result['arrays_mib']:.0f} MiB of its arrays"]
    nodes = sorted(result["rss_mib_100pct"])
    lines.append("RSS (MiB)       " + "".join(f"{n:>13}" for n in nodes))
    for label, key in (("at 10 %", "rss_mib_10pct"), ("at 100 %", "rss_mib_100pct")):
        lines.append(f"{label:<16}" + "".join(f"{result[key].get(n, math.nan):13.1f}" for n in nodes))
    lines.append("tenth   rtf   CPU ms/step " + " ".join(f"{n:>11}" for n in nodes) + "   RSS MiB at its end")
    for t in result["tenths"]:
        cpu, rss = t["cpu_ms_per_step"], t["rss_mib_end"]
        rtf = f"{t['rtf']:5.2f}" if t["rtf"] is not None else "  n/a"
        cpus = " ".join(f"{cpu.get(n, math.nan):11.4f}" for n in nodes)
        rsss = " ".join(f"{rss.get(n, math.nan):6.1f}" for n in nodes)
        lines.append(f"{t['tenth']:>5} {rtf}             {cpus}   {rsss}")
    return "\n".join(lines)
