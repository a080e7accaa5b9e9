"""Figures of the ROS-free core: one controller step, and the offline 200-s mission."""

from __future__ import annotations

import dataclasses
import time
import timeit
from collections.abc import Sequence
from typing import Any

from auv_sync_ros.bench.results import Figure, figure, spread
from auv_sync_ros.core import CONTROLLERS, Scenario, Trajectory, make_controller, simulate

STEP_TARGET_US = 20.0
OFFLINE_WALL_TARGET_S = 1.0
OFFLINE_RTF_TARGET = 200.0

_STEP_GROUP = "controller step"
_OFFLINE_GROUP = "offline 200-s mission"


def mission_runs(scenario: Scenario, controller: str, runs: int) -> tuple[list[float], Trajectory]:
    """Wall times (s) of ``runs`` offline missions after a short warm-up, and the last trajectory.

    The warm-up (a 1-s mission) pays the one-off costs (imports, first allocations) that a user
    running many missions does not pay per mission.
    """
    simulate(dataclasses.replace(scenario, duration=1.0), controller)
    walls = []
    traj = None
    for _ in range(runs):
        t0 = time.perf_counter()
        traj = simulate(scenario, controller)
        walls.append(time.perf_counter() - t0)
    assert traj is not None
    return walls, traj


def offline_figures(scenario: Scenario, controller: str, walls: Sequence[float]) -> list[Figure]:
    """Wall time and real-time ratio (simulated s per wall s) of the offline missions."""
    cond = {"controller": controller, "mission_s": scenario.duration, "dt_s": scenario.dt,
            "runs": len(walls), "statistic": "median over runs after a 1-s warm-up mission"}
    rtf = [scenario.duration / w for w in walls]
    return [
        figure(f"offline.{controller}.wall_s", _OFFLINE_GROUP, f"{controller} wall time", "s",
               spread(walls)["median"], spread_=spread(walls), target=("<=", OFFLINE_WALL_TARGET_S),
               conditions=cond),
        figure(f"offline.{controller}.rtf", _OFFLINE_GROUP, f"{controller} real-time ratio", "x",
               spread(rtf)["median"], spread_=spread(rtf), target=(">=", OFFLINE_RTF_TARGET),
               conditions=cond),
    ]


StepInput = tuple[float, tuple[float, ...], tuple[float, ...], Any]


def step_inputs(traj: Trajectory, count: int) -> list[StepInput]:
    """``count`` (t, x_master, x_slave, state) samples spread over a closed-loop run.

    Stepping real mission states (transient and steady state, guard on and off) times the branches
    a mission takes; repeating one state would time only one of them.
    """
    from auv_sync_ros.core import ControllerState

    n = len(traj)
    idx = [round(i * (n - 1) / max(count - 1, 1)) for i in range(count)]
    out = []
    for k in idx:
        xm = tuple(float(v) for v in (*traj.eta_m[k], *traj.nu_m[k]))
        xs = tuple(float(v) for v in (*traj.eta_s[k], *traj.nu_s[k]))
        out.append((float(traj.t[k]), xm, xs, ControllerState(tuple(float(w) for w in traj.weights[k]))))
    return out


def step_times_us(scenario: Scenario, controller: str, traj: Trajectory, *, samples: int,
                  repeats: int) -> list[float]:
    """Mean time of one ``step`` (µs) in each of ``repeats`` passes over ``samples`` mission states.

    timeit turns the garbage collector off during a pass, as a steady control loop sees it; the
    first pass is a warm-up and is discarded.
    """
    ctrl = make_controller(controller, scenario)
    inputs = step_inputs(traj, samples)
    step = ctrl.step

    def one_pass() -> None:
        for t, xm, xs, st in inputs:
            step(t, xm, xs, st)

    timer = timeit.Timer(one_pass, timer=time.perf_counter)
    passes = timer.repeat(repeat=repeats + 1, number=1)[1:]
    return [p / len(inputs) * 1e6 for p in passes]


def step_figure(controller: str, times_us: Sequence[float], samples: int) -> Figure:
    sp = spread(times_us)
    return figure(f"step.{controller}.us", _STEP_GROUP, f"{controller} step", "µs", sp["median"], spread_=sp,
                  target=("<=", STEP_TARGET_US),
                  conditions={"controller": controller, "states_per_pass": samples, "passes": len(times_us),
                              "statistic": "median over passes of the mean step time; 1 warm-up pass"})


def core_figures(scenario: Scenario, *, runs: int, step_samples: int, step_repeats: int,
                 controllers: Sequence[str] = CONTROLLERS) -> tuple[list[Figure], dict[str, Trajectory]]:
    """Step and offline-mission figures for every controller, and each controller's trajectory."""
    figs: list[Figure] = []
    trajs: dict[str, Trajectory] = {}
    for c in controllers:
        walls, traj = mission_runs(scenario, c, runs)
        trajs[c] = traj
        figs.append(step_figure(c, step_times_us(scenario, c, traj, samples=step_samples,
                                                 repeats=step_repeats), step_samples))
        figs.extend(offline_figures(scenario, c, walls))
    return figs, trajs
