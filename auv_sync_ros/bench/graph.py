"""Figures of the ROS 2 graph: lockstep mission rate, realtime jitter and latency, node memory.

Every graph runs loopback-only on its own domain (the launcher's DDS isolation), with the
timestamp probe (:mod:`auv_sync_ros.bench.probe`) subscribed to the states and the command.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import Scenario

if TYPE_CHECKING:
    from auv_sync_ros.bench.suite import Budget

LOCKSTEP_RTF_TARGET = 20.0
JITTER_P99_TARGET_MS = 1.0
LATENCY_P99_TARGET_MS = 2.0
NODES = ("clock", "plant_master", "plant_slave", "controller", "monitor", "recorder")

_LOCK = "lockstep graph"
_RT = "realtime graph"
_RSS = "peak memory (RSS)"


def _lockstep_na(reason: str) -> list[Figure]:
    return [
        not_available("lockstep.wall_s", _LOCK, "mission wall time", "s", reason),
        not_available("lockstep.rtf", _LOCK, "real-time ratio", "x", reason,
                      target=(">=", LOCKSTEP_RTF_TARGET)),
        not_available("lockstep.startup_s", _LOCK, "start to first command", "s", reason),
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
    """Figures of lockstep runs, each ``(simulated s, wall s, start-to-first-command s, commands)``.

    Wall time runs from the first to the last command (the mission itself); the start-up of the
    processes is its own figure, as it does not grow with the mission.
    """
    walls = [w for _, w, _, _ in runs]
    rtf = [sim / w for sim, w, _, _ in runs]
    starts = [s for _, _, s, _ in runs]
    cond = {"mission_s": mission_s, "runs": len(runs), "commands_per_run": [n for *_, n in runs],
            "statistic": "median over runs; wall time from the first to the last command"}
    return [
        figure("lockstep.wall_s", _LOCK, "mission wall time", "s", spread(walls)["median"],
               spread_=spread(walls), conditions=cond),
        figure("lockstep.rtf", _LOCK, "real-time ratio", "x", spread(rtf)["median"], spread_=spread(rtf),
               target=(">=", LOCKSTEP_RTF_TARGET), conditions=cond),
        figure("lockstep.startup_s", _LOCK, "start to first command", "s", spread(starts)["median"],
               spread_=spread(starts), conditions=cond),
    ]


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


def graph_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                  log: Callable[[str], None]) -> list[Figure]:
    """Lockstep, realtime and memory figures (or why each is not available)."""
    reason = "the launcher API (auv_sync_ros.launch.Graph) is not in this build"
    return _lockstep_na(reason) + _realtime_na(reason) + _rss_na(reason)
