"""Performance metrics of a run: the ``metrics.json`` schema.

Per-DOF values are lists in DOF order (x, y, z, theta, psi). Thresholds: settling 0.05 and
"fine" settling 0.005 on |E1_i| (m or rad); steady state = mean |E1_i| over the last 20 s.
Docking (a scenario with a docking pose, ``standoff.dock_time`` > 0): ``docked``, ``docking_time``
(s, the end of the first dwell within the tolerances, ``core/standoff.DockingCheck``) and the final
distance and heading error to the docking pose; null without a docking pose. A recorded run
carries that criterion (:func:`docking_criterion`, the bag's ``custom_data``) so its analysis
computes the same docking metrics (:func:`docking_scenario`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.core.sim import Trajectory
from auv_sync_ros.core.standoff import DockingCheck, DockingParams, StandoffParams
from auv_sync_ros.errors import ConfigError

SETTLING_THRESHOLD = 0.05
SETTLING_THRESHOLD_FINE = 0.005
STEADY_STATE_WINDOW_S = 20.0


def settling_times(t: np.ndarray, err: np.ndarray, threshold: float) -> list[float | None]:
    """Per column: the time after which ``|err|`` stays below ``threshold``; None if it never does."""
    out: list[float | None] = []
    for i in range(err.shape[1]):
        above = np.flatnonzero(np.abs(err[:, i]) >= threshold)
        if above.size == 0:
            out.append(float(t[0]))
        elif above[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[above[-1] + 1]))
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def docking_criterion(sc: Scenario) -> str | None:
    """The docking criterion of ``sc`` as one line of JSON (what a bag records), None without a
    docking pose: ``dock_offset``, ``dock_time`` and the ``docking.*`` tolerances and dwell."""
    sd = sc.standoff
    if sd.dock_time <= 0.0 or not any(sd.dock_offset):
        return None
    d = sc.docking
    return json.dumps({"dock_offset": list(sd.dock_offset), "dock_time": sd.dock_time,
                       "position_tolerance": d.position_tolerance, "heading_tolerance": d.heading_tolerance,
                       "dwell": d.dwell})  # fmt: skip


def docking_scenario(criterion: str) -> Scenario:
    """A Scenario carrying the docking criterion ``criterion`` (:func:`docking_criterion`'s JSON),
    for :func:`compute_metrics` of a recorded run. ConfigError (one line) if it does not parse."""
    try:
        c = json.loads(criterion)
        if not isinstance(c, Mapping):
            raise TypeError("not a JSON object")
        sd = StandoffParams(dock_offset=tuple(float(v) for v in c["dock_offset"]),  # type: ignore[arg-type]
                            dock_time=float(c["dock_time"]))  # fmt: skip
        dk = DockingParams(position_tolerance=float(c["position_tolerance"]),
                           heading_tolerance=float(c["heading_tolerance"]),
                           dwell=float(c["dwell"]))  # fmt: skip
    except ConfigError as exc:
        raise ConfigError("docking", f"the recorded criterion is invalid: {exc}") from None
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError("docking", f"the recorded criterion {criterion[:80]!r} does not parse "
                                     f"({exc!r})") from None
    return Scenario(standoff=sd, docking=dk)


def docking_metrics(traj: Trajectory, scenario: Scenario | None) -> dict[str, Any]:
    """``docked``, ``docking_time``, ``dock_distance``, ``dock_heading_error`` of ``traj`` (true states)."""
    sd = None if scenario is None else scenario.standoff
    if sd is None or sd.dock_time <= 0.0 or not any(sd.dock_offset):
        return {"docked": None, "docking_time": None, "dock_distance": None, "dock_heading_error": None}
    check = DockingCheck(sd.dock_offset, scenario.docking)  # type: ignore[union-attr]
    xm = np.hstack([traj.eta_m, traj.nu_m]).tolist()
    xs = np.hstack([traj.eta_s, traj.nu_s]).tolist()
    for t, a, b in zip(traj.t.tolist(), xm, xs, strict=True):
        if check.step(t, a, b):
            break
    check.step(float(traj.t[-1]), xm[-1], xs[-1])  # the final errors
    return {"docked": check.docked, "docking_time": check.docking_time,
            "dock_distance": _finite(check.distance),
            "dock_heading_error": _finite(check.heading)}  # fmt: skip


def compute_metrics(
    traj: Trajectory, wall_time_s: float | None = None, scenario: Scenario | None = None
) -> dict[str, Any]:
    """Metrics of ``traj`` (see module docstring); JSON-serialisable, no NaN (None instead).
    ``scenario`` gives the docking criterion (without it the docking metrics are null)."""
    t = traj.t
    window = t >= t[-1] - STEADY_STATE_WINDOW_S - 1e-9
    ratio = np.abs(traj.s) / traj.rho
    return {
        "controller": traj.controller,
        "duration_s": float(t[-1] - t[0]),
        "dt_s": float(traj.dt),
        "samples": len(traj),
        "settling_time_s": settling_times(t, traj.e1, SETTLING_THRESHOLD),
        "settling_time_fine_s": settling_times(t, traj.e1, SETTLING_THRESHOLD_FINE),
        "steady_state_abs_error": [float(v) for v in np.mean(np.abs(traj.e1[window]), axis=0)],
        "max_abs_tau": [float(v) for v in np.max(np.abs(traj.tau), axis=0)],
        "max_abs_wrench_s": [float(v) for v in np.max(np.abs(traj.wrench_s), axis=0)],
        "total_variation_tau": [float(v) for v in np.sum(np.abs(np.diff(traj.tau, axis=0)), axis=0)],
        "max_sliding_ratio": float(np.max(ratio)),
        "envelope_violations": int(np.count_nonzero(np.any(ratio >= 1.0, axis=1))),
        "cost_initial": _finite(float(traj.cost[0])),
        "cost_final": _finite(float(traj.cost[-1])),
        "wall_time_s": None if wall_time_s is None else float(wall_time_s),
        **docking_metrics(traj, scenario),
        **thrust_metrics(traj),
    }


def thrust_metrics(traj: Trajectory) -> dict[str, Any]:
    """With a thruster layout: the thrust used (``sum |f| dt`` over thrusters and samples, N s), the
    peak |thrust| (N), the share of thruster-samples at a limit and, per DOF, the RMS of the produced
    minus the commanded wrench (N, N m). Empty without a layout (the keys are then absent).

    A trajectory read from a bag has the thrust *commands* only (``auv_s/thrusters/cmd``; the
    thrusters' output after their lag stays in the plant): then ``thrust_cmd_used_Ns`` and
    ``peak_thrust_cmd_N``, the same sums over the commands, under their own names."""
    if traj.thrust is None and traj.thrust_cmd is not None:
        c = traj.thrust_cmd[:-1]
        return {"thrust_cmd_used_Ns": float(np.sum(np.abs(c)) * traj.dt),
                "peak_thrust_cmd_N": float(np.max(np.abs(c), initial=0.0))}  # fmt: skip
    if traj.thrust is None or traj.wrench_produced is None:
        return {}
    f = traj.thrust[:-1]  # the last row is the command at t_N, never applied
    out: dict[str, Any] = {
        "thrust_used_Ns": float(np.sum(np.abs(f)) * traj.dt),
        "peak_thrust_N": float(np.max(np.abs(f), initial=0.0)),
    }
    if traj.thrust_limits is not None:
        lo, hi = traj.thrust_limits
        tol = 1e-9 * np.maximum(np.abs(lo), np.abs(hi))
        c = traj.thrust_cmd[:-1] if traj.thrust_cmd is not None else f
        at = (c <= lo + tol) | (c >= hi - tol)
        out["saturation_share"] = float(np.mean(at)) if at.size else 0.0
    d = traj.wrench_produced[:-1] - traj.wrench_s[:-1]
    out["wrench_shortfall_rms"] = [float(v) for v in np.sqrt(np.mean(d * d, axis=0))]
    return out
