"""The compiled mission (``core/fast.py``) beside ``simulate()``: mission time of each, per controller,
in the nominal sea and with every condition on (``harsh``), and the compile time a worker pays.

Missions alternate (compiled, Python, compiled, ...) so that a change of machine load hits both;
the speed-up is the median ratio of CPU times (this thread) of the pairs. Target (issue 14): the
campaign needs >= 20x ``simulate()``'s throughput on the nominal mission.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence

from auv_sync_ros.bench.budget import Budget
from auv_sync_ros.bench.conditions import QUICK_MISSION_S, conditions_on
from auv_sync_ros.bench.results import Figure, figure, spread
from auv_sync_ros.core import Scenario, Trajectory, simulate
from auv_sync_ros.errors import ModelError

SPEEDUP_TARGET = 20.0
GROUP = "compiled mission (core/fast.py) beside simulate()"
CONTROLLERS = ("osm_adp", "adp", "osm_adp_sampled", "pid", "smc", "osm_adp_robust")
"""One per compiled step (the two OSM-ADP ablations run OSM-ADP's, the robust ones the robust step)."""


def _timed(run: Callable[[Scenario, str], Trajectory], sc: Scenario, controller: str) -> tuple[float, float]:
    """Wall and CPU time (s) of one mission; a lost mission is timed to the loss, as both stop there."""
    c0, t0 = time.thread_time(), time.perf_counter()
    try:
        run(sc, controller)
    except ModelError:
        pass
    return time.perf_counter() - t0, time.thread_time() - c0


def mission_pairs(sc: Scenario, controller: str, runs: int) -> tuple[list[float], list[float], list[float]]:
    """CPU times of ``runs`` alternating compiled and Python missions after 1-s warm-ups, and the wall
    times of the compiled ones: ``(fast_cpu, sim_cpu, fast_wall)``. Every compiled mission starts
    without the kept AUV-M side (a mission on its own; a campaign's reuse is the campaign bench's)."""
    from auv_sync_ros.core import fast
    from auv_sync_ros.core.fast import simulate_fast

    short = dataclasses.replace(sc, duration=1.0)
    _timed(simulate_fast, short, controller)  # the compiled code loaded (or built) once per process
    _timed(simulate, short, controller)
    f_c, s_c, f_w = [], [], []
    for _ in range(runs):
        fast._master_memo.clear()
        w, c = _timed(simulate_fast, sc, controller)
        f_c.append(c)
        f_w.append(w)
        s_c.append(_timed(simulate, sc, controller)[1])
    return f_c, s_c, f_w


def harsh_over_nominal(nominal: Scenario, harsh: Scenario, controller: str, runs: int) -> list[float]:
    """CPU-time ratios of alternating compiled harsh and nominal missions (each without the kept
    AUV-M side): what the sea, the noise and the acoustic link's channel add to a compiled mission."""
    from auv_sync_ros.core import fast
    from auv_sync_ros.core.fast import simulate_fast

    for sc in (nominal, harsh):
        _timed(simulate_fast, dataclasses.replace(sc, duration=1.0), controller)
    out = []
    for _ in range(runs):
        fast._master_memo.clear()
        c_h = _timed(simulate_fast, harsh, controller)[1]
        fast._master_memo.clear()
        c_n = _timed(simulate_fast, nominal, controller)[1]
        out.append(c_h / c_n)
    return out


_FIRST_MISSION = (
    "import time; t0 = time.perf_counter()\n"
    "from auv_sync_ros.core.fast import warm_up\n"
    "warm_up({controllers!r})\n"
    "print(time.perf_counter() - t0)\n"
)


def first_missions_s(controllers: Sequence[str], cache_dir: str | None = None) -> float:
    """Wall time (s) of a fresh process's first 1-s mission of each controller (imports included):
    what a campaign worker pays before its first run. ``cache_dir``: an empty one times a cold compile."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = _FIRST_MISSION.format(controllers=tuple(controllers))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def fast_figures(
    scenario: Scenario, budget: Budget, controllers: Sequence[str] = CONTROLLERS
) -> list[Figure]:
    """Per sea and controller: compiled and Python mission CPU times and their ratio; compile times."""
    if budget.quick:  # the paper's two controllers, 20-s missions
        scenario = dataclasses.replace(scenario, duration=min(scenario.duration, QUICK_MISSION_S))
        controllers = controllers[:2]
    runs = max(budget.offline_runs, 3)
    figs: list[Figure] = []
    for sea, sc in (("nominal", scenario), ("harsh", conditions_on(scenario))):
        for c in controllers:
            f_c, s_c, f_w = mission_pairs(sc, c, runs)
            ratio = [s / f for s, f in zip(s_c, f_c, strict=True)]
            cond = {"controller": c, "sea": sea, "mission_s": sc.duration, "runs": runs,
                    "statistic": "median over alternating pairs after 1-s warm-ups (CPU time, this thread)"}
            pre = f"fast.{sea}.{c}"
            figs += [
                figure(f"{pre}.cpu_s", GROUP, f"{sea} {c}: compiled mission CPU time", "s",
                       spread(f_c)["median"], spread_=spread(f_c), conditions=cond),
                figure(f"{pre}.wall_s", GROUP, f"{sea} {c}: compiled mission wall time", "s",
                       spread(f_w)["median"], spread_=spread(f_w), conditions=cond),
                figure(f"{pre}.simulate_cpu_s", GROUP, f"{sea} {c}: simulate() CPU time", "s",
                       spread(s_c)["median"], spread_=spread(s_c), conditions=cond),
                figure(f"{pre}.speedup", GROUP, f"{sea} {c}: simulate() / compiled", "x",
                       spread(ratio)["median"], spread_=spread(ratio),
                       target=(">=", SPEEDUP_TARGET) if sea == "nominal" else None, conditions=cond),
            ]  # fmt: skip
    for c in controllers:
        r = harsh_over_nominal(scenario, conditions_on(scenario), c, runs)
        cond = {"controller": c, "mission_s": scenario.duration, "runs": runs,
                "statistic": "median of CPU-time ratios of alternating compiled harsh / nominal missions"}
        figs.append(figure(f"fast.harsh_over_nominal.{c}", GROUP, f"{c}: compiled harsh mission / nominal",
                           "x", spread(r)["median"], spread_=spread(r), conditions=cond))  # fmt: skip
    cond = {"controllers": list(controllers), "statistic": "one fresh process: imports, compiled code "
            "loaded from numba's cache, one 1-s mission per controller"}  # fmt: skip
    figs.append(figure("fast.first_missions_warm_s", GROUP, "worker start, cache warm", "s",
                       first_missions_s(controllers), conditions=cond))
    if not budget.quick:
        with tempfile.TemporaryDirectory(prefix="auv-sync-numba-") as tmp:
            cold = first_missions_s(controllers, tmp)
        figs.append(figure("fast.first_missions_cold_s", GROUP, "worker start, empty cache (compile)", "s",
                           cold, conditions={**cond, "statistic": "as warm, with an empty NUMBA_CACHE_DIR"}))
    return figs
