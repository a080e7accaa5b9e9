"""Navigation (core/navigation/): the estimator step's CPU time, and the estimator graph's speed.

``navigation_figures`` (a section of ``auv-sync bench``):

* ``navigation.step_ratio``: CPU time of one estimator step (AUV-S's: model-aided, every sensor of
  the ``navigation`` scenario, delayed USBL fixes re-fused) over one OSM-ADP controller step, both
  timed in the same run over the same mission samples, alternately (target <= 2);
* ``navigation.rtf_ratio``: the lockstep graph's real-time factor with the sensors and estimators
  (``navigation``) over the same graph without them (the paper's scenario), run alternately.

``python -m auv_sync_ros.bench.navigation`` prints the step figures only (no graph).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import Scenario, make_controller, simulate
from auv_sync_ros.core.navigation.estimator import Estimator
from auv_sync_ros.core.navigation.sensors import Readings, SensorSuite, initial_estimate
from auv_sync_ros.errors import EXIT_USAGE, AuvSyncError

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget
    from auv_sync_ros.bench.graph import LockstepRuns

STEP_RATIO_TARGET = 2.0
_GROUP = "navigation: sensors and estimators"
_RTF_RATIO = "lockstep real-time factor with estimators / without"


def navigation_scenario(sc: Scenario, duration: float) -> Scenario:
    """The library's ``navigation`` scenario over ``duration`` s, on ``sc``'s vehicles and gains."""
    from auv_sync_ros.config import load_scenario

    nav = load_scenario(scenario="navigation", overrides=[f"duration={duration:g}"])
    return dataclasses.replace(
        sc, duration=duration, sensors=nav.sensors, navigation=nav.navigation, seed=nav.seed
    )


def step_times(sc: Scenario, duration: float = 20.0, repeats: int = 5) -> dict[str, list[float]]:
    """CPU seconds per step of AUV-S's estimator and of the OSM-ADP controller, ``repeats`` passes
    each, alternately, over the samples of a ``duration``-s ``navigation`` mission."""
    nav = navigation_scenario(sc, duration)
    traj = simulate(nav, "osm_adp")
    n = len(traj)
    xs = [tuple(r) for r in traj.eta_s.tolist()]
    xs = [(*e, *v) for e, v in zip(xs, traj.nu_s.tolist(), strict=True)]
    suite = SensorSuite(nav.sensors.slave, "slave", nav.seed, nav.dt)
    readings: list[Readings] = [suite.sample(k, x) for k, x in enumerate(xs)]
    wrench = [(0.0,) * 5] + [tuple(w) for w in traj.wrench_s.tolist()[:-1]]
    assert traj.eta_m_meas is not None and traj.nu_m_meas is not None
    assert traj.eta_s_meas is not None and traj.nu_s_meas is not None
    ym = [(*e, *v) for e, v in zip(traj.eta_m_meas.tolist(), traj.nu_m_meas.tolist(), strict=True)]
    ys = [(*e, *v) for e, v in zip(traj.eta_s_meas.tolist(), traj.nu_s_meas.tolist(), strict=True)]
    p = nav.navigation.slave
    x0 = initial_estimate(nav.x0_slave, p.initial_estimate_covariance, "slave", nav.seed)
    out: dict[str, list[float]] = {"estimator": [], "controller": []}
    for _ in range(repeats + 1):  # the first pass warms up, not kept
        est = Estimator(p, nav.controller_model().slave, nav.dt, x0)
        t0 = time.process_time()
        for k in range(n):
            est.step(k, readings[k], wrench[k])
        te = (time.process_time() - t0) / n
        ctrl = make_controller("osm_adp", nav.controller_model())
        state = ctrl.initial_state()
        t0 = time.process_time()
        for k in range(n):
            state = ctrl.step(k * nav.dt, ym[k], ys[k], state).state
        tc = (time.process_time() - t0) / n
        out["estimator"].append(te)
        out["controller"].append(tc)
    return {k: v[1:] for k, v in out.items()}


def _na(reason: str) -> list[Figure]:
    return [not_available("navigation.rtf_ratio", _GROUP, _RTF_RATIO,
                          "x", reason)]  # fmt: skip


def navigation_figures(sc: Scenario, budget: Budget, domain_id: int | None, log: Callable[[str], None],
                       lockstep: LockstepRuns | None = None) -> list[Figure]:  # fmt: skip
    """The estimator step against the controller step, and the estimator graph's speed (or why not)."""
    t = step_times(sc, 5.0 if budget.quick else 20.0, max(2, budget.step_repeats))
    ratios = [e / c for e, c in zip(t["estimator"], t["controller"], strict=True)]
    cond = {"scenario": "navigation (AUV-S's estimator: every sensor, model-aided)", "controller": "osm_adp",
            "timed_by": "time.process_time over the same samples, alternately",
            "statistic": "median over passes"}  # fmt: skip
    figs = [
        figure("navigation.estimator_step_us", _GROUP, "estimator step (AUV-S)", "us",
               spread(t["estimator"])["median"] * 1e6, spread_=spread([v * 1e6 for v in t["estimator"]]),
               conditions=cond),
        figure("navigation.step_ratio", _GROUP, "estimator step / controller step", "x",
               spread(ratios)["median"], spread_=spread(ratios), target=("<=", STEP_RATIO_TARGET),
               conditions=cond),
    ]  # fmt: skip
    if lockstep is None:
        from auv_sync_ros.bench.graph import LockstepRuns

        lockstep = LockstepRuns(budget, domain_id)
    return figs + _graph_figures(sc, budget, lockstep, log)


def _graph_figures(sc: Scenario, budget: Budget, lockstep: LockstepRuns,
                   log: Callable[[str], None]) -> list[Figure]:  # fmt: skip
    from auv_sync_ros.bench.graph import _clock_wall_s, _commands_sent

    mission = budget.lockstep_mission_s
    shared = False
    variants = (("nominal", sc), ("estimators", navigation_scenario(sc, mission)))
    rtf: dict[str, list[float]] = {"nominal": [], "estimators": []}
    try:
        for i in range(budget.lockstep_runs):
            for name, scen in variants:
                log(f"lockstep graph ({name}): {mission:.0f}-s mission, run {i + 1}/{budget.lockstep_runs}")
                r, _, reused = lockstep.run(scen, mission, 5.0 * mission + 60.0, reuse=name == "nominal")
                shared |= reused
                stats = r.graph.stats
                wall = _clock_wall_s(stats.get("clock"))
                n = _commands_sent(stats)
                if wall is None or n != round(mission / sc.dt) + 1:
                    return _na(
                        f"{name} graph: the controller published {n} commands: the mission did not run"
                    )
                rtf[name].append(mission / wall)
    except (AuvSyncError, OSError, RuntimeError) as exc:
        log(f"graph failed: {exc}")
        return _na(f"{type(exc).__name__}: {exc}")
    ratios = [e / n for e, n in zip(rtf["estimators"], rtf["nominal"], strict=True)]
    order = ("estimators; nominal: the lockstep section's run" if shared
             else "nominal, estimators, alternately")  # fmt: skip
    cond = {"mission_s": mission, "runs": budget.lockstep_runs, "order": order,
            "timed_by": "the clock node's stats (as lockstep.rtf)"}  # fmt: skip
    return [
        figure("navigation.lockstep_rtf", _GROUP, "lockstep real-time factor with estimators", "x",
               spread(rtf["estimators"])["median"], spread_=spread(rtf["estimators"]), conditions=cond),
        figure("navigation.rtf_ratio", _GROUP, _RTF_RATIO, "x",
               spread(ratios)["median"], spread_=spread(ratios), conditions=cond),
    ]  # fmt: skip


def consistency(
    scenario: str, controller: str = "osm_adp", after: float = 10.0
) -> dict[str, dict[str, float]]:
    """Each vehicle's estimator against the truth over a mission of library ``scenario``: RMS errors
    of position, body velocity (u v w), pitch and yaw, the mean NEES of the 10-state after ``after``
    s and the shares inside / above / below its 95 % chi-square band (docs/navigation.md)."""
    import numpy as np

    from auv_sync_ros.config import load_scenario
    from auv_sync_ros.core.navigation.loop import chi2_band

    tr = simulate(load_scenario(scenario=scenario), controller)
    lo, hi = chi2_band(10)
    late = tr.t >= after
    out = {}
    for v, name in (("m", "master"), ("s", "slave")):
        eta, nu = getattr(tr, f"eta_{v}"), getattr(tr, f"nu_{v}")
        em, nm, nees = getattr(tr, f"eta_{v}_meas"), getattr(tr, f"nu_{v}_meas"), getattr(tr, f"nees_{v}")
        if em is None or nees is None:
            raise AuvSyncError(f"{scenario}: no estimator (navigation.mode: estimator)")
        n = nees[late]
        out[name] = {
            "rms_position_m": float(np.sqrt(np.mean(np.sum((em[:, :3] - eta[:, :3]) ** 2, axis=1)))),
            "rms_velocity_m_s": float(np.sqrt(np.mean(np.sum((nm[:, :3] - nu[:, :3]) ** 2, axis=1)))),
            "rms_pitch_rad": float(np.sqrt(np.mean((em[:, 3] - eta[:, 3]) ** 2))),
            "rms_yaw_rad": float(np.sqrt(np.mean((em[:, 4] - eta[:, 4]) ** 2))),
            "nees_mean": float(n.mean()),
            "nees_in_band": float(np.mean((n >= lo) & (n <= hi))),
            "nees_above": float(np.mean(n > hi)),
            "nees_below": float(np.mean(n < lo)),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m auv_sync_ros.bench.navigation [--consistency SCENARIO]``: the step figures, or the
    estimators' consistency over a mission of a library scenario (``navigation``, ``harsh_nav``)."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.bench.navigation", description=main.__doc__)
    ap.add_argument("--consistency", metavar="SCENARIO", help="print the estimators' consistency instead")
    args = ap.parse_args(argv)
    if args.consistency:
        try:
            print(json.dumps(consistency(args.consistency), indent=1))
        except AuvSyncError as exc:  # a lost mission (ModelError), a bad scenario: one line, as the CLI
            print(f"{ap.prog}: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        return 0
    t = step_times(Scenario())
    e, c = spread(t["estimator"])["median"], spread(t["controller"])["median"]
    ratio = spread([a / b for a, b in zip(t["estimator"], t["controller"], strict=True)])["median"]
    est, ctl = f"{e * 1e6:.0f} us", f"{c * 1e6:.0f} us"
    print(f"estimator step (AUV-S) {est}, controller step (osm_adp) {ctl}, ratio {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
