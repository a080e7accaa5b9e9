"""Jitter, latency and rate from probe recordings (pure functions; no ROS).

A recording maps a topic to ``{"stamp_ns", "source_ns", "received_ns"}`` lists (see
:mod:`auv_sync_ros.bench.probe`). Transient-local history can deliver a sample twice to a late
reader, so every function keeps the first sample of each stamp.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.ros import topics

Recording = Mapping[str, Mapping[str, Sequence[int]]]


def by_stamp(rec: Mapping[str, Sequence[int]], field: str = "source_ns") -> dict[int, int]:
    """``{stamp_ns: field}`` keeping the first sample of each stamp."""
    out: dict[int, int] = {}
    for s, v in zip(rec["stamp_ns"], rec[field], strict=True):
        out.setdefault(int(s), int(v))
    return out


def command_period_jitter_ms(recording: Recording, dt: float, rtf: float = 1.0) -> NDArray[np.float64]:
    """``|period - dt / rtf|`` (ms) between consecutive commands, from the writer's source timestamps.

    Parameters
    ----------
    recording : Recording
        Must hold :data:`topics.WRENCH_CMD`.
    dt : float
        Controller sample period (s, simulated time).
    rtf : float
        Real-time factor of the clock (wall period = dt / rtf).
    """
    cmd = by_stamp(recording[topics.WRENCH_CMD])
    stamps = sorted(cmd)
    if len(stamps) < 3:
        return np.zeros(0)
    src = np.array([cmd[s] for s in stamps], dtype=np.int64)
    st = np.array(stamps, dtype=np.int64)
    # Only consecutive samples: a lost command would otherwise count as one period of 2 dt.
    nominal = round(dt * 1e9)
    consecutive = np.diff(st) == nominal
    period_ns = np.diff(src)[consecutive]
    return np.abs(period_ns - nominal / rtf) / 1e6


def state_to_command_latency_ms(recording: Recording) -> NDArray[np.float64]:
    """Per sample k: command written minus the later of the two states stamped t_k written (ms)."""
    cmd = by_stamp(recording[topics.WRENCH_CMD])
    om = by_stamp(recording[topics.ODOM_MASTER])
    os_ = by_stamp(recording[topics.ODOM_SLAVE])
    lat = [(c - max(om[s], os_[s])) / 1e6 for s, c in cmd.items() if s in om and s in os_]
    return np.array(lat, dtype=float)


def mission_span(recording: Recording) -> tuple[float, float, int]:
    """(simulated s, wall s, commands) from the first to the last command seen."""
    cmd = by_stamp(recording[topics.WRENCH_CMD])
    if len(cmd) < 2:
        return 0.0, 0.0, len(cmd)
    stamps = sorted(cmd)
    return (stamps[-1] - stamps[0]) / 1e9, (cmd[stamps[-1]] - cmd[stamps[0]]) / 1e9, len(cmd)


def lockstep_stages_ms(recording: Recording, dt: float) -> dict[str, float]:
    """Median time (ms) of each hop of one lockstep step, from the writers' source timestamps.

    ``clock->states``: /clock t_k written to the later state stamped t_k written (both plants);
    ``states->command``: that state to the command stamped t_k (the controller);
    ``command->clock``: the command to /clock t_{k+1} (the clock's turn-around). Their sum is the
    wall time of one step, so the largest hop is what bounds the lockstep rate.
    """
    clk = by_stamp(recording[topics.CLOCK])
    cmd = by_stamp(recording[topics.WRENCH_CMD])
    om = by_stamp(recording[topics.ODOM_MASTER])
    os_ = by_stamp(recording[topics.ODOM_SLAVE])
    step = round(dt * 1e9)
    hops: dict[str, list[float]] = {"clock->states": [], "states->command": [], "command->clock": []}
    for s, c in cmd.items():
        if s in clk and s in om and s in os_ and s + step in clk:
            st = max(om[s], os_[s])
            hops["clock->states"].append((st - clk[s]) / 1e6)
            hops["states->command"].append((c - st) / 1e6)
            hops["command->clock"].append((clk[s + step] - c) / 1e6)
    return {k: float(np.median(v)) for k, v in hops.items() if v}
