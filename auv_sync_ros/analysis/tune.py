"""The one tuning procedure of the PID and SMC baselines (``docs/tuning.md``), rerunnable.

``python -m auv_sync_ros.analysis.tune`` reruns it on the nominal scenario (the paper's) and prints
the bandwidths found next to the defaults in :mod:`auv_sync_ros.core.baselines`.

Procedure, the same for both baselines: the structure of the gains is fixed by pole placement of the
linear loop with one bandwidth omega (:func:`~auv_sync_ros.core.baselines.pid_gains`: triple pole at
-omega; :func:`~auv_sync_ros.core.baselines.smc_gains`: surface and boundary-layer poles at -omega),
and omega is the root (``scipy.optimize.brentq``) of

    peak(omega) = max over t and over x, y, z of |tau_i|  -  the same peak of OSM-ADP

over the whole nominal mission: the same peak acceleration-level input as the paper's controller,
so the comparison is at equal actuator effort. The defaults are omega rounded to 3 significant digits
(kept as a number, :data:`~auv_sync_ros.core.baselines.PID_BANDWIDTH`).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from auv_sync_ros.core import Scenario, Trajectory, simulate
from auv_sync_ros.core.baselines import (
    PID_BANDWIDTH,
    SMC_BANDWIDTH,
    PidParams,
    SmcParams,
    pid_gains,
    smc_gains,
)

BRACKET = (0.05, 20.0)
"""omega search interval (1/s): at 0.05 every baseline's peak is below OSM-ADP's, at 20 it is at gamma."""
POSITION = [0, 1, 2]

Engine = Callable[[Scenario, str], Trajectory]
"""``(scenario, controller) -> Trajectory``: ``core.simulate`` or the compiled ``core.fast.simulate_fast``
(the same Trajectory, docs/fast-core.md), which runs the procedure's ~20 missions ~20x faster."""


def peak_tau(scenario: Scenario, controller: str, engine: Engine = simulate) -> float:
    """max over the mission and over x, y, z of |tau_i| (m/s²)."""
    traj = engine(scenario, controller)
    return float(np.max(np.abs(traj.tau[:, POSITION])))


def _with(scenario: Scenario, name: str, omega: float) -> Scenario:
    if name == "pid":
        return dataclasses.replace(scenario, pid=PidParams(**pid_gains(omega, scenario.pid.gamma),
                                                           gamma=scenario.pid.gamma))  # fmt: skip
    return dataclasses.replace(scenario, smc=SmcParams(**smc_gains(omega, scenario.smc.gamma),
                                                       gamma=scenario.smc.gamma))  # fmt: skip


def tune(scenario: Scenario | None = None, names: Sequence[str] = ("pid", "smc"),
         log: Callable[[str], None] | None = None, engine: Engine = simulate) -> dict[str, Any]:
    """Rerun the procedure: ``{"target_peak": p, name: {"omega": w, "peak": p_w, "evaluations": n}}``,
    each mission run by ``engine``."""
    from scipy.optimize import brentq

    sc = scenario or Scenario()
    target = peak_tau(sc, "osm_adp", engine)
    out: dict[str, Any] = {"target_peak": target}
    for name in names:
        calls = [0]

        def f(omega: float, name: str = name, calls: list[int] = calls) -> float:
            calls[0] += 1
            return peak_tau(_with(sc, name, omega), name, engine) - target

        omega = float(brentq(f, *BRACKET, xtol=1e-4, rtol=1e-6))
        out[name] = {"omega": omega, "peak": f(omega) + target, "evaluations": calls[0]}
        if log:
            log(f"{name}: omega = {omega:.5g} 1/s (peak |tau| {out[name]['peak']:.4g}, target {target:.4g}, "
                f"{calls[0]} missions)")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m auv_sync_ros.analysis.tune", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--engine", choices=("python", "compiled"), default="python",
                        help="mission core: python (core.simulate) or compiled (core.fast: the same "
                        "missions ~20x faster once compiled, ~1 min the first time)")
    args = parser.parse_args(argv)
    engine: Engine = simulate
    if args.engine == "compiled":
        from auv_sync_ros.core.fast import simulate_fast

        engine = simulate_fast
    res = tune(log=print, engine=engine)
    for name, stored in (("pid", PID_BANDWIDTH), ("smc", SMC_BANDWIDTH)):
        found = res[name]["omega"]
        same = f"{found:.3g}" == f"{stored:.3g}"
        print(f"{name}: default bandwidth {stored:g} 1/s; rerun gives {found:.3g} -> "
              + ("same" if same else "DIFFERENT: update auv_sync_ros/core/baselines.py and docs/tuning.md"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
