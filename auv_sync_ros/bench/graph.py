"""Figures of the ROS 2 graph: lockstep mission rate, realtime jitter and latency, node memory.

Every graph runs loopback-only on its own domain (the launcher's DDS isolation), with the
timestamp probe (:mod:`auv_sync_ros.bench.probe`) subscribed to the states and the command.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.bench.procs import Probe, cpu_seconds, peak_rss_mib
from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.bench.timing import (
    command_period_jitter_ms,
    responses,
    state_to_command_latency_ms,
)
from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import AuvSyncError
from auv_sync_ros.interface import topics

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget

LOCKSTEP_RTF_TARGET = 20.0
QOS_RATIO_TARGET = 0.9
OLD_QOS_DURABILITY = "transient_local"
"""The profile before issue 11 (reliable, transient-local writers and readers), set through the
standard ``qos_overrides`` parameters for the side-by-side comparison."""
JITTER_P99_TARGET_MS = 1.0
LATENCY_P99_TARGET_MS = 2.0
NODES = (*topics.NODES, topics.RECORDER)
"""Node names of the launcher's graph (the topic table's, and the recorder)."""

_LOCK = "lockstep graph"
_RT = "realtime graph"
_RSS = "peak memory (RSS)"
_STARTUP = "start-up (launch to every node connected)"


def _lockstep_na(reason: str) -> list[Figure]:
    return [
        not_available("lockstep.wall_s", _LOCK, "mission wall time", "s", reason),
        not_available("lockstep.rtf", _LOCK, "real-time ratio", "x", reason,
                      target=(">=", LOCKSTEP_RTF_TARGET)),
        not_available("lockstep.startup_s", _LOCK, _STARTUP, "s", reason),
    ]


def _realtime_na(reason: str) -> list[Figure]:
    return [
        not_available("realtime.jitter_p50_ms", _RT, "command period jitter p50", "ms", reason),
        not_available("realtime.jitter_p99_ms", _RT, "command period jitter p99", "ms", reason,
                      target=("<=", JITTER_P99_TARGET_MS)),
        not_available("realtime.jitter_max_ms", _RT, "command period jitter max", "ms", reason),
        not_available("realtime.latency_p50_ms", _RT, "state-to-command latency p50", "ms", reason),
        not_available("realtime.latency_p99_ms", _RT, "state-to-command latency p99", "ms", reason,
                      target=("<=", LATENCY_P99_TARGET_MS)),
    ]


def _rss_na(reason: str) -> list[Figure]:
    return [not_available(f"rss.{n}.mib", _RSS, n, "MiB", reason) for n in NODES]


def lockstep_figures(runs: list[tuple[float, float, float, int]], mission_s: float) -> list[Figure]:
    """Figures of lockstep runs, each ``(simulated s, wall s, start-up s, commands)``.

    Wall time runs from the clock's t_0 to the end of the mission (the last command out and every
    monitor output in); the start-up of the processes is its own figure, as it does not grow with
    the mission.
    """
    walls = [w for _, w, _, _ in runs]
    rtf = [sim / w for sim, w, _, _ in runs]
    starts = [s for _, _, s, _ in runs]
    cond = {"mission_s": mission_s, "runs": len(runs), "commands_per_run": [n for *_, n in runs],
            "statistic": "median over runs; wall time from t_0 on /clock to the last command and "
                         "monitor output"}
    return [
        figure("lockstep.wall_s", _LOCK, "mission wall time", "s", spread(walls)["median"],
               spread_=spread(walls), conditions=cond),
        figure("lockstep.rtf", _LOCK, "real-time ratio", "x", spread(rtf)["median"], spread_=spread(rtf),
               target=(">=", LOCKSTEP_RTF_TARGET), conditions=cond),
        figure("lockstep.startup_s", _LOCK, _STARTUP, "s", spread(starts)["median"],
               spread_=spread(starts), conditions=cond),
    ]


def qos_ratio_figure(new_rtf: list[float], old_rtf: list[float], mission_s: float) -> Figure:
    """Lockstep speed with today's QoS over the old profile's, measured side by side."""
    cond = {"mission_s": mission_s, "runs_each": len(new_rtf), "order": "interleaved: old, new, old, ...",
            "new": "reliable volatile writers, best-effort readers made reliable by the launcher",
            "old": f"reliable {OLD_QOS_DURABILITY} writers and readers, through qos_overrides",
            "rtf_new": spread(new_rtf), "rtf_old": spread(old_rtf),
            "statistic": "median real-time ratio, new over old"}
    ratio = spread(new_rtf)["median"] / spread(old_rtf)["median"]
    return figure("lockstep.qos_speed_ratio", _LOCK, "speed with the interoperable QoS / the old QoS", "x",
                  ratio, target=(">=", QOS_RATIO_TARGET), conditions=cond)


def old_qos_params(namespace: str = "/") -> dict[str, dict[str, Any]]:
    """``node_params`` that give every node of a lockstep graph the old QoS profile."""
    from auv_sync_ros.ros.qos import graph_overrides

    return {n: graph_overrides(n, namespace, True, durability=OLD_QOS_DURABILITY) for n in topics.NODES}


def realtime_figures(jitter_ms: NDArray[np.float64], latency_ms: NDArray[np.float64],
                     cond: dict[str, Any]) -> list[Figure]:
    """Jitter and latency percentiles of one realtime run (spread over every sample)."""
    if jitter_ms.size < 10 or latency_ms.size < 10:
        reason = (f"too few samples (jitter {jitter_ms.size}, latency {latency_ms.size}): "
                  "the graph did not run")
        return _realtime_na(reason)
    j = spread(jitter_ms, percentiles=(99,))
    lat = spread(latency_ms, percentiles=(99,))
    return [
        figure("realtime.jitter_p50_ms", _RT, "command period jitter p50", "ms", j["median"], spread_=j,
               conditions=cond),
        figure("realtime.jitter_p99_ms", _RT, "command period jitter p99", "ms", j["p99"], spread_=j,
               target=("<=", JITTER_P99_TARGET_MS), conditions=cond),
        figure("realtime.jitter_max_ms", _RT, "command period jitter max", "ms", j["max"], spread_=j,
               conditions=cond),
        figure("realtime.latency_p50_ms", _RT, "state-to-command latency p50", "ms", lat["median"],
               spread_=lat, conditions=cond),
        figure("realtime.latency_p99_ms", _RT, "state-to-command latency p99", "ms", lat["p99"], spread_=lat,
               target=("<=", LATENCY_P99_TARGET_MS), conditions=cond),
    ]


def timer_ratio_figure(rows: list[dict[str, Any]], length_s: float) -> Figure:
    """Command period jitter p99 of the realtime graph over a bare rclpy timer's, side by side
    (:mod:`auv_sync_ros.bench.jitter`); median over interleaved repetitions."""
    from auv_sync_ros.bench.jitter import RATIO_TARGET

    name = "command period jitter p99, graph / bare 100 Hz rclpy timer"
    ok = [r for r in rows if np.isfinite(r["ratio"])]
    if not ok:
        return not_available("realtime.jitter_p99_timer_ratio", _RT, name, "x",
                             "too few commands reached the reader", target=("<=", RATIO_TARGET))
    ratios = [r["ratio"] for r in ok]
    cond = {"length_s": length_s, "repetitions": len(ok), "order": "interleaved: graph, timer, graph",
            "recorder": "off", "reader": "the bench probe at SCHED_RR above the graph, reception timestamps",
            "graph_p99_ms": [round(r["graph_p99_ms"], 3) for r in ok],
            "timer_p99_ms": [round(r["timer_p99_ms"], 3) for r in ok],
            "graph_writer_p99_ms": [round(r["graph_src_p99_ms"], 3) for r in ok],
            "timer_writer_p99_ms": [round(r["timer_src_p99_ms"], 3) for r in ok],
            "timer_scheduling": ok[0]["timer_scheduling"],
            "statistic": "median over repetitions of the ratio"}
    return figure("realtime.jitter_p99_timer_ratio", _RT, name, "x", float(np.median(ratios)),
                  spread_=spread(ratios), target=("<=", RATIO_TARGET), conditions=cond)


def rss_figures(peaks: dict[str, list[float]], cond: dict[str, Any]) -> list[Figure]:
    """Peak RSS (MiB) of each node, the largest over the graphs it ran in."""
    figs = []
    for n in NODES:
        v = peaks.get(n)
        if v:
            figs.append(figure(f"rss.{n}.mib", _RSS, n, "MiB", max(v), spread_=spread(v), conditions=cond))
        else:
            figs.append(not_available(f"rss.{n}.mib", _RSS, n, "MiB",
                                      f"no {n} process in the benchmark graphs"))
    return figs


class _Run:
    """One benchmark graph: the launcher's Graph, the probe, and peak RSS sampled while it runs."""

    def __init__(self, sc: Scenario, mode: str, duration: float, domain_id: int | None,
                 record_dir: Path | None, node_params: dict[str, dict[str, Any]] | None = None) -> None:
        from auv_sync_ros.launch.graph import Graph

        self.peaks: dict[str, float] = {}
        # (wall s, CPU s) per node at the unpause and at the latest sample: CPU use during the mission.
        self.cpu_first: dict[str, tuple[float, float]] = {}
        self.cpu_last: dict[str, tuple[float, float]] = {}
        self.graph = Graph(sc, duration=duration, mode=mode, domain_id=domain_id, record_dir=record_dir,
                           progress=lambda _p: self.sample(), node_params=node_params)

    def sample(self, cpu: bool = True) -> None:
        """Read every live node's peak RSS (and CPU time, while the mission runs)."""
        # VmHWM only grows, so the last reading before a process exits is its peak.
        for name, n in self.graph.nodes.items():
            if n.proc is not None and n.proc.poll() is None:
                v = peak_rss_mib(n.proc.pid)
                if v is not None:
                    self.peaks[name] = max(v, self.peaks.get(name, 0.0))
                c = cpu_seconds(n.proc.pid) if cpu else None
                if c is not None:
                    self.cpu_first.setdefault(name, (time.monotonic(), c))
                    self.cpu_last[name] = (time.monotonic(), c)

    def cpu_cores(self) -> dict[str, float]:
        """Mean CPU use of each node during the mission (cores: 1.0 = one core busy all the time)."""
        out = {}
        for name, (t1, c1) in self.cpu_last.items():
            t0, c0 = self.cpu_first[name]
            if t1 - t0 > 0.5:
                out[name] = round((c1 - c0) / (t1 - t0), 3)
        return out

    def run(self, timeout: float, ready_timeout: float, probe: bool = True) -> tuple[dict[str, Any], float]:
        """Start, probe, unpause, wait for the end; returns (probe recording, start-up s).

        Without ``probe`` the recording is empty: the lockstep figures come from the clock's own
        timestamps, as a probe is one more reader on the loop's topics and slows every step.
        """
        g = self.graph
        try:
            g.start()
            with Probe(g.env) if probe else contextlib.nullcontext() as p:
                startup = g.wait_ready(ready_timeout)
                self.sample()
                g.wait(timeout)
                self.sample(cpu=False)
                rec = p.stop() if p is not None else {}
        finally:
            g.stop()
        return rec, startup


class LockstepRuns:
    """The lockstep runs of one bench run (timed by the clock node, no probe, no recorder).

    Under ``budget.shared_nominal`` a section that compares a graph against the nominal one (the
    link node, the estimators) reads the nominal run the lockstep section made instead of running
    the nominal graph again beside its own.
    """

    def __init__(self, budget: Budget, domain_id: int | None) -> None:
        self.budget = budget
        self.domain_id = domain_id
        self._kept: list[tuple[Scenario, _Run, float]] = []

    def run(self, sc: Scenario, mission: float, timeout: float, *, reuse: bool = False,
            node_params: dict[str, dict[str, Any]] | None = None) -> tuple[_Run, float, bool]:
        """``sc`` for ``mission`` s of sim time: (the run, its start-up s, whether it was an earlier
        run's). ``reuse``: an earlier run of ``sc`` will do, if the budget shares the nominal run."""
        sc = dataclasses.replace(sc, duration=mission)
        if reuse and self.budget.shared_nominal:
            for kept, r, startup in self._kept:
                if kept == sc:
                    return r, startup, True
        r = _Run(sc, "lockstep", mission, self.domain_id, None, node_params=node_params)
        _, startup = r.run(timeout=timeout, ready_timeout=self.budget.ready_timeout_s, probe=False)
        if node_params is None:  # a graph with parameters of its own is no other section's nominal
            self._kept = [k for k in self._kept if k[0] != sc] + [(sc, r, startup)]
        return r, startup, False


def _delivery_ms(rec: dict[str, Any]) -> float | None:
    """Median DDS delivery delay to the probe (received - source, ms) over every probed topic."""
    d = [(r - s) / 1e6 for t in rec.values() for s, r in zip(t["source_ns"], t["received_ns"], strict=True)]
    return round(float(np.median(d)), 3) if d else None


def _clock_wall_s(stats: dict[str, Any] | None) -> float | None:
    """Mission wall time (s) from the lockstep clock's stats line: t_0 published to the end (the
    monitor's progress at the last step: its outputs out, the controller's last status in)."""
    try:
        return float(stats["ended_monotonic_s"]) - float(stats["started_monotonic_s"])  # type: ignore[index]
    except (KeyError, TypeError, ValueError):
        return None


def _commands_sent(stats: dict[str, Any]) -> int:
    """Wrench commands the controller published, from a stopped graph's stats (0 without its line)."""
    return int((stats.get("controller") or {}).get("published", {}).get(topics.WRENCH_CMD, 0))


def lockstep_section(sc: Scenario, budget: Budget, domain_id: int | None, log: Callable[[str], None],
                     peaks: dict[str, list[float]], lockstep: LockstepRuns | None = None) -> list[Figure]:
    lockstep = lockstep or LockstepRuns(budget, domain_id)
    mission = budget.lockstep_mission_s
    runs: list[tuple[float, float, float, int]] = []
    cores: list[dict[str, float]] = []
    sched: dict[str, str] = {}
    old_rtf: list[float] = []
    for i in range(budget.lockstep_runs):
        # The old QoS side by side (interleaved, so a change of the machine's load hits both).
        log(f"lockstep graph, old QoS ({OLD_QOS_DURABILITY}): {mission:.0f}-s mission, run {i + 1}")
        r_old, _, _ = lockstep.run(sc, mission, 3.0 * mission + 60.0, node_params=old_qos_params())
        wall_old = _clock_wall_s(r_old.graph.stats.get("clock"))
        if wall_old:
            old_rtf.append(mission / wall_old)
        log(f"lockstep graph: {mission:.0f}-s mission, run {i + 1}/{budget.lockstep_runs}")
        r, startup, _ = lockstep.run(sc, mission, 3.0 * mission + 60.0)
        for k, v in r.peaks.items():
            peaks.setdefault(k, []).append(v)
        stats = r.graph.stats
        wall = _clock_wall_s(stats.get("clock"))
        n = _commands_sent(stats)
        if wall is None or n == 0:
            return _lockstep_na(f"the controller published {n} commands: the mission did not run")
        runs.append((mission, wall, startup, n))
        cores.append(r.cpu_cores())
        sched = {name: node.scheduling for name, node in r.graph.nodes.items()}
    figs = lockstep_figures(runs, mission)
    if old_rtf:
        figs.append(qos_ratio_figure([m / w for m, w, _, _ in runs], old_rtf, mission))
    else:
        figs.append(not_available("lockstep.qos_speed_ratio", _LOCK, "speed with the interoperable QoS / "
                                  "the old QoS", "x", "the old-QoS graph did not run",
                                  target=(">=", QOS_RATIO_TARGET)))
    steps = round(mission / sc.dt)
    for f in figs:
        f["conditions"]["probe"] = "none (timed by the clock node; a probe slows the loop)"
        f["conditions"]["recorder"] = "off"
        f["conditions"]["scheduling"] = sched
        f["conditions"]["cpu_cores_by_node"] = cores[-1]
        f["conditions"]["cpu_cores_total"] = round(sum(cores[-1].values()), 2)
        f["conditions"]["cpu_ms_per_step"] = round(
            sum(cores[-1].values()) * runs[-1][1] / steps * 1e3, 3)  # fmt: skip
    return figs


def realtime_section(sc: Scenario, budget: Budget, domain_id: int | None, log: Callable[[str], None],
                     peaks: dict[str, list[float]]) -> list[Figure]:
    length = budget.realtime_s
    log(f"realtime graph: {length:.0f} s with the recorder")
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_rt_") as tmp:
        r = _Run(sc, "realtime", length, domain_id, Path(tmp) / "bag")
        rec, _ = r.run(timeout=length + 60.0, ready_timeout=budget.ready_timeout_s)
    for k, v in r.peaks.items():
        peaks.setdefault(k, []).append(v)
    jit = command_period_jitter_ms(rec, sc.dt)
    lat = state_to_command_latency_ms(rec)
    answers, others = responses(rec)
    cond = {"length_s": length, "rtf": 1.0, "recorder": "on", "answered_samples": len(answers),
            "expected_samples": round(length / sc.dt) + 1, "other_commands": others,
            "other_commands_are": "watchdog zero wrenches (stale input) and duplicates: counted, not timed",
            "dds_delivery_ms": _delivery_ms(rec),
            "timestamps": "DDS source timestamps of the writers (system clock)",
            "cpu_cores_by_node": r.cpu_cores(), "cpu_cores_total": round(sum(r.cpu_cores().values()), 2)}
    figs = realtime_figures(jit, lat, cond)
    from auv_sync_ros.bench.jitter import interleaved

    reps, each = (1, 4.0) if budget.quick else (3, 20.0)
    log(f"realtime graph beside a bare rclpy timer: {reps} x ({each:.0f} s graph, {each:.0f} s timer)")
    try:
        figs.append(timer_ratio_figure(interleaved(reps, each, sc.dt, log=log, domain_id=domain_id), each))
    except (AuvSyncError, OSError, RuntimeError) as exc:
        figs.append(not_available("realtime.jitter_p99_timer_ratio", _RT,
                                  "command period jitter p99, graph / bare 100 Hz rclpy timer", "x",
                                  f"{type(exc).__name__}: {exc}"))
    return figs


def graph_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                  log: Callable[[str], None], lockstep: LockstepRuns | None = None) -> list[Figure]:
    """Lockstep, realtime and memory figures (or why each is not available); ``lockstep`` keeps the
    nominal run for the later sections under ``budget.shared_nominal``."""
    try:
        import auv_sync_ros.launch.graph  # noqa: F401 - only to tell a missing launcher apart
    except ImportError as exc:
        reason = f"the launcher (auv_sync_ros.launch.graph) cannot be imported: {exc}"
        return _lockstep_na(reason) + _realtime_na(reason) + _rss_na(reason)
    peaks: dict[str, list[float]] = {}
    figs: list[Figure] = []
    lockstep = lockstep or LockstepRuns(budget, domain_id)
    for section, na in ((functools.partial(lockstep_section, lockstep=lockstep), _lockstep_na),
                        (realtime_section, _realtime_na)):  # fmt: skip
        try:
            figs += section(sc, budget, domain_id, log, peaks)
        except (AuvSyncError, OSError, RuntimeError) as exc:  # a graph that fails explains its rows
            log(f"graph failed: {exc}")
            figs += na(f"{type(exc).__name__}: {exc}")
    cond = {"graphs": "every benchmark graph", "statistic": "largest VmHWM seen; spread over graphs",
            "sampled": "about once per wall second while the graph runs"}
    return figs + rss_figures(peaks, cond)
