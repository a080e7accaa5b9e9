"""The benchmark suite: runs every section, returns one report (see :mod:`auv_sync_ros.bench.results`)."""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from auv_sync_ros.bench.budget import Budget
from auv_sync_ros.bench.machine import load_average, machine_info
from auv_sync_ros.bench.results import SCHEMA, Figure
from auv_sync_ros.core import Scenario

NOISE_NOTE = (
    "Timings are wall-clock figures on the machine above and include whatever else it was running: "
    "compare the load average at start with the core count before trusting a missed target. "
    "Spreads are over repeated runs (or, for jitter and latency, over every sample of one run)."
)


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
    from auv_sync_ros.bench import bagfigs, graph, link, offline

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
    log("offline mission with the sea conditions on")
    from auv_sync_ros.bench import conditions

    figs += conditions.conditions_figures(sc, budget)
    log("thrust allocation beside the controller step")
    from auv_sync_ros.bench import thrusters

    figs += thrusters.thruster_figures(sc, budget)
    log("compiled mission (core/fast.py) beside simulate()")
    from auv_sync_ros.bench import fast

    figs += fast.fast_figures(sc, budget)
    log("campaign runner on every core, beside simulate() one mission at a time")
    from auv_sync_ros.bench import campaign

    figs += campaign.campaign_figures(sc, budget)
    log("lockstep and realtime graphs")
    lockstep = graph.LockstepRuns(budget, domain_id)  # the nominal run, shared under budget.shared_nominal
    figs += graph.graph_figures(sc, budget, domain_id, log, lockstep)
    log("lockstep graph with the link node, beside the nominal one")
    figs += link.link_figures(sc, budget, domain_id, log, lockstep)
    log("navigation: estimator step beside the controller step, the estimator graph beside the nominal")
    from auv_sync_ros.bench import navigation

    figs += navigation.navigation_figures(sc, budget, domain_id, log, lockstep)
    log("live view and auv-sync ctl (full bench only)")
    from auv_sync_ros.bench import liveview

    figs += liveview.liveview_figures(sc, budget, domain_id, log)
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
