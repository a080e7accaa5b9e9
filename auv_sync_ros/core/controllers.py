"""OSM-ADP (paper Section 3.2), its sampling-aware form and ablations, and the single-critic ADP (3.1).

Every controller (these, and the PID and SMC baselines of :mod:`auv_sync_ros.core.baselines`)
shares one interface, :class:`Controller`: a pure ``step(t, x_master, x_slave, state)``
that returns the slave's body wrench with every diagnostic and the controller state (critic weights, memory)
for the next sample. The ROS controller node and the offline simulator call exactly this.

Error model (note §3, Eqs. (7)-(8))::

    E1 = eta_S - eta_M,  E2 = eta_dot_S - eta_dot_M,  E2_dot = tau + (a_S - a_M)

with the designed input ``tau = R_S M_S^-1 tau_v,S - R_M M_M^-1 tau_v,M`` and the slave's body command
``tau_v,S = M_S R_S^-1 (tau + R_M M_M^-1 tau_v,M)``. The controllers are model-based: ``a_M`` and the
master's input term need the master's model and its input ``tau_v,M``. A caller that does not know
them passes ``master_accel``, an estimate of AUV-M's whole earth-frame acceleration ``eta_ddot_M``:
then ``a_S - a_M`` becomes ``a_S - master_accel`` and the master's input term is dropped (it is
inside the estimate), so no part of AUV-M's model is used.

Sampling: the controller runs every ``dt`` with zero-order hold on the plant; the weight law is
integrated with forward Euler at the sample, ``W_{k+1} = W_k + dt W_dot(t_k)`` (the update uses the
command of the same sample). Exactly as the ROS graph runs it.
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence, Sequence
from dataclasses import dataclass, field
from math import atanh, copysign, exp, log1p, tanh
from typing import Any, Literal, NamedTuple, Protocol

from auv_sync_ros.core.performance import Z_MAX, map_surface
from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.standoff import master_yaw_accel, standoff_errors
from auv_sync_ros.core.vehicle import (
    Vec5,
    VehicleParams,
    body_input_for,
    body_to_earth,
    earth_terms,
    input_gain,
)
from auv_sync_ros.errors import ConfigError

_LN2 = math.log(2.0)
_THETA_CAP = 18.0  # tanh(18) = 1 - 4.4e-16 < 1

ControllerName = Literal["osm_adp", "adp", "osm_adp_sampled", "osm_adp_fixed", "osm_adp_noppc", "pid", "smc",
                         "osm_adp_robust", "osm_adp_robust_no_dob", "osm_adp_robust_no_filter",
                         "osm_adp_robust_no_gain_cap", "osm_adp_robust_no_pitch", "osm_adp_robust_no_widen"]
CONTROLLERS: tuple[ControllerName, ...] = (
    "osm_adp", "adp", "osm_adp_sampled", "osm_adp_fixed", "osm_adp_noppc", "pid", "smc",
    # core/robust.py (docs/robust-at-sea.md): the variant for the sea and its ablations
    "osm_adp_robust", "osm_adp_robust_no_dob", "osm_adp_robust_no_filter", "osm_adp_robust_no_gain_cap",
    "osm_adp_robust_no_pitch", "osm_adp_robust_no_widen",
)  # fmt: skip
"""Every controller :func:`~auv_sync_ros.core.scenario.make_controller` builds: the paper's two, the
sampling-aware OSM-ADP, two ablations of OSM-ADP (no learning, no performance mapping), the
PID and sliding-mode baselines (:mod:`auv_sync_ros.core.baselines`), and the variant for the sea
with its ablations (:mod:`auv_sync_ros.core.robust`)."""


_GAIN: dict[str, Any] = dict(lo=0.0, lo_open=True)
_ACC = "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2"
_RATE = "m/s, m/s, m/s, rad/s, rad/s"


@dataclass(frozen=True)
class OsmAdpParams:
    """Gains of OSM-ADP (paper Section 4; diagonal matrices given by their diagonals).

    Each gain is declared on its field (unit, range, description: ``docs/parameters.md``).
    Across fields: ``0 < rho_inf < rho0`` per DOF, Eq. (18). ``sdot = paper`` drops the
    ``-M s rho_dot / rho`` term of dS/dt as the paper does; ``exact`` keeps it. Weights beyond
    ``±weight_limit`` (or non-finite) are refused: the update is skipped and flagged
    (adaptation frozen for that sample).
    """

    K: Vec5 = param((1.0,) * 5, "sliding-surface gain, s = K E1 + E2, Eq. (17)", unit="1/s", **_GAIN)
    Q1: Vec5 = param((1.0,) * 5, "state weight of U = S'Q1 S + Phi(tau), Eq. (21)", unit="1", **_GAIN)
    R1: Vec5 = param((1.0,) * 5, "input weight of Phi(tau), Eq. (21)", unit="1", **_GAIN)
    gamma: Vec5 = param((10.0, 10.0, 10.0, 5.0, 5.0), "input bound |tau_i| < gamma_i", unit=_ACC, **_GAIN)
    rho0: Vec5 = param((3.0,) * 5, "initial performance bound rho(0), Eq. (18)", unit=_RATE, **_GAIN)
    rho_inf: Vec5 = param((0.2,) * 5, "final performance bound, < rho0, Eq. (18)", unit=_RATE, **_GAIN)
    mu: Vec5 = param((0.5,) * 5, "convergence rate of rho(t), Eq. (18)", unit="1/s", **_GAIN)
    k1: float = param(0.5, "learning rate of the weight law, Eq. (31)", unit="1", lo=0.0, hi=1e6)
    W0: Vec5 = param(
        (5.0,) * 5, "initial critic weights", unit="1", lo=-1e4, hi=1e4, read_only=True
    )
    sdot: str = param(
        "paper", "dS/dt form: paper (drops -M s rho_dot/rho) or exact", choices=("paper", "exact")
    )
    weight_limit: float = param(
        1.0e4, "critic weights beyond +-limit are refused (update skipped, flagged)", unit="1",
        lo=0.0, lo_open=True, hi=1e12,
    )  # fmt: skip
    gain_bound: Vec5 = param(
        (0.19,) * 5, "osm_adp_sampled only: a looser rho_inf keeps the steady-state gain of this bound "
        "(the policy's gain uses rho - rho_inf + min(rho_inf, gain_bound); docs/sampled-osm-adp.md)",
        unit=_RATE, **_GAIN,
    )  # fmt: skip

    def __post_init__(self) -> None:
        p = "osm_adp"
        validate(self, f"{p}.")
        for i, (r0, ri) in enumerate(zip(self.rho0, self.rho_inf, strict=True)):
            if ri >= r0:
                raise ConfigError(f"{p}.rho_inf[{i}]", f"must be < {p}.rho0[{i}] ({r0}), got {ri}")


@dataclass(frozen=True)
class AdpParams:
    """Gains of the conventional single-critic ADP baseline (paper Sections 3.1 and 4).

    ``W0`` weighs ``sigma(E) = [E1_i^2/2 + E2_i^2/2, E1_i E2_i]``; ``gamma`` clips tau (the hard
    saturation the paper contrasts with); ``weight_limit`` as in :class:`OsmAdpParams`.
    """

    Q: tuple[float, ...] = param(
        (1.0,) * 10, "diagonal of Q in U = E'Q E + tau'R tau, E = [E1; E2]", unit="1", **_GAIN
    )
    R: Vec5 = param((1.0,) * 5, "diagonal of R", unit="1", **_GAIN)
    gamma: Vec5 = param((10.0, 10.0, 10.0, 5.0, 5.0), "hard clip |tau_i| <= gamma_i", unit=_ACC, **_GAIN)
    k1: float = param(0.5, "learning rate of the weight law", unit="1", lo=0.0, hi=1e6)
    W0: tuple[float, ...] = param(
        (5.0,) * 10, "initial critic weights", unit="1", lo=-1e4, hi=1e4, read_only=True
    )
    weight_limit: float = param(
        1.0e4, "critic weights beyond +-limit are refused (update skipped, flagged)", unit="1",
        lo=0.0, lo_open=True, hi=1e12,
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "adp.")


class ControllerState(NamedTuple):
    """What a controller carries from one sample to the next.

    ``weights`` are the critic weights (empty for the PID and SMC baselines); ``memory`` is any other
    state of the law (the PID's integral of E1; empty for the others). Callers pass the state of
    ``step``'s result to the next step untouched.
    """

    weights: tuple[float, ...]
    memory: tuple[float, ...] = ()


class StepResult(NamedTuple):
    """Output of one controller sample (all vectors in DOF order x, y, z, theta, psi).

    Attributes
    ----------
    wrench : 5 floats
        Slave body wrench ``[X, Y, Z, M, N]`` (N, N·m), clipped to the wrench limit.
    tau : 5 floats
        Earth-frame acceleration-level input (m/s², rad/s²).
    e1, e2 : 5 floats
        ``E1`` (m, rad) and ``E2`` (m/s, rad/s).
    s, rho, S : 5 floats
        Sliding surface, performance bound rho(t), mapped surface ``artanh(s / rho)``.
    cost : float
        Instantaneous cost U (the paper's Table 3 "value function").
    critic : float
        Critic output J = W^T phi.
    hjb : float
        HJB residual H.
    state : ControllerState
        Weights for the next sample.
    guard : bool
        Some |s_i| reached the envelope and the mapping was clamped.
    saturated : bool
        The body wrench hit its limit on some DOF.
    weights_rejected : bool
        The weight update was refused (non-finite or beyond the weight limit) and W held.
    omega : n_w floats
        ``dH/dW``, the regressor of the weight law.
    """

    wrench: Vec5
    tau: Vec5
    e1: Vec5
    e2: Vec5
    s: Vec5
    rho: Vec5
    S: Vec5
    cost: float
    critic: float
    hjb: float
    state: ControllerState
    guard: bool = False
    saturated: bool = False
    weights_rejected: bool = False
    omega: tuple[float, ...] = ()


class Controller(Protocol):
    """Interface shared by every controller of :data:`CONTROLLERS`."""

    @property
    def name(self) -> str: ...

    @property
    def dt(self) -> float:
        """Sample period (s) the weight law is integrated with."""
        ...

    def initial_state(self) -> ControllerState: ...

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
    ) -> StepResult: ...


@dataclass(frozen=True)
class Plants:
    """The model the controllers are built on: both vehicles, the master's body input, the wrench limit."""

    master: VehicleParams
    slave: VehicleParams
    master_input: Vec5
    wrench_limit: Vec5


_ZERO5: Vec5 = (0.0, 0.0, 0.0, 0.0, 0.0)


def _errors(
    plants: Plants,
    x_m: Sequence[float],
    x_s: Sequence[float],
    master_accel: Sequence[float] | None = None,
    ref: Sequence[float] | None = None,
) -> tuple[Vec5, Vec5, Vec5, Vec5]:
    """E1, E2, the drift difference a_S - a_M, and the master's input acceleration R_M M_M^-1 tau_v,M.

    With ``master_accel`` (AUV-M's estimated earth acceleration), the difference is
    ``a_S - master_accel`` and the input acceleration is zero: nothing of AUV-M's model is used.
    With ``ref`` (a shaped standoff, :mod:`auv_sync_ros.core.standoff`), E1 and E2 are relative
    to AUV-M's pose plus the offset and the offset's feed-forward joins the input term.
    """
    if master_accel is not None:
        errs = errors_measured(x_m, x_s, plants.slave, master_accel)
    else:
        errs = errors_model(x_m, x_s, plants.master, plants.slave, plants.master_input)
    if ref is None:
        return errs
    psi_dd = (master_accel[4] if master_accel is not None
              else master_yaw_accel(x_m, plants.master, plants.master_input))  # fmt: skip
    return standoff_errors(errs, x_m, psi_dd, ref)


# The kernels below (module-level functions of floats, tuples and parameter objects) are the
# equations; the classes wrap them. core/fast.py compiles these very functions with numba.


def errors_model(
    x_m: Sequence[float], x_s: Sequence[float], pm: VehicleParams, ps: VehicleParams, u_m: Sequence[float]
) -> tuple[Vec5, Vec5, Vec5, Vec5]:
    """:func:`_errors` with AUV-M's model ``pm`` and body input ``u_m`` known (the paper)."""
    vs, as_ = earth_terms(x_s, ps)
    vm, am = earth_terms(x_m, pm)
    return (
        (x_s[0] - x_m[0], x_s[1] - x_m[1], x_s[2] - x_m[2], x_s[3] - x_m[3], x_s[4] - x_m[4]),
        (vs[0] - vm[0], vs[1] - vm[1], vs[2] - vm[2], vs[3] - vm[3], vs[4] - vm[4]),
        (as_[0] - am[0], as_[1] - am[1], as_[2] - am[2], as_[3] - am[3], as_[4] - am[4]),
        input_gain(x_m, pm, u_m),
    )


def errors_measured(
    x_m: Sequence[float], x_s: Sequence[float], ps: VehicleParams, am: Sequence[float]
) -> tuple[Vec5, Vec5, Vec5, Vec5]:
    """:func:`_errors` with AUV-M's estimated earth acceleration ``am``: nothing of its model used."""
    vs, as_ = earth_terms(x_s, ps)
    vm = body_to_earth(x_m)[5:]  # kinematics only: no model
    return (
        (x_s[0] - x_m[0], x_s[1] - x_m[1], x_s[2] - x_m[2], x_s[3] - x_m[3], x_s[4] - x_m[4]),
        (vs[0] - vm[0], vs[1] - vm[1], vs[2] - vm[2], vs[3] - vm[3], vs[4] - vm[4]),
        (as_[0] - am[0], as_[1] - am[1], as_[2] - am[2], as_[3] - am[3], as_[4] - am[4]),
        _ZERO5,
    )


def body_wrench(
    ps: VehicleParams, lim: Sequence[float], x_s: Sequence[float], tau: Sequence[float], f_m: Sequence[float]
) -> tuple[Vec5, bool]:
    """The slave's body command ``M_S R_S^-1 (tau + f_m)``, clipped to the wrench limit (flagged)."""
    raw = body_input_for(
        x_s, ps, (tau[0] + f_m[0], tau[1] + f_m[1], tau[2] + f_m[2], tau[3] + f_m[3], tau[4] + f_m[4])
    )
    r0, r1, r2, r3, r4 = raw
    m0, m1, m2, m3, m4 = lim
    if -m0 < r0 < m0 and -m1 < r1 < m1 and -m2 < r2 < m2 and -m3 < r3 < m3 and -m4 < r4 < m4:
        return raw, False
    return (min(max(r0, -m0), m0), min(max(r1, -m1), m1), min(max(r2, -m2), m2), min(max(r3, -m3), m3),
            min(max(r4, -m4), m4)), True  # fmt: skip


def weight_step(
    w: Sequence[float],
    k1: float,
    hjb: float,
    omega: Sequence[float],
    dt: float,
    limit: float,
    out: MutableSequence[float],
) -> bool:
    """Normalized gradient step ``W + dt * (-k1 H omega / (1 + omega^T omega)^2)``, Eq. (31), into ``out``.

    Returns True if the step is refused: it would leave a weight non-finite or beyond ``±limit``
    (``out`` is then partly written and must not be used). Adaptation freezes for that sample
    instead of poisoning every later command.
    """
    oo = 1.0
    for o in omega:
        oo += o * o
    g = -k1 * hjb / (oo * oo) * dt
    for i in range(len(w)):
        v = w[i] + g * omega[i]
        if not -limit <= v <= limit:  # also catches NaN
            return True
        out[i] = v
    return False


def _update(
    w: Sequence[float], k1: float, hjb: float, omega: Sequence[float], dt: float, limit: float
) -> tuple[tuple[float, ...], bool]:
    """:func:`weight_step` on tuples: the next weights (``w`` if refused) and whether it was refused."""
    new = [0.0] * len(w)
    if weight_step(w, k1, hjb, omega, dt, limit, new):
        return tuple(w), True
    return tuple(new), False


def _finish(
    plants: Plants,
    k1: float,
    limit: float,
    dt: float,
    adapt: bool,
    x_slave: Sequence[float],
    w: Sequence[float],
    f_m: Vec5,
    vectors: tuple[Vec5, Vec5, Vec5, Vec5, Vec5, Vec5],
    cost: float,
    critic: float,
    hjb: float,
    guard: bool,
    omega: Sequence[float],
    memory: tuple[float, ...] = (),
) -> StepResult:
    """The part every controller shares: weight update, body wrench, result (``memory`` passed on)."""
    tau, e1, e2, s, r, S = vectors
    if adapt and k1 != 0.0:
        w_next, rejected = _update(w, k1, hjb, omega, dt, limit)
    else:
        w_next, rejected = tuple(w), False
    wrench, sat = body_wrench(plants.slave, plants.wrench_limit, x_slave, tau, f_m)
    state = ControllerState(w_next, memory)
    return StepResult(
        wrench, tau, e1, e2, s, r, S, cost, critic, hjb, state, guard, sat, rejected, tuple(omega),
    )  # fmt: skip


@dataclass(frozen=True)
class OsmAdp:
    """Optimal-sliding-mode ADP controller (paper Section 3.2, Eqs. (17)-(31); note §4).

    Per DOF i (all matrices diagonal)::

        s = K E1 + E2,  z = s / rho(t),  S = artanh(z),  M_i = 1 / (rho (1 - z^2))
        Theta = M S W / (gamma r),  tau = -gamma tanh(Theta)                      (28)
        U = S^T Q1 S + sum gamma^2 r (2 Theta tanh(Theta) + ln sech^2(Theta))      (21), (24)
        h = K E2 + a_S - a_M,  Mbar = 2 S M
        H = S^T Q1 S + W^T Mbar h + sum r gamma^2 ln sech^2(Theta)                (29)
        omega = dH/dW = Mbar (h + tau),  W_dot = -k1 H omega / (1 + omega^T omega)^2   (31)

    With ``sdot="exact"``, ``h`` also carries ``-s rho_dot / rho``.

    Two ablations are the same law with one part switched off: ``learn=False`` (``osm_adp_fixed``)
    holds the critic weights at ``W0`` (k1 = 0); ``mapping=False`` (``osm_adp_noppc``) drops the
    prescribed-performance mapping, ``S = s`` and ``M_i = 1`` (rho is still computed and reported,
    so the envelope can be checked, but it no longer enters the law and the guard never acts).
    """

    params: OsmAdpParams
    plants: Plants
    dt: float
    name: str = field(default="osm_adp")
    learn: bool = True
    mapping: bool = True
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState(tuple(self.params.W0))

    def __post_init__(self) -> None:
        p = self.params
        # Per-DOF constants of the hot loop, computed once.
        dof = tuple(
            (p.K[i], p.gamma[i], p.Q1[i], p.rho0[i] - p.rho_inf[i], p.rho_inf[i], p.mu[i],
             p.gamma[i] ** 2 * p.R1[i], 1.0 / (p.gamma[i] * p.R1[i]))
            for i in range(5)
        )  # fmt: skip
        object.__setattr__(self, "_dof", dof)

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
        w = state.weights
        tau, s_out, r_out, S_out, omega, cost, critic, hjb, guard = osm_adp_law(
            t, e1, e2, da, w, self._dof, self.mapping, self.params.sdot == "exact" and self.mapping
        )
        k1 = self.params.k1 if self.learn else 0.0
        return _finish(
            self.plants, k1, self.params.weight_limit, self.dt, adapt, x_slave, w, f_m,
            (tau, e1, e2, s_out, r_out, S_out), cost, critic, hjb, guard, omega,
        )  # fmt: skip


Law = tuple[Vec5, Vec5, Vec5, Vec5, Vec5, float, float, float, bool]
"""What a law kernel returns: ``tau, s, rho, S, omega`` (5 floats each), ``U, J, H``, guard."""


def osm_adp_law(
    t: float,
    e1: Vec5,
    e2: Vec5,
    da: Vec5,
    w: Sequence[float],
    dof: tuple[tuple[float, ...], ...],
    mapping: bool,
    exact: bool,
) -> Law:
    """The law of :class:`OsmAdp` at one sample (its docstring), DOF by DOF (:func:`osm_adp_dof`).

    ``dof`` is :attr:`OsmAdp._dof`; U, J and H are summed over the DOFs in order x .. psi.
    """
    s0, r0, S0, t0, o0, u0, j0, h0, g0 = osm_adp_dof(t, e1[0], e2[0], da[0], w[0], dof[0], mapping, exact)
    s1, r1, S1, t1, o1, u1, j1, h1, g1 = osm_adp_dof(t, e1[1], e2[1], da[1], w[1], dof[1], mapping, exact)
    s2, r2, S2, t2, o2, u2, j2, h2, g2 = osm_adp_dof(t, e1[2], e2[2], da[2], w[2], dof[2], mapping, exact)
    s3, r3, S3, t3, o3, u3, j3, h3, g3 = osm_adp_dof(t, e1[3], e2[3], da[3], w[3], dof[3], mapping, exact)
    s4, r4, S4, t4, o4, u4, j4, h4, g4 = osm_adp_dof(t, e1[4], e2[4], da[4], w[4], dof[4], mapping, exact)
    return ((t0, t1, t2, t3, t4), (s0, s1, s2, s3, s4), (r0, r1, r2, r3, r4), (S0, S1, S2, S3, S4),
            (o0, o1, o2, o3, o4), 0.0 + u0 + u1 + u2 + u3 + u4, 0.0 + j0 + j1 + j2 + j3 + j4,
            0.0 + h0 + h1 + h2 + h3 + h4, g0 or g1 or g2 or g3 or g4)  # fmt: skip


def osm_adp_dof(
    t: float, a: float, b: float, d: float, wi: float, row: tuple[float, ...], mapping: bool, exact: bool
) -> tuple[float, float, float, float, float, float, float, float, bool]:
    """One DOF of :class:`OsmAdp`: ``(s, rho, S, tau, omega, U_i, J_i, H_i, guard_i)``.

    ``a, b, d``: E1, E2 and a_S - a_M of the DOF; ``wi`` its weight; ``row`` its row of ``_dof``.
    """
    k, g, q, drho, rinf, mu, g2r, inv_gr = row
    si = k * a + b
    decay = drho * exp(-mu * t)
    rh = decay + rinf
    if mapping:
        # Eqs. (19)-(20); the envelope guard clamps z so artanh stays finite (note §6).
        Si, mi, guard = map_surface(si, rh)
    else:
        Si, mi, guard = si, 1.0, False
    th = mi * Si * wi * inv_gr
    # tanh rounds to exactly 1 past |x| ~ 19; capping keeps |tau| < gamma true in floating point.
    tt = tanh(th if -_THETA_CAP < th < _THETA_CAP else copysign(_THETA_CAP, th))
    ax = abs(th)
    ls = -2.0 * (ax + log1p(exp(-2.0 * ax)) - _LN2)  # ln sech^2, stable for large |th|
    taui = -g * tt
    hi = k * b + d
    if exact:
        hi += si * mu * decay / rh  # -s rho_dot / rho
    mbar = 2.0 * Si * mi
    qs = q * Si * Si
    return (si, rh, Si, taui, mbar * (hi + taui), qs + g2r * (2.0 * th * tt + ls), wi * Si * Si,
            qs + wi * mbar * hi + g2r * ls, guard)  # fmt: skip


_NEWTON_TOL = 1e-9
"""|dz| below which the implicit policy's Newton iteration stops; one more evaluation follows, so
the root is exact to ~1e-16 (quadratic convergence)."""
_NEWTON_MAX = 60


def sampled_law(
    t: float,
    dt: float,
    e1: Vec5,
    e2: Vec5,
    da: Vec5,
    w: Sequence[float],
    dof: tuple[tuple[float, ...], ...],
    exact: bool,
) -> Law:
    """The law of :class:`OsmAdpSampled` at one sample (its docstring), DOF by DOF (:func:`sampled_dof`)."""
    s0, r0, S0, t0, o0, u0, j0, h0, g0 = sampled_dof(t, dt, e1[0], e2[0], da[0], w[0], dof[0], exact)
    s1, r1, S1, t1, o1, u1, j1, h1, g1 = sampled_dof(t, dt, e1[1], e2[1], da[1], w[1], dof[1], exact)
    s2, r2, S2, t2, o2, u2, j2, h2, g2 = sampled_dof(t, dt, e1[2], e2[2], da[2], w[2], dof[2], exact)
    s3, r3, S3, t3, o3, u3, j3, h3, g3 = sampled_dof(t, dt, e1[3], e2[3], da[3], w[3], dof[3], exact)
    s4, r4, S4, t4, o4, u4, j4, h4, g4 = sampled_dof(t, dt, e1[4], e2[4], da[4], w[4], dof[4], exact)
    return ((t0, t1, t2, t3, t4), (s0, s1, s2, s3, s4), (r0, r1, r2, r3, r4), (S0, S1, S2, S3, S4),
            (o0, o1, o2, o3, o4), 0.0 + u0 + u1 + u2 + u3 + u4, 0.0 + j0 + j1 + j2 + j3 + j4,
            0.0 + h0 + h1 + h2 + h3 + h4, g0 or g1 or g2 or g3 or g4)  # fmt: skip


def sampled_dof(
    t: float, dt: float, a: float, b: float, d: float, wi: float, row: tuple[float, ...], exact: bool
) -> tuple[float, float, float, float, float, float, float, float, bool]:
    """One DOF of :class:`OsmAdpSampled`: ``(s, rho, S, tau, omega, U_i, J_i, H_i, guard_i)`` (as
    :func:`osm_adp_dof`; ``row`` its row of ``OsmAdpSampled._dof``)."""
    k, g, q, drho, rinf, mu, g2r, inv_gr, beta, half_k_dt2, decay_dt, rfloor = row
    si = k * a + b
    decay = drho * exp(-mu * t)
    rh = decay + rinf
    Si, mi, guard = map_surface(si, rh)
    hi = k * b + d
    # The implicit policy: F(z+) = rho+ z+ + beta g tanh(A Psi(z+)) - c = 0 with
    # Psi = artanh(z)/(1 - z^2), A = W / (g r rho+); F is increasing in z+ for W >= 0.
    rh1 = decay * decay_dt + rinf
    c = si + dt * hi + half_k_dt2 * d
    aa = wi * inv_gr / rh1
    if rfloor < rinf:
        # Gain floor: the small-signal gain W/(r rho^2) of the bound rho - rho_inf + rfloor, so a
        # looser final bound keeps the steady-state gain of gain_bound; the transient, where the two
        # bounds are nearly equal, is unchanged (docs/sampled-osm-adp.md §3b).
        rg1 = rh1 - rinf + rfloor
        aa *= (rh1 / rg1) * (rh1 / rg1)
    bg = beta * g
    zp = c / (rh1 + bg * aa)  # the root of the linearised F: exact near s = 0
    if zp >= Z_MAX or zp <= -Z_MAX:
        zp = Z_MAX if zp > 0.0 else -Z_MAX
    lo, hi_z = -Z_MAX, Z_MAX
    # |tanh| < 1: beyond these c no root lies inside the clamp (the bound is out of reach).
    reach = rh1 * Z_MAX + bg
    iters = _NEWTON_MAX
    if not -reach < c < reach:
        zp, iters = (Z_MAX if c > 0.0 else -Z_MAX), 0
    for _ in range(iters):
        om = 1.0 - zp * zp
        at = atanh(zp)
        x = aa * at / om
        tt = tanh(x if -_THETA_CAP < x < _THETA_CAP else copysign(_THETA_CAP, x))
        f = rh1 * zp + bg * tt - c
        if f > 0.0:
            hi_z = zp
        else:
            lo = zp
        fp = rh1 + bg * aa * (1.0 - tt * tt) * (1.0 + 2.0 * zp * at) / (om * om)
        dz = f / fp if fp > 0.0 else 1.0
        if -_NEWTON_TOL < dz < _NEWTON_TOL:
            zp -= dz
            break
        zp -= dz
        if not lo < zp < hi_z:  # Newton left the bracket: bisect instead
            zp = 0.5 * (lo + hi_z)
    if zp >= Z_MAX or zp <= -Z_MAX:
        guard = True
    th = aa * atanh(zp) / (1.0 - zp * zp)
    tt = tanh(th if -_THETA_CAP < th < _THETA_CAP else copysign(_THETA_CAP, th))
    ax = abs(th)
    ls = -2.0 * (ax + log1p(exp(-2.0 * ax)) - _LN2)
    taui = -g * tt
    if exact:
        hi += si * mu * decay / rh
    mbar = 2.0 * Si * mi
    qs = q * Si * Si
    phi = g2r * (2.0 * th * tt + ls)
    om_i = mbar * (hi + taui)
    return si, rh, Si, taui, om_i, qs + phi, wi * Si * Si, qs + phi + wi * om_i, guard




@dataclass(frozen=True)
class OsmAdpSampled:
    """OSM-ADP made stable under zero-order hold: the paper's policy, evaluated implicitly.

    Same surface, performance mapping, critic, tanh-bounded policy and weight law as
    :class:`OsmAdp` (Eqs. (17)-(31)); only the policy is evaluated at the *end* of the sample
    instead of its start (an implicit, backward-Euler discretisation of the closed loop, the
    remedy of Acary & Brogliato 2010 for sampled sliding modes; derivation and measurements in
    ``docs/sampled-osm-adp.md``). Per DOF, with the held input tau over ``[t_k, t_k + dt)`` and the
    drift ``d = a_S - a_M`` taken as constant over the sample::

        s+(tau) = s_k + dt (K E2 + d + tau) + K (d + tau) dt^2 / 2      (exact for constant d)
        z+ = s+ / rho(t_k + dt),  Theta+ = W artanh(z+) / (gamma r rho(t_k + dt) (1 - z+^2))
        tau = -gamma tanh(Theta+)                                         (28) at s+

    a scalar equation in z+ solved by safeguarded Newton. Where ``rho_inf > gain_bound``, Theta+ is
    multiplied by ``(rho+ / rho_g+)^2`` with ``rho_g = rho - rho_inf + gain_bound``: the small-signal gain
    becomes that of the bound rho_g, so a looser envelope does not loosen steady-state tracking (the
    implicit law is stable for every gain), while in the transient rho_g ~ rho changes nothing.
    Near s = 0 it gives
    ``s_{k+1} = (s_k + dt h) / (1 + lambda dt)`` with ``lambda = W / (r rho^2)``: one real pole in
    (0, 1) for every lambda > 0, where the explicit law's pole ``1 - lambda dt`` leaves the unit
    circle at ``lambda dt = 2`` (note §8). If even ``tau = -+gamma`` cannot bring s+ inside
    ``Z_MAX rho(t_k + dt)`` the bound is unreachable in one sample: z+ is clamped there (guard).

    Cost, critic and weight law use S, M at t_k as in :class:`OsmAdp`; the HJB residual is the
    Hamiltonian of the applied input, ``H = S'Q1 S + Phi(tau) + W' Mbar (h + tau)``, so that
    ``omega = Mbar (h + tau)`` is exactly ``dH/dW``; it equals the paper's H when tau is the
    explicit policy.
    """

    params: OsmAdpParams
    plants: Plants
    dt: float
    name: str = field(default="osm_adp_sampled")
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState(tuple(self.params.W0))

    def __post_init__(self) -> None:
        p, dt = self.params, self.dt
        dof = tuple(
            (p.K[i], p.gamma[i], p.Q1[i], p.rho0[i] - p.rho_inf[i], p.rho_inf[i], p.mu[i],
             p.gamma[i] ** 2 * p.R1[i], 1.0 / (p.gamma[i] * p.R1[i]),
             dt * (1.0 + 0.5 * p.K[i] * dt), 0.5 * p.K[i] * dt * dt, math.exp(-p.mu[i] * dt),
             min(p.rho_inf[i], p.gain_bound[i]))
            for i in range(5)
        )  # fmt: skip
        object.__setattr__(self, "_dof", dof)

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
        w = state.weights
        tau, s_out, r_out, S_out, omega, cost, critic, hjb, guard = sampled_law(
            t, self.dt, e1, e2, da, w, self._dof, self.params.sdot == "exact"
        )
        return _finish(
            self.plants, self.params.k1, self.params.weight_limit, self.dt, adapt, x_slave, w, f_m,
            (tau, e1, e2, s_out, r_out, S_out), cost, critic, hjb, guard, omega,
        )  # fmt: skip


def adp_law(
    t: float, e1: Vec5, e2: Vec5, da: Vec5, w: Sequence[float], dof: tuple[tuple[float, ...], ...]
) -> tuple[Vec5, Vec5, Vec5, Vec5, tuple[float, ...], float, float, float, bool]:
    """The law of :class:`Adp` at one sample (its docstring): as :data:`Law`, with omega of 10
    (``d sigma / dE1_i E_dot``-parts first, as W)."""
    t0, a0, b0, s0, r0, S0, u0, j0, g0 = adp_dof(t, e1[0], e2[0], da[0], w[0], w[5], dof[0])
    t1, a1, b1, s1, r1, S1, u1, j1, g1 = adp_dof(t, e1[1], e2[1], da[1], w[1], w[6], dof[1])
    t2, a2, b2, s2, r2, S2, u2, j2, g2 = adp_dof(t, e1[2], e2[2], da[2], w[2], w[7], dof[2])
    t3, a3, b3, s3, r3, S3, u3, j3, g3 = adp_dof(t, e1[3], e2[3], da[3], w[3], w[8], dof[3])
    t4, a4, b4, s4, r4, S4, u4, j4, g4 = adp_dof(t, e1[4], e2[4], da[4], w[4], w[9], dof[4])
    omega = (a0, a1, a2, a3, a4, b0, b1, b2, b3, b4)
    cost = 0.0 + u0 + u1 + u2 + u3 + u4
    hjb = cost
    for i in range(10):
        hjb += w[i] * omega[i]
    return ((t0, t1, t2, t3, t4), (s0, s1, s2, s3, s4), (r0, r1, r2, r3, r4), (S0, S1, S2, S3, S4), omega,
            cost, 0.0 + j0 + j1 + j2 + j3 + j4, hjb, g0 or g1 or g2 or g3 or g4)  # fmt: skip


def adp_dof(
    t: float, a: float, b: float, d: float, wa: float, wb: float, row: tuple[float, ...]
) -> tuple[float, float, float, float, float, float, float, float, bool]:
    """One DOF of :class:`Adp`: ``(tau, omega_a, omega_b, s, rho, S, U_i, J_i, guard_i)``.

    ``wa, wb``: the weights of ``E1_i^2/2 + E2_i^2/2`` and ``E1_i E2_i``; ``row``: ``Adp._dof[i]``.
    """
    g, r, half_inv_r, qa, qb, k, drho, rinf, mu = row
    taui = -(wa * b + wb * a) * half_inv_r
    taui = g if taui > g else (-g if taui < -g else taui)
    bd = taui + d
    # Diagnostics only: the OSM-ADP surface and bound, for drawing both methods alike.
    si = k * a + b
    rh = drho * exp(-mu * t) + rinf
    S, _, guard = map_surface(si, rh)
    return (taui, a * b + b * bd, b * b + a * bd, si, rh, S, qa * a * a + qb * b * b + r * taui * taui,
            wa * 0.5 * (a * a + b * b) + wb * a * b, guard)  # fmt: skip


@dataclass(frozen=True)
class Adp:
    """Conventional single-critic ADP on the error state (paper Section 3.1; note §5).

    ::

        sigma(E) = [E1_i^2/2 + E2_i^2/2 (i = 1..5), E1_i E2_i (i = 1..5)],  J = W^T sigma
        tau_i = clip(-(W_i E2_i + W_{5+i} E1_i) / (2 r_i), ±gamma_i)               (16)
        U = E^T Q E + tau^T R tau,  omega = grad_sigma E_dot,  H = U + W^T omega
        W_dot = -k1 H omega / (1 + omega^T omega)^2

    ``s``, ``rho`` and ``S`` are reported with the OSM-ADP surface and bound (``surface``) so both
    methods can be drawn against the same envelope; they do not enter this control law.
    """

    params: AdpParams
    plants: Plants
    dt: float
    surface: OsmAdpParams
    name: str = field(default="adp")
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState(tuple(self.params.W0))

    def __post_init__(self) -> None:
        p, sp = self.params, self.surface
        dof = tuple(
            (
                p.gamma[i],
                p.R[i],
                0.5 / p.R[i],
                p.Q[i],
                p.Q[5 + i],
                sp.K[i],
                sp.rho0[i] - sp.rho_inf[i],
                sp.rho_inf[i],
                sp.mu[i],
            )
            for i in range(5)
        )
        object.__setattr__(self, "_dof", dof)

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
        p = self.params
        e1, e2, da, f_m = _errors(self.plants, x_master, x_slave, master_accel, ref)
        w = state.weights
        tau, s_out, r_out, S_out, omega, cost, critic, hjb, guard = adp_law(t, e1, e2, da, w, self._dof)
        return _finish(
            self.plants, p.k1, p.weight_limit, self.dt, adapt, x_slave, w, f_m,
            (tau, e1, e2, s_out, r_out, S_out), cost, critic, hjb, guard, omega,
        )  # fmt: skip
