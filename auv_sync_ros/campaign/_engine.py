"""The one place a campaign runs a mission: scenario + controller -> one flat row of the table.

The engine is the compiled mission core, ``core.fast.simulate_fast``: the core's own kernels
compiled by numba, equal to ``simulate()`` (docs/fast-core.md), about 20x faster per mission. Everything
else in :mod:`auv_sync_ros.campaign` is engine-agnostic.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from auv_sync_ros.core import DOF_NAMES, compute_metrics
from auv_sync_ros.core.fast import check_supported, simulate_fast, warm_up
from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.core.sim import Trajectory, simulate
from auv_sync_ros.errors import ModelError, UnsupportedError

Engine = Callable[[Scenario, str], Trajectory]

ENGINE: Engine = simulate_fast
"""``(scenario, controller) -> Trajectory``: the mission engine (same signature as ``core.sim.simulate``)."""


def engine_for(scenario: Scenario) -> Engine:
    """The engine of one mission: :data:`ENGINE`, or ``simulate()`` for what the compiled core does not
    model (a thruster layout: allocation and thruster dynamics run in Python, ~20x slower per mission;
    the navigation chain, :func:`engine_note`)."""
    if scenario.thrusters.on or engine_note(scenario) is not None:
        return simulate
    return ENGINE


def engine_note(scenario: Scenario) -> str | None:
    """Why ``scenario``'s missions run on the Python engine, in one line (the campaign command prints
    it), or None when the compiled core runs them (or they run on Python for a thruster layout)."""
    try:
        check_supported(scenario)
    except UnsupportedError as exc:
        return (f"{exc.feature} of this scenario is not compiled (core/fast.py): its missions run "
                "on the Python engine (core.sim.simulate), about 20x slower")
    return None


def prepare(controllers: Sequence[str]) -> float:
    """Compile the engine's missions of ``controllers`` (or load them from the disk cache); wall s.

    Called once in the campaign's process before its workers start (and on every Dask worker), so
    the workers load compiled code from the cache instead of each compiling it.
    """
    return warm_up(controllers)

DROPPED = ("controller", "wall_time_s")
"""metrics.json keys not in the table: the controller is its own column, and wall time would make
two runs of the same campaign differ (the table is a pure function of the spec)."""

STATUS_OK, STATUS_LOST = "ok", "lost"


def flatten(metrics: dict[str, Any]) -> dict[str, Any]:
    """metrics.json -> flat columns: per-DOF lists become ``<metric>.<dof>`` (dof in x y z theta psi)."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if k in DROPPED:
            continue
        if isinstance(v, list) and len(v) == len(DOF_NAMES):
            out.update({f"{k}.{d}": x for d, x in zip(DOF_NAMES, v, strict=True)})
        else:
            out[k] = v
    return out


def run_mission(scenario: Scenario, controller: str) -> dict[str, Any]:
    """Simulate one mission and return its row: flattened metrics, flags and status.

    Flags: ``envelope_kept`` (no sample with |s_i| >= rho_i), ``settled`` (every DOF settled,
    ``settling_time_s`` not null), ``saturated`` (some |wrench_i| reached ``wrench_limit_i``). A
    mission that leaves the model's domain (:class:`~auv_sync_ros.errors.ModelError`) is a result:
    ``status = "lost"`` with its ``message``, every metric and flag null.
    """
    try:
        traj = engine_for(scenario)(scenario, controller)
    except ModelError as exc:
        return {"status": STATUS_LOST, "message": str(exc)}
    m = compute_metrics(traj, scenario=scenario)
    row = flatten(m)
    row["envelope_kept"] = m["envelope_violations"] == 0
    row["settled"] = all(v is not None for v in m["settling_time_s"])
    # The command is clipped to exactly the limit, so reaching it is equality (a relative 1e-12 for rounding).
    row["saturated"] = any(
        w >= lim * (1.0 - 1e-12) for w, lim in zip(m["max_abs_wrench_s"], scenario.wrench_limit, strict=True)
    )
    row["status"] = STATUS_OK
    row["message"] = None
    return row


def metric_columns(scenario: Scenario | None = None) -> dict[str, type]:
    """The metric columns of a row and their Python type (float or int), from a two-sample mission
    (of ``scenario`` if given: a thruster layout adds the thrust metrics).

    Derived from a real row, so the table follows ``compute_metrics`` without a second key list.
    """
    base = Scenario() if scenario is None else scenario
    sc = replace(base, duration=2 * base.dt)
    row = run_mission(sc, "osm_adp")
    skip = ("envelope_kept", "settled", "saturated", "status", "message")
    return {
        k: (int if isinstance(v, int) and not isinstance(v, bool) else float)
        for k, v in row.items()
        if k not in skip
    }
