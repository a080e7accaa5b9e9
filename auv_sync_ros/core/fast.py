"""The compiled mission: :func:`simulate_fast` = :func:`~auv_sync_ros.core.sim.simulate`, ~30x faster.

Not a second implementation. The equations are the kernels of ``core/vehicle.py``,
``core/controllers.py``, ``core/baselines.py`` and ``core/conditions.py`` (module-level functions
of floats, tuples and parameter objects); this module compiles *those code objects* with numba
(:func:`compile_kernels`: each function rebuilt from its own ``__code__`` over a copy of its
module's globals in which every other kernel is the compiled one, so kernels call kernels), and
adds only the orchestration: the mission loop in the order of ``simulate()`` (measure ->
[channel] -> controller -> plants), writing the rows ``simulate()`` writes. Parameter objects go
in as NamedTuples with the attribute names the kernels read (:class:`VehicleConsts`, :class:`Consts`).

AUV-M's motion does not depend on AUV-S (fixed input), so it is integrated first, then
:class:`~auv_sync_ros.core.link.MasterChannel`'s step kernel runs compiled over it (link/measured
scenarios only), then AUV-S with its controller. A lost vehicle stops the compiled loop at the failing
sample; that one plant step is then re-run by :func:`~auv_sync_ros.core.vehicle.plant_step`, so
the :class:`~auv_sync_ros.errors.ModelError` is the one ``simulate()`` raises.

numba is needed here only (the nodes and ``simulate()`` never import this module). Compiled code
is cached on disk (``docs/fast-core.md``): under ``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/auv_sync_ros/numba`` (``~/.cache/...``), in a directory named by a hash of the
kernels' sources, so an edited equation is never served from a stale cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import types
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.core import baselines, conditions, controllers, link, performance, robust, standoff, vehicle
from auv_sync_ros.core.baselines import Pid, Smc, envelope, pid_law, smc_law
from auv_sync_ros.core.conditions import SeaTables, add_wrench, lag_step, measured
from auv_sync_ros.core.controllers import (
    CONTROLLERS,
    Adp,
    Controller,
    OsmAdp,
    OsmAdpSampled,
    adp_law,
    body_wrench,
    errors_measured,
    errors_model,
    osm_adp_law,
    sampled_law,
    weight_step,
)
from auv_sync_ros.core.jit import VehicleConsts
from auv_sync_ros.core.jit import cache_lock as _cache_lock
from auv_sync_ros.core.jit import compile_kernels as _compile_kernels
from auv_sync_ros.core.link import MasterChannel, channel_step, loss_draws, needs_channel
from auv_sync_ros.core.navigation.estimator import kernels as estimator_kernels
from auv_sync_ros.core.robust import OsmAdpRobust, project_weights, robust_law
from auv_sync_ros.core.scenario import Scenario, make_controller
from auv_sync_ros.core.sim import Trajectory, mission_setup, trajectory_of
from auv_sync_ros.core.standoff import master_yaw_accel, standoff_errors
from auv_sync_ros.core.vehicle import VehicleParams, in_domain, integrate, plant_step
from auv_sync_ros.errors import ConfigError, UnsupportedError

Array = NDArray[np.float64]

KERNELS: dict[types.ModuleType, tuple[str, ...]] = {
    vehicle: ("body_rhs", "rk4_step", "_relative", "integrate", "in_domain", "earth_terms", "input_gain",
              "body_input_for", "body_to_earth", "earth_to_body"),
    conditions: ("lag_step", "add_wrench", "measured"),
    performance: ("map_surface",),
    controllers: ("errors_model", "errors_measured", "body_wrench", "weight_step", "osm_adp_law",
                  "osm_adp_dof", "sampled_law", "sampled_dof", "adp_law", "adp_dof"),
    baselines: ("envelope", "envelope_dof", "pid_law", "pid_dof", "smc_law", "smc_dof"),
    robust: ("robust_law", "robust_dof", "project_weights"),
    link: ("channel_step", "_deliver", "_extrapolate"),
    standoff: ("master_yaw_accel", "standoff_errors"),
}  # fmt: skip
"""The kernels compiled, by module: the one source of each equation the compiled mission runs."""


def _source_hash() -> str:
    """Hash of the kernels' and this module's sources and numba's version (the cache directory's name)."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for path in (*(str(m.__file__) for m in KERNELS), __file__):
        h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> Path:
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "auv_sync_ros", "numba"
    )
    return Path(base) / _source_hash()


def compile_kernels(kernels: dict[types.ModuleType, tuple[str, ...]], cache: bool = True) -> dict[str, Any]:
    """numba dispatchers of the named module functions (:func:`auv_sync_ros.core.jit.compile_kernels`,
    with this module's inlined kernels)."""
    return _compile_kernels(kernels, cache, _INLINE)


class Consts(NamedTuple):
    """One controller's constants (its class's fields, under the kernels' names)."""

    pm: Any
    """AUV-M's model (a :class:`VehicleConsts`, read where the kernels read a VehicleParams)."""
    ps: Any
    """AUV-S's model (idem)."""
    um: tuple[float, ...]
    lim: tuple[float, ...]
    dof: tuple[tuple[float, ...], ...]
    env: tuple[tuple[float, ...], ...]
    k1: float
    limit: float
    dt: float
    mapping: bool
    exact: bool
    standoff: bool = False
    """The standoff is engaged: the columns 5..16 of the controller's given row are its reference."""


_OFF = SeaTables(False, np.zeros((0, 3)), False, np.zeros((0, 5)), False, np.zeros((0, 10)),
                 (0.0,) * 10, (0.0,) * 10, False, (0.0,) * 5, (0.0,) * 5)  # fmt: skip


# --- the orchestration (compiled by _build; plain Python functions until then) -------------------


def _row(a: Any, k: int) -> tuple[float, ...]:
    return (a[k, 0], a[k, 1], a[k, 2], a[k, 3], a[k, 4], a[k, 5], a[k, 6], a[k, 7], a[k, 8], a[k, 9])


def _sea_step(k: int, x: Any, u: Any, p: Any, dt: float, sub: int, sea: SeaTables, tau_a: Any) -> Any:
    """:meth:`~auv_sync_ros.core.conditions.Sea.step` (or the calm plant_step): ``(x+, u applied,
    current, tau_a+)``."""
    if sea.lagged:
        u, tau_a = lag_step(u, tau_a, sea.lag_e, sea.lag_f)
    if sea.waves_on:
        w = sea.waves
        u = add_wrench(u, (w[k, 0], w[k, 1], w[k, 2], w[k, 3], w[k, 4]))
    cur = (0.0, 0.0, 0.0)
    if sea.current_on:
        cur = (sea.current[k, 0], sea.current[k, 1], sea.current[k, 2])
    x1 = integrate(k * dt, x, u, p, dt, sub, sea.current_on, cur[0], cur[1], cur[2])
    return x1, u, cur, tau_a


def _measure(k: int, x: Any, sea: SeaTables) -> Any:
    if sea.noisy:
        return measured(x, sea.bias, sea.std, _row(sea.normals, k))
    return x


def _master_run(
    n: int, dt: float, sub: int, x: Any, um: Any, p: Any, sea: SeaTables, xm: Any, ym: Any
) -> Any:
    """AUV-M over the mission into the rows of ``xm`` (true) and ``ym`` (measured); returns the
    sample whose step lost it (-1: none) with that step's state, input and current."""
    tau_a = (0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n + 1):
        y = _measure(k, x, sea)
        for i in range(10):
            xm[k, i] = x[i]
            ym[k, i] = y[i]
        if k == n:
            break
        x1, u, cur, tau_a = _sea_step(k, x, um, p, dt, sub, sea, tau_a)
        if not in_domain(x1):
            return k, x, u, cur
        x = x1
    return -1, x, um, (0.0, 0.0, 0.0)


def _errors(xm: Any, xs: Any, accel: Any, measured_: bool, c: Consts) -> Any:
    """``controllers._errors``; ``accel`` is the row given besides the states: AUV-M's acceleration
    estimate (5) and the standoff reference (12, ``core/standoff.py``)."""
    if measured_:
        e = errors_measured(xm, xs, c.ps, accel)
    else:
        e = errors_model(xm, xs, c.pm, c.ps, c.um)
    if c.standoff:
        psi_dd = accel[4] if measured_ else master_yaw_accel(xm, c.pm, c.um)
        ref = (accel[5], accel[6], accel[7], accel[8], accel[9], accel[10], accel[11], accel[12], accel[13],
               accel[14], accel[15], accel[16])  # fmt: skip
        return standoff_errors(e, xm, psi_dd, ref)
    return e


def _adapt(w: Any, hjb: float, omega: Any, c: Consts) -> Any:
    """:func:`~auv_sync_ros.core.controllers._finish`'s weight update (``adapt`` is True offline)."""
    if c.k1 != 0.0:
        out: Any = np.empty(len(w))
        if not weight_step(w, c.k1, hjb, omega, c.dt, c.limit, out):
            return out
    return w


def _osm_adp(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, s, r, S, om, cost, critic, hjb, guard = osm_adp_law(t, e1, e2, da, w, c.dof, c.mapping, c.exact)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, critic, hjb, guard, _adapt(w, hjb, om, c), mem


def _sampled(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, s, r, S, om, cost, critic, hjb, guard = sampled_law(t, c.dt, e1, e2, da, w, c.dof, c.exact)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, critic, hjb, guard, _adapt(w, hjb, om, c), mem


def _adp(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, s, r, S, om, cost, critic, hjb, guard = adp_law(t, e1, e2, da, w, c.dof)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, critic, hjb, guard, _adapt(w, hjb, om, c), mem


def _pid(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, mem1, cost = pid_law(c.dt, e1, e2, da, mem, c.dof, True)
    s, r, S, reached = envelope(t, e1, e2, c.env)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, 0.0, 0.0, reached, w, mem1


def _smc(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, cost = smc_law(e1, e2, da, c.dof)
    s, r, S, reached = envelope(t, e1, e2, c.env)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, 0.0, 0.0, reached, w, mem


def _robust(t: float, xm: Any, xs: Any, accel: Any, measured_: bool, w: Any, mem: Any, c: Consts) -> Any:
    e1, e2, da, f_m = _errors(xm, xs, accel, measured_, c)
    tau, s, r, S, om, cost, critic, hjb, guard, mem1 = robust_law(t, c.dt, xm, e1, e2, da, w, mem, c.dof)
    wrench, _ = body_wrench(c.ps, c.lim, xs, tau, f_m)
    return wrench, tau, e1, e2, s, r, S, cost, critic, hjb, guard, project_weights(_adapt(w, hjb, om, c),
                                                                                   c.env[0][0]), mem1


def _channel_run(
    n: int, ym: Any, draws: Any, ints: Any, floats: Any, ring_k: Any, ring_x: Any, par: Any, measured_: bool,
    seen: Any,
) -> None:  # fmt: skip
    """:meth:`~auv_sync_ros.core.link.MasterChannel.step` at samples 0..n into the rows of ``seen``
    (the state given, its age, the acceleration estimate if ``measured_``, as ``simulate()`` records)."""
    for k in range(n + 1):
        out, _, age, acc = channel_step(k, _row(ym, k), ints, floats, ring_k, ring_x, draws[ints[6]], par)
        for i in range(10):
            seen[k, i] = out[i]
        seen[k, 10] = age
        if measured_:
            for i in range(5):
                seen[k, 11 + i] = acc[i]


def _put(a: Any, k: int, v: Any) -> None:
    for i in range(len(v)):
        a[k, i] = v[i]


def _slave_run(
    n: int, dt: float, sub: int, c: Consts, x: Any, w: Any, mem: Any, p: Any, sea: SeaTables,
    xm: Any, ym: Any, channel: bool, measured_: bool, seen: Any, accel: Any, noisy: bool, out: Any,
) -> Any:  # fmt: skip
    """The closed loop of ``simulate()`` for samples 0..n, AUV-M's rows given: the rows of
    ``simulate()`` into the arrays ``out`` (:data:`_COLUMNS`); returns as :func:`_master_run`.
    ``_step`` is one controller's step (a global: :func:`compiled` builds one loop per controller;
    as a function argument it could not be cached)."""
    tau_a = (0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n + 1):
        t = k * dt
        ys = _measure(k, x, sea)
        xc = _row(seen, k) if channel else _row(ym, k)
        ak = (accel[k, 0], accel[k, 1], accel[k, 2], accel[k, 3], accel[k, 4], accel[k, 5], accel[k, 6],
              accel[k, 7], accel[k, 8], accel[k, 9], accel[k, 10], accel[k, 11], accel[k, 12], accel[k, 13],
              accel[k, 14], accel[k, 15], accel[k, 16])  # fmt: skip
        wrench, tau, e1, e2, s, r, S, cost, critic, hjb, guard, w1, mem1 = _step(
            t, xc, ys, ak, measured_, w, mem, c
        )
        _put(out[0], k, x)
        _put(out[1], k, e1)
        _put(out[2], k, e2)
        _put(out[3], k, tau)
        _put(out[4], k, wrench)
        _put(out[5], k, s)
        _put(out[6], k, r)
        _put(out[7], k, S)
        _put(out[8], k, w)
        _put(out[9], k, (cost, critic, hjb, 1.0 if guard else 0.0))
        if noisy:
            _put(out[10], k, ys)
        if k == n:
            break
        x1, u, cur, tau_a = _sea_step(k, x, wrench, p, dt, sub, sea, tau_a)
        if not in_domain(x1):
            return k, x, u, cur
        x, w, mem = x1, w1, mem1
    return -1, x, wrench, (0.0, 0.0, 0.0)


_COLUMNS = ("xs", "e1", "e2", "tau", "wrench_s", "s", "rho", "S", "weights", "scalars", "ys")
"""The arrays :func:`_slave_run` fills, one row per sample, under the names of
:func:`~auv_sync_ros.core.sim.trajectory_of`."""

_LOOP = ("_row", "_sea_step", "_measure", "_master_run", "_errors", "_adapt", "_osm_adp", "_sampled", "_adp",
         "_pid", "_smc", "_put", "_robust", "_channel_run")  # fmt: skip
_STEPS = ("_osm_adp", "_sampled", "_adp", "_pid", "_smc", "_robust")
_INLINE = ("rk4_step", "map_surface")
"""Kernels inlined into their callers: ``rk4_step`` takes a kernel as argument (a function value
cannot be cached by numba, a call after inlining can); ``map_surface``, the mapping of every DOF of
every law, costs ~8 % of a mission as a call."""


def _step(*args: Any) -> Any:  # pragma: no cover - replaced by a compiled step in each loop
    raise NotImplementedError


class _Compiled(NamedTuple):
    kernels: dict[str, Any]
    loop: dict[str, Any]
    missions: dict[str, Any]
    """Per controller step name (``_osm_adp``, ...): its compiled mission loop."""


_compiled: _Compiled | None = None


def compiled() -> _Compiled:
    """The dispatchers (kernels and loop), built at the first call (numba's cache makes a later
    process's first call cheap)."""
    global _compiled
    if _compiled is None:
        import numba

        numba.config.CACHE_DIR = str(_cache_dir())  # type: ignore[attr-defined]
        kernels = compile_kernels(KERNELS)
        g = dict(globals())
        g.update(kernels)
        loop = {n: _jit(globals()[n], g, n) for n in _LOOP}
        g.update(loop)
        missions = {}
        for step in _STEPS:
            gs = dict(g, _step=loop[step])
            missions[step] = _jit(_slave_run, gs, f"_slave_run{step}")
        _compiled = _Compiled(kernels, loop, missions)
    return _compiled


def _jit(f: Any, g: dict[str, Any], qualname: str, inline: bool = False) -> Any:
    """``numba.njit`` of a function built from ``f``'s code object over the globals ``g``."""
    import numba

    clone = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
    clone.__qualname__ = qualname  # the cache's file name: one per loop variant
    clone.__module__ = f.__module__
    return numba.njit(cache=True, inline="always" if inline else "never")(clone)


def _floats(v: Iterable[Any]) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def _table(rows: tuple[tuple[float, ...], ...]) -> tuple[tuple[float, ...], ...]:
    return tuple(_floats(r) for r in rows)


_NO_ENV = ((0.0,) * 4,) * 5


def controller_consts(ctrl: Controller) -> tuple[str, Consts]:
    """The loop step of ``ctrl`` (a name of the compiled loop) and its :class:`Consts`."""
    pl = ctrl.plants  # type: ignore[attr-defined]
    base: dict[str, Any] = dict(
        pm=VehicleConsts.of(pl.master), ps=VehicleConsts.of(pl.slave), um=_floats(pl.master_input),
        lim=_floats(pl.wrench_limit), dt=float(ctrl.dt), dof=_table(ctrl._dof),  # type: ignore[attr-defined]
        env=_NO_ENV, mapping=True, exact=False, k1=0.0, limit=1.0,
    )  # fmt: skip
    if isinstance(ctrl, OsmAdp):
        p = ctrl.params
        base.update(k1=float(p.k1) if ctrl.learn else 0.0, limit=float(p.weight_limit), mapping=ctrl.mapping,
                    exact=p.sdot == "exact" and ctrl.mapping)  # fmt: skip
        return "_osm_adp", Consts(**base)
    if isinstance(ctrl, OsmAdpSampled):
        p = ctrl.params
        base.update(k1=float(p.k1), limit=float(p.weight_limit), exact=p.sdot == "exact")
        return "_sampled", Consts(**base)
    if isinstance(ctrl, Adp):
        base.update(k1=float(ctrl.params.k1), limit=float(ctrl.params.weight_limit))
        return "_adp", Consts(**base)
    if isinstance(ctrl, OsmAdpRobust):
        # env carries the weight floor of the projection (the robust step has no envelope table).
        base.update(k1=float(ctrl.params.k1), limit=float(ctrl.params.weight_limit),
                    env=((float(ctrl.robust.weight_floor),) * 4,) * 5)
        return "_robust", Consts(**base)
    if isinstance(ctrl, Pid | Smc):
        base.update(env=_table(ctrl._env))
        return ("_pid" if isinstance(ctrl, Pid) else "_smc"), Consts(**base)
    raise UnsupportedError("controller", f"the compiled core does not support the controller {ctrl.name!r} "
                           f"(no compiled step for {type(ctrl).__name__})")


SUPPORTED: dict[str, tuple[str, ...]] = {
    "master": ("name", "mass", "inertia", "linear_damping", "quadratic_damping", "weight", "buoyancy", "bg",
               "inv_inertia"),
    "slave": ("name", "mass", "inertia", "linear_damping", "quadratic_damping", "weight", "buoyancy", "bg",
              "inv_inertia"),
    "master_input": (), "dt": (), "wrench_limit": (),
    "osm_adp": ("K", "Q1", "R1", "gamma", "rho0", "rho_inf", "mu", "k1", "W0", "sdot", "weight_limit",
                "gain_bound"),
    "adp": ("Q", "R", "gamma", "k1", "W0", "weight_limit"),
    "pid": ("kp", "ki", "kd", "integral_limit", "gamma"),
    "smc": ("K", "k", "boundary_layer", "gamma"),
    "master_knowledge": (), "link": ("enabled", "rate", "latency", "loss", "seed", "stream", "between"),
    "master_estimator": ("tau",), "eta0_master": (), "nu0_master": (), "eta0_slave": (), "nu0_slave": (),
    "duration": (), "plant_substeps": (), "seed": (),
    "current": ("speed", "direction", "vertical", "variation", "time_constant", "max_speed"),
    "waves": ("master", "slave"), "noise": ("master", "slave"), "thruster_lag": ("time_constant",),
    "mismatch": ("master", "slave"),
    "robust": ("observer_bandwidth", "position_bandwidth", "gain_bound", "compensation_limit", "pitch_limit",
               "pitch_rate_limit", "weight_floor", "widen_threshold", "recovery_time"),
    "offset": (),
    "standoff": ("dock_offset", "dock_time", "bandwidth", "max_rate", "dock_max_rate", "max_accel",
                 "min_distance"),
    "docking": ("position_tolerance", "heading_tolerance", "dwell"),
    # Not compiled, refused by name in check_supported when on (navigation.mode, thrusters.layout):
    "sensors": ("master", "slave"), "navigation": ("mode", "master", "slave"),
    "thrusters": ("layout", "allocation", "weight", "failures", "spec"),
}  # fmt: skip
"""The scenario keys the compiled mission implements (a group's sub-keys; () for a plain value). A
key added to :class:`~auv_sync_ros.core.scenario.Scenario` later is refused by :func:`check_supported`
whenever it is set away from its default, until it is compiled here and listed."""


_defaults: dict[type, Scenario] = {}


def _refusal(key: str, value: Any) -> str:
    text = repr(value)
    how = f"set to {text}" if len(text) <= 60 else "set away from its default"
    return f"the compiled core does not support the scenario key {key} ({how})"


def check_supported(scenario: Scenario, controller: str | None = None) -> None:
    """Raise :class:`~auv_sync_ros.errors.UnsupportedError` naming the first feature the compiled
    mission does not implement that ``scenario`` uses: the navigation chain, a thruster layout, or
    any scenario key not in :data:`SUPPORTED` set away from its default (or ``controller``, if given
    and it has no compiled step).

    Raises
    ------
    UnsupportedError
        ``feature`` is the dotted key (e.g. ``navigation.mode``) or ``controller``.
    """
    if scenario.navigation.on:
        raise UnsupportedError(
            "navigation.mode",
            "the compiled core does not run navigation.mode: estimator (sensors and estimators, "
            "core/navigation/); use the Python engine (core.sim.simulate)",
        )
    if scenario.thrusters.on:
        raise UnsupportedError("thrusters.layout", f"the compiled core does not run thrusters.layout: "
                               f"{scenario.thrusters.layout} (allocation and thruster dynamics); use the "
                               "Python engine (core.sim.simulate)")  # fmt: skip
    default = _defaults.get(type(scenario))
    if default is None:
        default = _defaults[type(scenario)] = type(scenario)()
    for f in dataclasses.fields(scenario):
        value, ref = getattr(scenario, f.name), getattr(default, f.name)
        known = SUPPORTED.get(f.name)
        if known is None:
            if value != ref:
                raise UnsupportedError(f.name, _refusal(f.name, value))
            continue
        if known and dataclasses.is_dataclass(value):
            for g in dataclasses.fields(value):
                if g.name not in known and getattr(value, g.name) != getattr(ref, g.name):
                    key = f"{f.name}.{g.name}"
                    raise UnsupportedError(key, _refusal(key, getattr(value, g.name)))
    if controller is not None:
        controller_consts(make_controller(controller, scenario.controller_model()))


def simulate_fast(scenario: Scenario, controller: str = "osm_adp") -> Trajectory:
    """:func:`~auv_sync_ros.core.sim.simulate` of ``scenario`` with ``controller``, compiled.

    The same Trajectory (every field, to rounding: the same kernels run, compiled) and the same
    :class:`~auv_sync_ros.errors.ModelError` for a lost vehicle.

    Raises
    ------
    ModelError
        If a vehicle pitches to the model's theta limit (the run cannot continue).
    ConfigError
        For a scenario with a thruster layout (not compiled: ``thrusters.layout`` must be none).
    UnsupportedError
        If the mission uses a scenario key or a controller the compiled core does not implement
        (:func:`check_supported`); ``simulate()`` runs it.
    """
    if scenario.thrusters.on:
        raise ConfigError("thrusters.layout", f"{scenario.thrusters.layout!r}: thruster allocation and "
                          "dynamics are not compiled; run it with simulate(), the Python engine")  # fmt: skip
    check_supported(scenario)
    ctrl, sea_m, sea_s, noisy = mission_setup(scenario, controller)
    x0s = scenario.x0_slave
    n, dt, sub = scenario.steps, scenario.dt, scenario.plant_substeps
    ts = _OFF if sea_s is None else sea_s.tables(n)
    pm, ps = scenario.master, scenario.slave
    controller_consts(ctrl)  # before any compile: UnsupportedError for a new controller
    m = _master_side(scenario, sea_m)
    km, x, u, cur, tm, xm, ym, seen = m.km, m.x, m.u, m.cur, m.tables, m.xm, m.ym, m.seen
    end = n if km < 0 else km
    channel = m.channel
    accel = seen[:, 11:]
    refs = _standoff_rows(scenario, end, seen, ym, sea_s, noisy)
    given = np.zeros((end + 1, 17))
    given[:, :5] = accel[: end + 1]
    name, consts = controller_consts(ctrl)
    if refs is not None:
        given[:, 5:] = refs
        consts = consts._replace(standoff=True)
    state = ctrl.initial_state()
    nw = len(state.weights)
    widths = dict(zip(_COLUMNS, (10, 5, 5, 5, 5, 5, 5, 5, nw, 4, 10), strict=True))
    out = tuple(np.empty((end + 1 if c != "ys" or noisy else 0, w)) for c, w in widths.items())
    ks, xs, us, curs = compiled().missions[name](
        end, dt, sub, consts, _floats(x0s), np.array(state.weights, dtype=float),
        _floats(state.memory or (0.0,) * 5), VehicleConsts.of(ps), ts, xm, ym, channel is not None,
        channel is not None and channel.measured, seen, given, noisy, out,
    )  # fmt: skip
    if ks >= 0:
        _lost(ks, xs, us, curs, ps, dt, sub, ts.current_on)
    if km >= 0:
        _lost(km, x, u, cur, pm, dt, sub, tm.current_on)
    # Copies: the memo keeps AUV-M's arrays for the next mission, the caller owns its Trajectory.
    cols = dict(zip(_COLUMNS, out, strict=True), xm=xm[: end + 1].copy())
    if refs is not None:
        cols["standoff_ref"] = refs
    if noisy:
        cols["ym"] = ym[: end + 1].copy()
    else:
        del cols["ys"]
    traj = trajectory_of(ctrl.name, dt, cols, noisy, linked=channel is not None)
    if channel is None:
        return traj
    return replace(traj, eta_m_seen=seen[:, :5].copy(), master_age=seen[:, 10].copy(),
                   master_accel_est=accel.copy())  # fmt: skip


def _standoff_rows(scenario: Scenario, end: int, seen: Any, ym: Any, sea_s: Any, noisy: bool) -> Any:
    """The shaped standoff of samples 0..end (None: not engaged). It depends on the states only at
    the first sample (where it starts from AUV-S's relative pose), so it is tabulated ahead, by
    the very :class:`~auv_sync_ros.core.standoff.Standoff` ``simulate()`` steps."""
    sd = scenario.make_standoff()
    if sd is None:
        return None
    x0s = scenario.x0_slave
    ys0 = sea_s.measure(0, x0s) if noisy and sea_s is not None else x0s
    xc0 = tuple(seen[0, :10]) if needs_channel(scenario) else tuple(ym[0])
    dt = scenario.dt
    return np.array([sd.reference(k * dt, xc0, ys0) for k in range(end + 1)], dtype=float)


class _MasterSide(NamedTuple):
    """AUV-M's whole mission and what the controller is given of it (independent of AUV-S)."""

    km: int
    x: Any
    u: Any
    cur: Any
    tables: SeaTables
    xm: Any
    ym: Any
    seen: Any
    channel: MasterChannel | None


_master_memo: dict[tuple[Any, ...], _MasterSide] = {}


def _master_side(scenario: Scenario, sea_m: Any) -> _MasterSide:
    """AUV-M's mission (true and measured states; under a link, what the channel delivers).

    AUV-M's input is fixed, so its mission depends only on the key below. A campaign's runs mostly
    share it (random offsets of AUV-S, gain sweeps): the last one is kept and reused, the same
    arrays, so the result is the one computed afresh. The arrays are never written after this.
    """
    n, dt, sub = scenario.steps, scenario.dt, scenario.plant_substeps
    # A calm, exact AUV-M (no Sea) does not depend on the sea seed, which a campaign draws per run.
    cond = None if sea_m is None else scenario.plant_conditions("master")
    key = (n, dt, sub, scenario.x0_master, scenario.master_input, scenario.master, cond, scenario.link,
           scenario.master_estimator, scenario.master_knowledge)  # fmt: skip
    hit = _master_memo.get(key)
    if hit is not None:
        return hit
    tm = _OFF if sea_m is None else sea_m.tables(n)
    xm, ym = np.empty((n + 1, 10)), np.empty((n + 1, 10))
    km, x, u, cur = compiled().loop["_master_run"](
        n, dt, sub, _floats(scenario.x0_master), _floats(scenario.master_input),
        VehicleConsts.of(scenario.master), tm, xm, ym,
    )  # fmt: skip
    end = n if km < 0 else km
    channel = MasterChannel.for_config(scenario) if needs_channel(scenario) else None
    seen = np.zeros((end + 1, 16))  # the master state given, its age, the acceleration estimate
    if channel is not None:  # the channel's own step kernel, compiled, on the channel's arrays
        ch = channel
        compiled().loop["_channel_run"](end, ym, loss_draws(ch.link, end + 2), ch.ints, ch.floats, ch.ring_k,
                                        ch.ring_x, ch.params, ch.measured, seen)  # fmt: skip
    _master_memo.clear()
    _master_memo[key] = side = _MasterSide(km, x, u, cur, tm, xm, ym, seen, channel)
    return side


def _lost(k: int, x: Any, u: Any, cur: Any, p: VehicleParams, dt: float, sub: int, current_on: bool) -> None:
    """Re-run the plant step that lost the vehicle in Python: it raises simulate()'s ModelError."""
    plant_step(k * dt, tuple(x), tuple(u), p, dt, sub, tuple(cur) if current_on else None)
    raise RuntimeError(f"{p.name}: the compiled plant step left the model's domain at t = {k * dt:.2f} s "
                       "and the Python one did not")  # fmt: skip


def warm_up(controllers: Iterable[str] = CONTROLLERS) -> float:
    """Compile (or load from the cache) the mission of each controller; returns the wall time (s).

    Call it once in a parent process before starting workers: they then load the compiled code
    from the disk cache (~2 s each) instead of each compiling it (~1 min; docs/fast-core.md). It
    holds the cache's lock (:func:`cache_lock`): processes warming up at once (test workers, a
    campaign beside a CLI run) compile once, the others wait and load. Afterwards
    :func:`cache_is_warm` knows these controllers.
    """
    import time

    t0 = time.perf_counter()
    names = tuple(controllers)
    sc = Scenario(duration=1.0)
    with cache_lock():
        for c in names:
            simulate_fast(sc, c)
        _write_stamp(names)
    estimator_kernels()  # the navigation filter's, under their own lock (docs/navigation.md)
    return time.perf_counter() - t0


@contextmanager
def cache_lock() -> Iterator[None]:
    """An exclusive ``flock`` of this source version's cache directory, for the block."""
    with _cache_lock(_cache_dir()):
        yield


_STAMP = "warm"


def _source_files() -> tuple[str, ...]:
    return (*(str(m.__file__) for m in KERNELS), __file__)


def _sources_stamp() -> list[list[Any]]:
    # numba's cache index is keyed by each source file's mtime and size: a fresh clone recompiles.
    return [[p, os.stat(p).st_mtime_ns, os.stat(p).st_size] for p in _source_files()]


def _stamp_path() -> Path:
    # One stamp per checkout: clones of the same sources share the cache directory (keyed by the
    # sources' content) but not numba's index entries (keyed by path and mtime), so one stamp for
    # all of them would be overwritten by each in turn.
    key = hashlib.sha1(json.dumps(_source_files()).encode()).hexdigest()[:12]
    return _cache_dir() / f"{_STAMP}-{key}.json"


def _write_stamp(controllers: Iterable[str]) -> None:
    path = _stamp_path()
    warm = set(controllers) | (_read_stamp() or set())
    path.write_text(json.dumps({"sources": _sources_stamp(), "controllers": sorted(warm)}))


def _read_stamp() -> set[str] | None:
    try:
        data = json.loads(_stamp_path().read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("sources") != _sources_stamp():
        return None
    return set(data.get("controllers", ()))


def cache_is_warm(controllers: Iterable[str]) -> bool:
    """Whether the disk cache holds the compiled missions of ``controllers`` for these sources (a
    :func:`warm_up` or :func:`simulate_fast` left them), so a new process loads instead of compiling."""
    warm = _read_stamp()
    return warm is not None and set(controllers) <= warm


def compiles_seen() -> int:
    """How many signatures this process compiled rather than loaded from the cache (numba's counters
    of the kernels and loops built so far): > 0 after a cold mission."""
    if _compiled is None:
        return 0
    ds = [*_compiled.kernels.values(), *_compiled.loop.values(), *_compiled.missions.values()]
    return sum(sum(d.stats.cache_misses.values()) for d in ds)


def note_warm(controller: str) -> None:
    """Record that ``controller``'s mission is in the cache now (after a :func:`simulate_fast` of it)."""
    with cache_lock():
        _write_stamp((controller,))
