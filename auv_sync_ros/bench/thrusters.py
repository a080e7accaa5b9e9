"""Thrust allocation's cost beside the controller step (core/actuation, docs/thrusters.md).

``thruster_figures`` (a section of ``auv-sync bench``): one constrained allocation of the
``paper_six`` layout and one OSM-ADP controller step, timed interleaved over the same samples of a
mission flown with that layout (so both see the same machine load and the same mix of attainable
and saturated demands), reported as p50 and p99 and as their ratios (target: allocation p99 <=
the controller's p99). ``pinv`` is timed alongside for reference.
"""

from __future__ import annotations

import dataclasses
import gc
import time
from typing import TYPE_CHECKING

import numpy as np

from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import Scenario, make_controller, simulate
from auv_sync_ros.core.actuation.allocation import Allocator
from auv_sync_ros.errors import AuvSyncError

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget

LAYOUT = "paper_six"
RATIO_TARGET = 1.0
_GROUP = "thrust allocation (paper_six layout)"


def thruster_figures(sc: Scenario, budget: Budget) -> list[Figure]:
    """Allocation step p50/p99 and their ratios to the controller step's, measured interleaved."""
    from auv_sync_ros.config import load_layout

    try:
        layout = load_layout(LAYOUT)
        th = dataclasses.replace(sc.thrusters, layout=LAYOUT, spec=layout, failures="")
        mission = dataclasses.replace(sc, thrusters=th, thruster_lag=dataclasses.replace(sc.thruster_lag,
                                      time_constant=(0.0,) * 5), duration=min(sc.duration, 20.0))  # fmt: skip
        traj = simulate(mission, "osm_adp")
    except AuvSyncError as exc:
        reason = f"{type(exc).__name__}: {exc}"
        return [not_available("thrusters.alloc_p99_ratio", _GROUP, "allocation p99 / controller step p99",
                              "x", reason, target=("<=", RATIO_TARGET))]  # fmt: skip
    ctrl = make_controller("osm_adp", mission)
    alloc = Allocator(layout, th.allocation, th.weight)
    anchor = Allocator(layout, "pinv")
    n = len(traj)
    idx = np.linspace(0, n - 1, min(budget.step_samples, n)).astype(int)
    xm = np.hstack([traj.eta_m, traj.nu_m])
    xs = np.hstack([traj.eta_s, traj.nu_s])
    state = ctrl.initial_state()
    inputs = [(float(traj.t[k]), tuple(xm[k]), tuple(xs[k]), tuple(traj.wrench_s[k])) for k in idx]
    t_ctrl: list[float] = []
    t_alloc: list[float] = []
    t_pinv: list[float] = []
    clock = time.perf_counter
    gc.disable()
    try:
        for _ in range(budget.step_repeats):
            for t, a, b, w in inputs:
                c0 = clock()
                ctrl.step(t, a, b, state)
                c1 = clock()
                alloc.allocate(w)
                c2 = clock()
                anchor.allocate(w)
                c3 = clock()
                t_ctrl.append((c1 - c0) * 1e6)
                t_alloc.append((c2 - c1) * 1e6)
                t_pinv.append((c3 - c2) * 1e6)
    finally:
        gc.enable()
    sc_, sa, sp = (spread(x, percentiles=(99,)) for x in (t_ctrl, t_alloc, t_pinv))
    saturated = float(np.mean([not alloc.attainable(w) for *_, w in inputs]))
    cond = {"layout": LAYOUT, "samples": len(inputs), "repeats": budget.step_repeats,
            "unattainable_share": saturated, "mission_s": mission.duration,
            "statistic": "controller step, allocation and pinv timed in turn on each sample"}  # fmt: skip
    return [
        figure("thrusters.alloc_p50_us", _GROUP, "constrained allocation p50", "us", sa["median"], spread_=sa,
               conditions=cond),
        figure("thrusters.alloc_p99_us", _GROUP, "constrained allocation p99", "us", sa["p99"],
               conditions=cond),
        figure("thrusters.pinv_p50_us", _GROUP, "pinv + clamp p50", "us", sp["median"], spread_=sp,
               conditions=cond),
        figure("thrusters.ctrl_p99_us", _GROUP, "OSM-ADP controller step p99 (same run)", "us", sc_["p99"],
               spread_=sc_, conditions=cond),
        figure("thrusters.alloc_p50_ratio", _GROUP, "allocation p50 / controller step p50", "x",
               sa["median"] / sc_["median"], conditions=cond),
        figure("thrusters.alloc_p99_ratio", _GROUP, "allocation p99 / controller step p99", "x",
               sa["p99"] / sc_["p99"], target=("<=", RATIO_TARGET), conditions=cond),
    ]  # fmt: skip
