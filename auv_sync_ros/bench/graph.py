"""Figures of the ROS 2 graph: lockstep mission rate, realtime jitter and latency, node memory.

Every graph runs loopback-only on its own domain (the launcher's DDS isolation), with the
timestamp probe (:mod:`auv_sync_ros.bench.probe`) subscribed to the states and the command.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from auv_sync_ros.bench.results import Figure, not_available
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


def graph_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                  log: Callable[[str], None]) -> list[Figure]:
    """Lockstep, realtime and memory figures (or why each is not available)."""
    reason = "the launcher API (auv_sync_ros.launch.Graph) is not in this build"
    return _lockstep_na(reason) + _realtime_na(reason) + _rss_na(reason)
