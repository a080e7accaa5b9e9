"""The benchmark suite: runs every section, returns one report (see :mod:`auv_sync_ros.bench.results`)."""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from auv_sync_ros.bench.machine import load_average, machine_info
from auv_sync_ros.bench.results import SCHEMA, Figure
from auv_sync_ros.core import Scenario

NOISE_NOTE = (
    "Timings are wall-clock figures on the machine above and include whatever else it was running: "
    "compare the load average at start with the core count before trusting a missed target. "
    "Spreads are over repeated runs (or, for jitter and latency, over every sample of one run)."
)


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much each section measures; ``QUICK`` keeps the whole suite under a minute.

    Attributes
    ----------
    step_samples, step_repeats : int
        Mission states per timing pass, and passes (after one warm-up pass).
    offline_runs : int
        Offline missions per controller (the mission length is the scenario's, 200 s).
    lockstep_mission_s, lockstep_runs : float, int
        Simulated length and count of the lockstep graph runs.
    realtime_s : float
        Length of the realtime graph run (s of wall time).
    analyze_mission_s, analyze_runs : float, int
        Length of the recorded mission analysed, and analyses timed.
    ready_timeout_s : float
        How long a graph may take to come up before its rows say why they are not available.
    """

    step_samples: int
    step_repeats: int
    offline_runs: int
    lockstep_mission_s: float
    lockstep_runs: int
    realtime_s: float
    analyze_mission_s: float
    analyze_runs: int
    ready_timeout_s: float
    quick: bool


FULL = Budget(step_samples=2000, step_repeats=20, offline_runs=5, lockstep_mission_s=200.0, lockstep_runs=3,
              realtime_s=60.0, analyze_mission_s=200.0, analyze_runs=3, ready_timeout_s=60.0, quick=False)
QUICK = Budget(step_samples=400, step_repeats=5, offline_runs=1, lockstep_mission_s=20.0, lockstep_runs=1,
               realtime_s=4.0, analyze_mission_s=10.0, analyze_runs=1, ready_timeout_s=20.0, quick=True)


def _log(msg: str) -> None:
    print(f"bench: {msg}", file=sys.stderr, flush=True)


Section = Callable[[Scenario, Budget, int | None], list[Figure]]


def run_suite(budget: Budget, scenario: Scenario | None = None, domain_id: int | None = None,
              log: Callable[[str], None] = _log) -> dict[str, Any]:
    """Measure every figure under ``budget`` and return the report.

    Parameters
    ----------
    budget : Budget
        :data:`FULL` or :data:`QUICK`.
    scenario : Scenario, optional
        Default: the paper's scenario (200-s mission, dt = 0.01 s).
    domain_id : int, optional
        ROS_DOMAIN_ID of the benchmark graphs (default: a free one, leased per graph).
    """
    from auv_sync_ros.bench import bagfigs, graph, offline

    sc = scenario or Scenario()
    if not budget.quick:
        # The full run times whole missions of the scenario (the paper's: 200 s).
        budget = dataclasses.replace(budget, lockstep_mission_s=sc.duration, analyze_mission_s=sc.duration)
    t_start = time.perf_counter()
    load_start = load_average()
    date = datetime.now(UTC).replace(microsecond=0).isoformat()
    figs: list[Figure] = []
    log("controller step and offline missions")
    core, _ = offline.core_figures(sc, runs=budget.offline_runs, step_samples=budget.step_samples,
                                       step_repeats=budget.step_repeats)
    figs += core
    log("lockstep and realtime graphs")
    figs += graph.graph_figures(sc, budget, domain_id, log)
    log("recorder and analyze")
    figs += bagfigs.bag_figures(sc, budget, domain_id, log)
    return {
        "schema": SCHEMA,
        "quick": budget.quick,
        "date": date,
        "machine": machine_info(),
        "load_average": {"start": load_start, "end": load_average()},
        "noise_note": NOISE_NOTE,
        "figures": figs,
        "wall_time_s": time.perf_counter() - t_start,
    }
