"""Jitter, latency and rate from probe recordings (pure functions; no ROS).

A recording maps a topic to ``{"stamp_ns", "source_ns", "received_ns"}`` lists (see
:mod:`auv_sync_ros.bench.probe`). Transient-local history can deliver a sample twice to a late
reader, so every function keeps the first sample of each stamp.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.interface import topics

Recording = Mapping[str, Mapping[str, Sequence[int]]]


def by_stamp(rec: Mapping[str, Sequence[int]], field: str = "source_ns") -> dict[int, int]:
    """``{stamp_ns: field}`` keeping the first sample of each stamp."""
    out: dict[int, int] = {}
    for s, v in zip(rec["stamp_ns"], rec[field], strict=True):
        out.setdefault(int(s), int(v))
    return out


def responses(recording: Recording) -> tuple[dict[int, int], int]:
    """The command that answered each pair of states, and how many commands answered none.

    For every stamp t_k the answer is the first command stamped t_k written after both states
    stamped t_k (writer clocks). Any other command (the controller's stale-input watchdog publishes
    a zero wrench stamped "now", which can precede the late states of that stamp) is counted, not
    timed: it is not a response to the states.

    Returns
    -------
    answers : dict
        ``{stamp_ns: command source_ns}``.
    others : int
        Commands that are not an answer (watchdog commands, duplicates, stamps without both states).
    """
    om = by_stamp(recording[topics.ODOM_MASTER])
    os_ = by_stamp(recording[topics.ODOM_SLAVE])
    cmd = recording[topics.WRENCH_CMD]
    answers: dict[int, int] = {}
    others = 0
    for s_raw, c_raw in zip(cmd["stamp_ns"], cmd["source_ns"], strict=True):
        s, c = int(s_raw), int(c_raw)
        if s in answers or s not in om or s not in os_ or c < max(om[s], os_[s]):
            others += 1
        else:
            answers[s] = c
    return answers, others


def command_period_jitter_ms(recording: Recording, dt: float, rtf: float = 1.0) -> NDArray[np.float64]:
    """``|period - dt / rtf|`` (ms) between the answers to consecutive samples (writer timestamps).

    Parameters
    ----------
    recording : Recording
        Must hold both odometry topics and :data:`topics.WRENCH_CMD`.
    dt : float
        Controller sample period (s, simulated time).
    rtf : float
        Real-time factor of the clock (wall period = dt / rtf).
    """
    cmd, _ = responses(recording)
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
    """Per sample k: the answering command written minus the later of the two states written (ms)."""
    om = by_stamp(recording[topics.ODOM_MASTER])
    os_ = by_stamp(recording[topics.ODOM_SLAVE])
    cmd, _ = responses(recording)
    return np.array([(c - max(om[s], os_[s])) / 1e6 for s, c in cmd.items()], dtype=float)
