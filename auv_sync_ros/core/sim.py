"""Offline simulation of the closed loop, sampled exactly as the ROS graph runs it.

At sample k (t_k = k dt) the controller reads both states, computes the slave's wrench, and both
plants integrate ``[t_k, t_k + dt)`` with RK4 under zero-order hold (``plant_substeps`` steps each).
The controller step and the plant step (:func:`~auv_sync_ros.core.vehicle.plant_step`) are the
functions the ROS nodes call.
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Callable
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.core.actuation.dynamics import Actuation
from auv_sync_ros.core.conditions import Sea, make_sea
from auv_sync_ros.core.controllers import Controller
from auv_sync_ros.core.link import MasterChannel, needs_channel
from auv_sync_ros.core.navigation.loop import NavigationLoop
from auv_sync_ros.core.scenario import Scenario, make_controller
from auv_sync_ros.core.standoff import shift_table
from auv_sync_ros.core.vehicle import check_state, plant_step
from auv_sync_ros.errors import AuvSyncError

Array = NDArray[np.float64]
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class Trajectory:
    """A closed-loop run, one row per controller sample k = 0..N at ``t_k = k dt``.

    Attributes
    ----------
    controller : str
        ``osm_adp`` or ``adp``.
    dt : float
        Sample period (s).
    t : (N+1,) array
        Time (s).
    eta_m, nu_m, eta_s, nu_s : (N+1, 5) arrays
        Poses (m, rad; psi unwrapped) and body velocities (m/s, rad/s) of AUV-M and AUV-S.
    e1, e2 : (N+1, 5) arrays
        ``E1 = eta_s - eta_m`` and ``E2 = eta_dot_s - eta_dot_m``.
    tau : (N+1, 5) array
        Earth-frame acceleration-level input.
    wrench_s : (N+1, 5) array
        Slave body wrench (N, N·m).
    s, rho, S : (N+1, 5) arrays
        Sliding surface, performance bound, mapped surface.
    weights : (N+1, n_w) array
        Critic weights used at each sample.
    cost, critic, hjb : (N+1,) arrays
        U, J and H.
    guard : (N+1,) bool array
        Envelope guard active.
    eta_m_meas, nu_m_meas, eta_s_meas, nu_s_meas : (N+1, 5) arrays or None
        The odometry the controller received, when sensor noise makes it differ from the true
        states above (None otherwise). ``e1``/``e2`` and the metrics are always the true ones
        (also under the acoustic link, where the controller's E1 is against ``eta_m_seen``).
    eta_m_seen, master_age, master_accel_est : (N+1, 5), (N+1,), (N+1, 5) arrays or None
        What the controller was given of AUV-M (``core/link.py``): its pose (held or predicted),
        the age of the delivered state it came from (s), the acceleration estimate (``measured``;
        else zeros). None when the controller saw AUV-M's state and model directly (the paper).
    nees_m, nees_s, nav_std_m, nav_std_s : (N+1,), (N+1, 10) arrays or None
        With ``navigation.mode: estimator`` (``*_meas`` then hold the estimates): each vehicle's
        NEES of the 10-state against the true state and the estimate's standard deviations.
    """

    controller: str
    dt: float
    t: Array
    eta_m: Array
    nu_m: Array
    eta_s: Array
    nu_s: Array
    e1: Array
    e2: Array
    tau: Array
    wrench_s: Array
    s: Array
    rho: Array
    S: Array
    weights: Array
    cost: Array
    critic: Array
    hjb: Array
    guard: NDArray[np.bool_]
    eta_m_meas: Array | None = None
    nu_m_meas: Array | None = None
    eta_s_meas: Array | None = None
    nu_s_meas: Array | None = None
    eta_m_seen: Array | None = None
    master_age: Array | None = None
    master_accel_est: Array | None = None
    nees_m: Array | None = None
    nees_s: Array | None = None
    nav_std_m: Array | None = None
    nav_std_s: Array | None = None
    standoff_ref: Array | None = None
    thrust_cmd: Array | None = None
    thrust: Array | None = None
    wrench_produced: Array | None = None
    thrust_limits: Array | None = None

    def save_npz(self, path: str | Path) -> None:
        """Write every field to ``path`` (``numpy.savez``; strings as 0-d arrays; None fields left out)."""
        arrays: dict[str, Any] = {
            f.name: np.asarray(v) for f in fields(self) if (v := getattr(self, f.name)) is not None
        }
        np.savez(Path(path), allow_pickle=False, **arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save_npz` (older files, without the optional fields, too)."""
        try:
            with np.load(Path(path)) as z:
                data = {f.name: z[f.name] for f in fields(cls) if f.name in z.files or f.default is MISSING}
        except (OSError, KeyError, ValueError) as exc:
            raise AuvSyncError(f"{path}: not a trajectory file ({exc})") from None
        data["controller"] = str(data["controller"])
        data["dt"] = float(data["dt"])
        return cls(**data)

    def __len__(self) -> int:
        return int(self.t.shape[0])


def simulate(
    scenario: Scenario,
    controller: str = "osm_adp",
    progress: Progress | None = None,
) -> Trajectory:
    """Run ``scenario`` in closed loop with ``controller`` and return the sampled trajectory.

    Parameters
    ----------
    scenario : Scenario
    controller : {"osm_adp", "adp"}
    progress : callable, optional
        ``progress(k, N)`` called about 100 times during the run.

    Raises
    ------
    ModelError
        If a vehicle pitches to the model's theta limit (the run cannot continue).
    """
    ctrl, sea_m, sea_s, noisy = mission_setup(scenario, controller)
    xm, xs = scenario.x0_master, scenario.x0_slave
    n, dt, sub = scenario.steps, scenario.dt, scenario.plant_substeps
    um = scenario.master_input
    pm, ps = scenario.master, scenario.slave
    ym, ys = xm, xs
    state = ctrl.initial_state()
    nw = len(state.weights)
    # One flat float buffer, row-major: array('d').extend of tuples is C speed, and numpy then
    # views it without converting 20,000 Python tuples.
    buf = array("d")
    ext = buf.extend
    every = max(1, n // 100)
    channel = MasterChannel.for_config(scenario) if needs_channel(scenario) else None
    seen = array("d")  # per row: the master pose the controller was given, its age, the estimate
    nav = NavigationLoop(scenario) if scenario.navigation.on else None
    measured = noisy or nav is not None  # the controller is fed something other than the true states
    us = (0.0,) * 5  # AUV-S's command over the previous sample (its estimator's model input)
    standoff = scenario.make_standoff()
    refs = array("d")
    act = Actuation(scenario.thrusters, dt) if scenario.thrusters.on else None
    thr = array("d")  # per row: thrust commands, mean thrusts, the wrench produced
    for k in range(n + 1):
        t = k * dt
        # True states -> measured (odometry noise) -> [AUV-M over the link] -> controller -> plants.
        c = None
        if nav is not None:  # sensors -> each vehicle's estimator (core/navigation/)
            ym = nav.master(k, xm, um)
            if channel is not None:  # AUV-S's relative fixes are in the frame of AUV-M as it is given
                c = channel.step(k, ym)
            ys = nav.slave(k, xs, us, None if c is None else c.x)
        elif noisy:
            ym = xm if sea_m is None else sea_m.measure(k, xm)
            ys = xs if sea_s is None else sea_s.measure(k, xs)
        if channel is None:
            xc, acc = ym, None
        else:  # AUV-M's state over the link (core/link.py); the estimate replaces its model if measured
            if c is None:
                c = channel.step(k, ym)
            xc, acc = c.x, c.accel
            seen.extend((*c.x[:5], c.age, *(c.accel or (0.0,) * 5)))
        ref = None if standoff is None else standoff.reference(t, xc, ys)
        if ref is not None:
            refs.extend(ref)
        res = ctrl.step(t, xc, ys, state, master_accel=acc, ref=ref)
        ext(xm)
        ext(xs)
        ext(res.e1)
        ext(res.e2)
        ext(res.tau)
        ext(res.wrench)
        ext(res.s)
        ext(res.rho)
        ext(res.S)
        ext(state.weights)
        ext((res.cost, res.critic, res.hjb, 1.0 if res.guard else 0.0))
        if measured:
            ext(ym)
            ext(ys)
        u_s = res.wrench
        if act is not None:  # controller wrench -> allocator -> thrusters -> the wrench applied
            cmd, thrust, u_s = act.step(k, u_s)
            thr.extend(cmd.tolist())
            thr.extend(thrust)
            thr.extend(u_s)
        if k == n:
            break
        if sea_m is None:
            xm = plant_step(t, xm, um, pm, dt, sub)
        else:
            xm = sea_m.step(k, xm, um, pm, sub)
        if sea_s is None:
            xs = plant_step(t, xs, u_s, ps, dt, sub)
        else:
            xs = sea_s.step(k, xs, u_s, ps, sub)
        if not measured:
            ym, ys = xm, xs
        us = res.wrench
        state = res.state
        if progress is not None and k % every == 0:
            progress(k, n)
    if progress is not None:
        progress(n, n)
    ref_rows = None if standoff is None else np.frombuffer(refs, dtype=float).reshape(n + 1, 12).copy()
    traj = _to_trajectory(ctrl.name, dt, np.frombuffer(buf, dtype=float).reshape(n + 1, -1), nw, measured,
                          linked=channel is not None, ref=ref_rows)  # fmt: skip
    if nav is not None:
        nm, sm, ns, ss = nav.columns()
        traj = replace(traj, nees_m=nm, nav_std_m=sm, nees_s=ns, nav_std_s=ss)
    if act is not None:
        nt = act.dynamics.layout.n
        a = np.frombuffer(thr, dtype=float).reshape(n + 1, 2 * nt + 5)
        traj = replace(traj, thrust_cmd=a[:, :nt].copy(), thrust=a[:, nt : 2 * nt].copy(),
                       wrench_produced=a[:, 2 * nt :].copy(),
                       thrust_limits=np.array([act.dynamics.lo, act.dynamics.hi]))  # fmt: skip
    if channel is None:
        return traj
    m = np.frombuffer(seen, dtype=float).reshape(n + 1, 11)
    return replace(traj, eta_m_seen=m[:, :5].copy(), master_age=m[:, 5].copy(),
                   master_accel_est=m[:, 6:].copy())  # fmt: skip


def mission_setup(scenario: Scenario, controller: str) -> tuple[Controller, Sea | None, Sea | None, bool]:
    """What a mission starts from, for :func:`simulate` and the compiled ``core.fast.simulate_fast``:
    the controller on the controller's model (mismatch applied), both plants' conditions (None: calm
    and exact, the paper's path at its old cost) and whether odometry is noisy; the initial states
    checked (ModelError)."""
    ctrl = make_controller(controller, scenario.controller_model())
    check_state(scenario.x0_master, "master initial state")
    check_state(scenario.x0_slave, "slave initial state")
    sea_m = make_sea(scenario.plant_conditions("master"), scenario.dt)
    sea_s = make_sea(scenario.plant_conditions("slave"), scenario.dt)
    noisy = (sea_m is not None and sea_m.noisy) or (sea_s is not None and sea_s.noisy)
    return ctrl, sea_m, sea_s, noisy


def _to_trajectory(name: str, dt: float, m: Array, nw: int, measured: bool = False, *,
                   linked: bool = False, ref: Array | None = None) -> Trajectory:  # fmt: skip
    """Split the row buffer of :func:`simulate` into the Trajectory's arrays (copies, so they own memory)."""
    cols = {}
    i = 0
    for key, width in (("xm", 10), ("xs", 10), ("e1", 5), ("e2", 5), ("tau", 5), ("wrench_s", 5), ("s", 5),
                       ("rho", 5), ("S", 5), ("weights", nw), ("scalars", 4),
                       *((("ym", 10), ("ys", 10)) if measured else ())):  # fmt: skip
        cols[key] = m[:, i : i + width].copy()
        i += width
    if ref is not None:
        cols["standoff_ref"] = ref
    return trajectory_of(name, dt, cols, measured, linked=linked)


def trajectory_of(name: str, dt: float, cols: dict[str, Array], measured: bool = False, *,
                  linked: bool = False) -> Trajectory:  # fmt: skip
    """The Trajectory of the per-row arrays of :func:`_to_trajectory` (``xm``, ``xs``, ``scalars``,
    the vectors and, if ``measured``, ``ym``, ``ys``), taken over as they are (``cols`` is consumed).
    ``measured`` or ``linked`` (AUV-M given over the link): the controller's ``e1``/``e2`` are of
    what it was given, so the Trajectory's are recomputed from the true states."""
    sc = cols.pop("scalars")
    xm, xs = cols.pop("xm"), cols.pop("xs")
    if measured or linked:
        # The controller's E1/E2 are of the states it was given; the trajectory's are the true ones
        # (what the bag's analysis computes, analysis/read.py), so every metric is of the truth.
        cols["e1"] = xs[:, :5] - xm[:, :5]
        cols["e2"] = earth_rates(xs) - earth_rates(xm)
        if cols.get("standoff_ref") is not None:  # relative to the standoff the controller tracked
            d1, d2 = shift_table(xm, cols["standoff_ref"])
            cols["e1"] -= d1
            cols["e2"] -= d2
    if measured:
        ym, ys = cols.pop("ym"), cols.pop("ys")
        cols.update(eta_m_meas=ym[:, :5], nu_m_meas=ym[:, 5:], eta_s_meas=ys[:, :5], nu_s_meas=ys[:, 5:])
    return Trajectory(
        controller=name,
        dt=dt,
        t=np.arange(xm.shape[0], dtype=float) * dt,
        eta_m=xm[:, :5],
        nu_m=xm[:, 5:],
        eta_s=xs[:, :5],
        nu_s=xs[:, 5:],
        cost=sc[:, 0].copy(),
        critic=sc[:, 1].copy(),
        hjb=sc[:, 2].copy(),
        guard=sc[:, 3] > 0.5,
        **cols,
    )


def earth_rates(x: Array) -> Array:
    """``eta_dot = R(eta) nu`` of rows of 10-states (:func:`~auv_sync_ros.core.vehicle.body_to_earth`)."""
    th, ps, u, v, w = x[:, 3], x[:, 4], x[:, 5], x[:, 6], x[:, 7]
    ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
    return np.column_stack([cp * ct * u - sp * v + cp * st * w, sp * ct * u + cp * v + sp * st * w,
                            -st * u + ct * w, x[:, 8], x[:, 9] / ct])


def timed_simulate(
    scenario: Scenario, controller: str = "osm_adp", progress: Progress | None = None
) -> tuple[Trajectory, float]:
    """:func:`simulate` and its wall time (s)."""
    t0 = time.perf_counter()
    traj = simulate(scenario, controller, progress)
    return traj, time.perf_counter() - t0
