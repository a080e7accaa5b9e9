"""The controllers a marine engineer tries first: a PID and a conventional sliding mode (issue 13).

Both act at the same level as OSM-ADP: an earth-frame acceleration-level input ``tau`` with the same
bound ``|tau_i| <= gamma_i`` (here a hard clip), turned into the slave's body wrench by the shared
tail of :mod:`auv_sync_ros.core.controllers` (same wrench limit). Both feed the drift difference
``d = a_S - a_M`` forward (``tau = u - d``, so ``E2_dot = u`` while nothing clips): with AUV-M's
model that is AUV-M's modelled acceleration; with ``master_accel`` it is that estimate instead,
exactly as :func:`~auv_sync_ros.core.controllers._errors` makes it for every controller.
Defaults: the bandwidths :data:`PID_BANDWIDTH`, :data:`SMC_BANDWIDTH` found by the one tuning
procedure of ``docs/tuning.md`` (``python -m auv_sync_ros.analysis.tune`` reruns it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from math import exp
from typing import Any

from auv_sync_ros.core.controllers import (
    ControllerState,
    OsmAdpParams,
    Plants,
    StepResult,
    _errors,
    _finish,
)
from auv_sync_ros.core.performance import map_surface
from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.vehicle import Vec5
from auv_sync_ros.errors import ConfigError

_ACC = "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2"
_NONNEG: dict[str, Any] = dict(lo=0.0, hi=1e6)
_POS: dict[str, Any] = dict(lo=0.0, lo_open=True, hi=1e6)
_GAMMA = (10.0, 10.0, 10.0, 5.0, 5.0)

PID_BANDWIDTH = 0.628
"""omega (1/s) of the PID defaults: all three closed-loop poles at -omega (docs/tuning.md)."""
SMC_BANDWIDTH = 1.09
"""omega (1/s) of the SMC defaults: surface and boundary-layer poles at -omega (docs/tuning.md)."""


def pid_gains(omega: float, gamma: Sequence[float] = _GAMMA) -> dict[str, Vec5]:
    """PID gains with the linear loop's poles at ``-omega`` (triple): ``(p + omega)^3``.

    ``kp = 3 omega^2``, ``ki = omega^3``, ``kd = 3 omega``; ``integral_limit = gamma / ki`` (the
    integral term alone may use the whole bound, no more). The same on every DOF.
    """
    kp, ki, kd = 3.0 * omega**2, omega**3, 3.0 * omega
    g = tuple(gamma)
    return {"kp": (kp,) * 5, "ki": (ki,) * 5, "kd": (kd,) * 5,
            "integral_limit": (g[0] / ki, g[1] / ki, g[2] / ki, g[3] / ki, g[4] / ki)}  # fmt: skip


def smc_gains(omega: float, gamma: Sequence[float] = _GAMMA) -> dict[str, Vec5]:
    """SMC gains with the surface pole ``-K`` and the boundary-layer pole ``-k / phi`` at ``-omega``.

    ``K = omega``, switching gain ``k = gamma`` (the whole bound, as a conventional design uses),
    ``phi = gamma / omega``.
    """
    g = tuple(gamma)
    w = omega
    return {"K": (w,) * 5, "k": (g[0], g[1], g[2], g[3], g[4]),
            "boundary_layer": (g[0] / w, g[1] / w, g[2] / w, g[3] / w, g[4] / w)}  # fmt: skip


_PID = pid_gains(PID_BANDWIDTH)
_SMC = smc_gains(SMC_BANDWIDTH)


@dataclass(frozen=True)
class PidParams:
    """Gains of the PID baseline (diagonal, per DOF x y z theta psi).

    ``u = -(kp E1 + ki I + kd E2)``, ``I = integral of E1``, ``tau = clip(u - d, +-gamma)``.
    Anti-windup: I is clamped to ``+-integral_limit`` and does not integrate while the clip is
    active in the direction the integral would push further. Across fields (with the sample period,
    :func:`check_sampling`): ``kd_i dt < 2`` (the sampled derivative loop alternates and diverges
    beyond it).
    """

    kp: Vec5 = param(_PID["kp"], "proportional gain on E1", unit="1/s^2", **_NONNEG)
    ki: Vec5 = param(_PID["ki"], "integral gain on the integral of E1", unit="1/s^3", **_NONNEG)
    kd: Vec5 = param(_PID["kd"], "derivative gain on E2", unit="1/s", **_NONNEG)
    integral_limit: Vec5 = param(
        _PID["integral_limit"],
        "anti-windup clamp of the integral of E1 (default gamma / ki: the integral term alone may "
        "use the whole bound)", unit="m s, m s, m s, rad s, rad s", lo=0.0, hi=1e9,
    )  # fmt: skip
    gamma: Vec5 = param(_GAMMA, "hard clip |tau_i| <= gamma_i (the OSM-ADP bound)", unit=_ACC, **_POS)

    def __post_init__(self) -> None:
        validate(self, "pid.")


@dataclass(frozen=True)
class SmcParams:
    """Gains of the conventional sliding-mode baseline (diagonal, per DOF x y z theta psi).

    ``s = K E1 + E2``, ``tau = clip(-(K E2 + d) - k sat(s / phi), +-gamma)`` with the boundary layer
    ``phi`` (``sat`` is the unit saturation). Inside the layer ``s_dot = -(k / phi) s``. Across fields
    (with the sample period, :func:`check_sampling`): ``k_i dt / phi_i < 2`` (a thinner layer makes
    the sampled loop chatter: the discrete pole ``1 - k dt / phi`` leaves the unit circle).
    """

    K: Vec5 = param(_SMC["K"], "sliding-surface gain, s = K E1 + E2", unit="1/s", **_POS)
    k: Vec5 = param(
        _SMC["k"], "switching gain (reaching input outside the boundary layer)", unit=_ACC, **_NONNEG
    )
    boundary_layer: Vec5 = param(
        _SMC["boundary_layer"],
        "boundary-layer width phi of sat(s / phi)", unit="m/s, m/s, m/s, rad/s, rad/s", **_POS,
    )  # fmt: skip
    gamma: Vec5 = param(_GAMMA, "hard clip |tau_i| <= gamma_i (the OSM-ADP bound)", unit=_ACC, **_POS)

    def __post_init__(self) -> None:
        validate(self, "smc.")


def check_sampling(pid: PidParams, smc: SmcParams, dt: float) -> None:
    """The rules between the baselines' gains and the sample period ``dt`` (s).

    Raises
    ------
    ConfigError
        Naming the first gain that makes its sampled loop unstable.
    """
    for i, kd in enumerate(pid.kd):
        if kd * dt >= 2.0:
            raise ConfigError(
                f"pid.kd[{i}]", f"must be < 2 / dt ({2.0 / dt:g}) for a stable sampled loop, got {kd}"
            )
    for i, (k, phi) in enumerate(zip(smc.k, smc.boundary_layer, strict=True)):
        if k * dt >= 2.0 * phi:
            raise ConfigError(
                f"smc.boundary_layer[{i}]",
                f"must be > k dt / 2 ({0.5 * k * dt:g}) for a stable sampled loop, got {phi}",
            )


def _envelope_rows(surface: OsmAdpParams) -> tuple[tuple[float, ...], ...]:
    """Per DOF ``(K, rho0, rho_inf, mu)`` of OSM-ADP's surface and bound, for :func:`envelope`."""
    sp = surface
    return tuple((sp.K[i], sp.rho0[i], sp.rho_inf[i], sp.mu[i]) for i in range(5))


def envelope(
    t: float, e1: Vec5, e2: Vec5, env: tuple[tuple[float, ...], ...]
) -> tuple[Vec5, Vec5, Vec5, bool]:
    """OSM-ADP's s, rho, artanh(s / rho) (diagnostics only, so every run is drawn against one envelope)."""
    s0, r0, S0, g0 = envelope_dof(t, e1[0], e2[0], env[0])
    s1, r1, S1, g1 = envelope_dof(t, e1[1], e2[1], env[1])
    s2, r2, S2, g2 = envelope_dof(t, e1[2], e2[2], env[2])
    s3, r3, S3, g3 = envelope_dof(t, e1[3], e2[3], env[3])
    s4, r4, S4, g4 = envelope_dof(t, e1[4], e2[4], env[4])
    return (s0, s1, s2, s3, s4), (r0, r1, r2, r3, r4), (S0, S1, S2, S3, S4), g0 or g1 or g2 or g3 or g4


def envelope_dof(t: float, a: float, b: float, row: tuple[float, ...]) -> tuple[float, float, float, bool]:
    """One DOF of :func:`envelope`: ``(s, rho, S, reached)``; ``row`` from :func:`_envelope_rows`."""
    k, r0, ri, mu = row
    si = k * a + b
    rh = (r0 - ri) * exp(-mu * t) + ri
    S, _, reached = map_surface(si, rh)
    return si, rh, S, reached


def pid_law(
    dt: float, e1: Vec5, e2: Vec5, da: Vec5, memory: Sequence[float], dof: tuple[tuple[float, ...], ...],
    adapt: bool,
) -> tuple[Vec5, Vec5, float]:  # fmt: skip
    """The law of :class:`Pid` at one sample (its docstring): ``(tau, I_{k+1}, U)``."""
    t0, i0, u0 = pid_dof(dt, e1[0], e2[0], da[0], memory[0], dof[0], adapt)
    t1, i1, u1 = pid_dof(dt, e1[1], e2[1], da[1], memory[1], dof[1], adapt)
    t2, i2, u2 = pid_dof(dt, e1[2], e2[2], da[2], memory[2], dof[2], adapt)
    t3, i3, u3 = pid_dof(dt, e1[3], e2[3], da[3], memory[3], dof[3], adapt)
    t4, i4, u4 = pid_dof(dt, e1[4], e2[4], da[4], memory[4], dof[4], adapt)
    return (t0, t1, t2, t3, t4), (i0, i1, i2, i3, i4), 0.0 + u0 + u1 + u2 + u3 + u4


def pid_dof(
    dt: float, a: float, b: float, d: float, i_k: float, row: tuple[float, ...], adapt: bool
) -> tuple[float, float, float]:
    """One DOF of :class:`Pid`: ``(tau_i, I_i at k+1, U_i)``; ``row`` is ``Pid._dof[i]``."""
    kp, ki, kd, lim, g = row
    raw = -(kp * a + ki * i_k + kd * b) - d
    taui = g if raw > g else (-g if raw < -g else raw)
    i_next = i_k
    if adapt and not ((raw > g and a < 0.0) or (raw < -g and a > 0.0)):
        i_next = i_k + dt * a
        i_next = lim if i_next > lim else (-lim if i_next < -lim else i_next)
    return taui, i_next, a * a + b * b + taui * taui


def smc_law(e1: Vec5, e2: Vec5, da: Vec5, dof: tuple[tuple[float, ...], ...]) -> tuple[Vec5, float]:
    """The law of :class:`Smc` at one sample (its docstring): ``(tau, U)``."""
    t0, u0 = smc_dof(e1[0], e2[0], da[0], dof[0])
    t1, u1 = smc_dof(e1[1], e2[1], da[1], dof[1])
    t2, u2 = smc_dof(e1[2], e2[2], da[2], dof[2])
    t3, u3 = smc_dof(e1[3], e2[3], da[3], dof[3])
    t4, u4 = smc_dof(e1[4], e2[4], da[4], dof[4])
    return (t0, t1, t2, t3, t4), 0.0 + u0 + u1 + u2 + u3 + u4


def smc_dof(a: float, b: float, d: float, row: tuple[float, ...]) -> tuple[float, float]:
    """One DOF of :class:`Smc`: ``(tau_i, U_i)``; ``row`` is ``Smc._dof[i]``."""
    K, k, inv_phi, g = row
    si = K * a + b
    y = si * inv_phi
    y = 1.0 if y > 1.0 else (-1.0 if y < -1.0 else y)
    raw = -(K * b + d) - k * y
    taui = g if raw > g else (-g if raw < -g else raw)
    return taui, si * si + taui * taui


_EMPTY: tuple[float, ...] = ()


@dataclass(frozen=True)
class Pid:
    """Per-DOF PID on E1 at acceleration level in the earth frame, drift fed forward (issue 13).

    ::

        u_i = -(kp_i E1_i + ki_i I_i + kd_i E2_i),   tau_i = clip(u_i - d_i, +-gamma_i)
        I_{k+1} = clamp(I_k + dt E1_k, +-integral_limit)   unless the clip is active and
                                                             -ki E1 pushes further into it

    The integral is the controller's ``memory`` (:class:`ControllerState`), held when ``adapt`` is
    False (the node's frozen adaptation after stale inputs). Cost: ``U = E1'E1 + E2'E2 + tau'tau``
    (diagnostic). ``guard`` says the OSM-ADP envelope was reached (nothing is clamped: it is not
    this law's constraint).
    """

    params: PidParams
    plants: Plants
    dt: float
    surface: OsmAdpParams
    name: str = field(default="pid")
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)
    _env: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState((), (0.0,) * 5)

    def __post_init__(self) -> None:
        p = self.params
        dof = tuple((p.kp[i], p.ki[i], p.kd[i], p.integral_limit[i], p.gamma[i]) for i in range(5))
        object.__setattr__(self, "_dof", dof)
        object.__setattr__(self, "_env", _envelope_rows(self.surface))

    def step(
        self,
        t: float,
        x_master: Sequence[float],
        x_slave: Sequence[float],
        state: ControllerState,
        *,
        adapt: bool = True,
        master_accel: Sequence[float] | None = None,
        ref: Sequence[float] | None = None,
    ) -> StepResult:
        e1, e2, da, f_m = _errors(self.plants, x_master, x_slave, master_accel, ref)
        dt = self.dt
        tau, mem, cost = pid_law(dt, e1, e2, da, state.memory, self._dof, adapt)
        s, r, S, reached = envelope(t, e1, e2, self._env)
        return _finish(
            self.plants, 0.0, 1.0, dt, False, x_slave, _EMPTY, f_m,
            (tau, e1, e2, s, r, S), cost, 0.0, 0.0, reached, _EMPTY, mem,
        )  # fmt: skip


@dataclass(frozen=True)
class Smc:
    """Conventional sliding mode with a boundary layer on ``s = K E1 + E2`` (issue 13).

    ::

        tau_i = clip(-(K_i E2_i + d_i) - k_i sat(s_i / phi_i), +-gamma_i)

    (equivalent control plus a saturated switching term). ``U = s's + tau'tau`` (diagnostic);
    ``s``, ``rho``, ``S`` reported are OSM-ADP's (its ``K``), as for every baseline, so all runs are
    drawn against the same envelope; ``guard`` says that envelope was reached.
    """

    params: SmcParams
    plants: Plants
    dt: float
    surface: OsmAdpParams
    name: str = field(default="smc")
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)
    _env: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState(())

    def __post_init__(self) -> None:
        p = self.params
        dof = tuple((p.K[i], p.k[i], 1.0 / p.boundary_layer[i], p.gamma[i]) for i in range(5))
        object.__setattr__(self, "_dof", dof)
        object.__setattr__(self, "_env", _envelope_rows(self.surface))

    def step(
        self,
        t: float,
        x_master: Sequence[float],
        x_slave: Sequence[float],
        state: ControllerState,
        *,
        adapt: bool = True,
        master_accel: Sequence[float] | None = None,
        ref: Sequence[float] | None = None,
    ) -> StepResult:
        e1, e2, da, f_m = _errors(self.plants, x_master, x_slave, master_accel, ref)
        tau, cost = smc_law(e1, e2, da, self._dof)
        s, r, S, reached = envelope(t, e1, e2, self._env)
        return _finish(
            self.plants, 0.0, 1.0, self.dt, False, x_slave, _EMPTY, f_m,
            (tau, e1, e2, s, r, S), cost, 0.0, 0.0, reached, _EMPTY,
        )  # fmt: skip
