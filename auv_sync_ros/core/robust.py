"""``osm_adp_robust``: OSM-ADP made to survive the sea (issue 22; derivation in ``docs/robust-at-sea.md``).

The paper's structure is kept: sliding surface ``s = K E1 + E2`` (17), bound ``rho(t)`` (18),
mapping ``S = artanh(s / rho)`` (19)-(20), critic ``J = W' phi(S)``, tanh-bounded policy (28) and
the normalized weight law (29)-(31) with the ``osm_adp.*`` gains. Five things are added, per DOF,
each of which can be switched off (the ablations ``osm_adp_robust_no_*``):

1. **Extended-state observer** (Han 2009; discrete, two measurements). On the error model
   ``E1_dot = E2``, ``E2_dot = tau + d + delta`` (``d = a_S - a_M`` the model's drift, ``delta``
   all that the model misses: current, waves, mismatch, the error of AUV-M's acceleration
   estimate), with ``u = tau + d`` held over the sample::

       predict  p1 = x1 + dt x2 + dt^2 (u + x3) / 2,   p2 = x2 + dt (u + x3)
       correct  x1 = p1 + l1 (E1m - p1),  x2 = p2 + l2 (E2m - p2),  x3 = x3 + l3 (E2m - p2)

   ``l2 = 1 - p^2``, ``l3 = (1 - p)^2 / dt`` with ``p = exp(-omega_o dt)`` put both poles of the
   (x2, x3) error dynamics at ``p`` (bandwidth ``robust.observer_bandwidth``); ``l1 = 1 - exp(-omega_1
   dt)`` (``robust.position_bandwidth``) is a complementary filter on E1 driven by x2.
   ``no_filter``: ``x1 = E1m``, ``x2 = E2m`` (l1 = l2 = 1; x3 then a first-order disturbance observer
   of bandwidth omega_o, Chen 2000). ``no_dob``: x3 = 0 (l3 = 0).
2. **Compensation**: the policy is ``tau = -gamma tanh(Theta + artanh(q))``, ``q = clip((d + x3) /
   gamma, +-robust.compensation_limit)``: at ``Theta = 0`` it is exactly ``-(d + x3)``, and
   ``|tau| < gamma`` always. (The paper's law has no feed-forward: it rejects d with its gain.)
   Over the funnel's transient the compensation is ramped in, ``(d + x3) sigma(t)`` with the
   smoothstep ``sigma = x^2 (3 - 2 x)``, ``x = min(t / robust.compensation_ramp, 1)``: while AUV-S
   closes its initial offset at full force, d holds its Munk moments ``(m11 - m33) u w`` and
   ``(m22 - m11) u v`` (~70 N m at 1.2 m/s); cancelling them doubles the paper's peak moments on
   the nominal mission, whereas the wide bound lets the paper's law ride them out.
3. **Noise-aware gain**: ``Theta = c W S M / (gamma r)`` with ``c = (rho_e / max(rho_e, rho_g))^2``
   (``rho_g = robust.gain_bound``): the small-signal gain ``W / (r max(rho_e, rho_g)^2)`` is capped at
   ``W / (r rho_g^2)`` (56 1/s at 0.3 on x y z, 20 1/s at 0.5 on theta psi, instead of the paper's
   125 1/s at rho = 0.2, which passes 100 Hz noise to the command). ``no_gain_cap``: c = 1.
4. **Pitch safety**: AUV-M's pitch is clamped to ``+-robust.pitch_limit`` and its pitch rate to
   ``+-robust.pitch_rate_limit`` before the pitch error is formed (beyond the pitch limit the
   reference rate is 0): AUV-S is never asked to follow AUV-M (or the link's prediction of it)
   towards the model's 85 deg, and is pulled back to the limit if it gets there. ``no_pitch``: no
   clamp.
5. **Graceful envelope**: the bound the law uses is ``rho_e = rho + w``, ``w >= 0`` widened at once
   to keep ``|s| <= z_w rho_e`` (``z_w = robust.widen_threshold``) and relaxed back towards the
   specified bound with time constant ``robust.recovery_time``:
   ``w_k = max(|s| / z_w - rho, w_{k-1} exp(-dt / T_r), 0)``, and 0 again (recovered) once the
   decayed width is below 0.1 % of rho_inf. The mapping's gain
   ``1 / (rho_e (1 - z^2))`` stays bounded where the specified envelope is out of reach (the
   paper's saturates and chatters there). Reported: ``guard`` is True while w > 0 (or the mapping
   clamped); ``rho`` is the *specified* bound, so the envelope metrics judge the specification.
   ``no_widen``: w = 0 (the paper's guard clamp only).

The reported ``s`` (and ``e1``, ``e2``) are the raw ones of the measured states, as the paper's
controller reports them (the monitor checks them); ``S`` is of the filtered surface. Cost, critic,
HJB residual and weight law are the paper's at the filtered surface, the HJB residual being the
Hamiltonian of the applied input (as ``osm_adp_sampled``), so ``omega = dH/dW`` exactly.

6. **Weight projection**: after the paper's update the critic weights are projected onto
   ``[robust.weight_floor, weight_limit]``: under noise the HJB residual's gradient can drive a weight
   through zero, and a negative weight reverses the policy (note §6: nothing keeps W positive; a
   harsh run diverged to 72 m in y so).

Memory (``ControllerState.memory``, 26 floats): x1, x2, x3, w, u of the last sample (5 each, DOF
order), and a started flag.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from math import atanh, copysign, exp, log1p, tanh
from typing import Any

import numpy as np

from auv_sync_ros.core.controllers import (
    _LN2,
    _THETA_CAP,
    ControllerState,
    OsmAdpParams,
    Plants,
    StepResult,
    Vec5,
    _errors,
    _finish,
)
from auv_sync_ros.core.performance import map_surface
from auv_sync_ros.core.schema import param, validate

_BW: dict[str, Any] = dict(unit="1/s", lo=0.0, lo_open=True, hi=1000.0)

MEMORY = 26
"""Floats of the robust law's memory (module docstring)."""

ABLATIONS = ("no_dob", "no_filter", "no_gain_cap", "no_pitch", "no_widen")
"""The variant's parts that can be switched off; controller ``osm_adp_robust_<ablation>``."""

ROBUST_CONTROLLERS = ("osm_adp_robust", *(f"osm_adp_robust_{a}" for a in ABLATIONS))
"""The names :func:`make_robust` builds."""


@dataclass(frozen=True)
class RobustParams:
    """What ``osm_adp_robust`` adds to the ``osm_adp`` gains (``docs/robust-at-sea.md``)."""

    observer_bandwidth: Vec5 = param(
        (3.0,) * 5, "double pole of the extended-state observer of E2 and the disturbance", **_BW
    )
    position_bandwidth: Vec5 = param(
        (3.0, 3.0, 3.0, 1.0, 1.0), "bandwidth of the complementary filter on E1 (driven by the observed E2)",
        **_BW,
    )
    gain_bound: Vec5 = param(
        (0.3, 0.3, 0.3, 0.5, 0.5), "the policy's small-signal gain is capped at W / (r gain_bound^2)",
        unit="m/s, m/s, m/s, rad/s, rad/s", lo=0.0, lo_open=True, hi=100.0,
    )  # fmt: skip
    compensation_limit: float = param(
        0.9, "largest share of gamma the disturbance compensation may take", unit="1",
        lo=0.0, hi=1.0, hi_open=True,
    )  # fmt: skip
    compensation_ramp: float = param(
        10.0, "the compensation is ramped in over [0, this] by a smoothstep of t (the funnel's transient, "
        "where the paper's law alone keeps the moments small)", unit="s", lo=0.0, hi=1e4,
    )  # fmt: skip
    pitch_limit: float = param(
        math.radians(30.0), "AUV-M's pitch is clamped to +-this before the pitch error is formed",
        unit="rad", lo=0.0, lo_open=True, hi=math.radians(85.0), hi_open=True,
    )  # fmt: skip
    pitch_rate_limit: float = param(
        0.3, "and AUV-M's pitch rate to +-this (the link's prediction can run away in pitch)",
        unit="rad/s", lo=0.0, lo_open=True, hi=100.0,
    )  # fmt: skip
    weight_floor: float = param(
        1.0, "critic weights are projected onto [floor, osm_adp.weight_limit] after each update (the "
        "paper's law lets a weight change sign under noise, and the policy's sign with it)", unit="1",
        lo=0.0, lo_open=True, hi=1e4,
    )  # fmt: skip
    widen_threshold: float = param(
        0.9, "the bound is widened to keep |s| <= this x the bound the law uses", unit="1",
        lo=0.0, lo_open=True, hi=0.999,
    )  # fmt: skip
    recovery_time: float = param(
        5.0, "time constant of the widened bound's return to the specified one", unit="s",
        lo=0.0, lo_open=True, hi=1e4,
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "robust.")


def robust_law(
    t: float,
    dt: float,
    x_m: Sequence[float],
    e1: Vec5,
    e2: Vec5,
    da: Vec5,
    w: Sequence[float],
    mem: Sequence[float],
    dof: tuple[tuple[float, ...], ...],
) -> Any:
    """The law of :class:`OsmAdpRobust` at one sample: ``tau, s, rho, S, omega, U, J, H, guard, memory``.

    ``x_m``: AUV-M's state as given (for the pitch clamp); ``e1, e2, da`` of :func:`_errors`;
    ``mem`` the 26 floats of the module docstring; ``dof`` :attr:`OsmAdpRobust._dof`.
    """
    first = mem[25] == 0.0
    # Pitch safety: the pitch error against AUV-M's pitch clamped to +-lim and its rate to +-qlim
    # (row 3's last two entries; 0: off).
    lim, qlim = dof[3][15], dof[3][16]
    b3 = e1[3]
    c3 = e2[3]
    if lim > 0.0:
        qm = x_m[8]
        if x_m[3] > lim:
            b3, qm = e1[3] + x_m[3] - lim, 0.0
        elif x_m[3] < -lim:
            b3, qm = e1[3] + x_m[3] + lim, 0.0
        if qm > qlim:
            qm = qlim
        elif qm < -qlim:
            qm = -qlim
        c3 = e2[3] + x_m[8] - qm
    s0, r0, S0, t0, o0, u0, j0, h0, g0, a0, b0, q0, w0, v0 = robust_dof(
        t, dt, e1[0], e2[0], e1[0], e2[0], da[0], w[0], mem[0], mem[5], mem[10], mem[15],
        mem[20], first, dof[0])
    s1, r1, S1, t1, o1, u1, j1, h1, g1, a1, b1, q1, w1, v1 = robust_dof(
        t, dt, e1[1], e2[1], e1[1], e2[1], da[1], w[1], mem[1], mem[6], mem[11], mem[16],
        mem[21], first, dof[1])
    s2, r2, S2, t2, o2, u2, j2, h2, g2, a2, b2, q2, w2, v2 = robust_dof(
        t, dt, e1[2], e2[2], e1[2], e2[2], da[2], w[2], mem[2], mem[7], mem[12], mem[17],
        mem[22], first, dof[2])
    s3, r3, S3, t3, o3, u3, j3, h3, g3, a3, bb3, q3, w3, v3 = robust_dof(
        t, dt, e1[3], e2[3], b3, c3, da[3], w[3], mem[3], mem[8], mem[13], mem[18],
        mem[23], first, dof[3])
    s4, r4, S4, t4, o4, u4, j4, h4, g4, a4, b4, q4, w4, v4 = robust_dof(
        t, dt, e1[4], e2[4], e1[4], e2[4], da[4], w[4], mem[4], mem[9], mem[14], mem[19],
        mem[24], first, dof[4])
    memory = (a0, a1, a2, a3, a4, b0, b1, b2, bb3, b4, q0, q1, q2, q3, q4, w0, w1, w2, w3, w4,
              v0, v1, v2, v3, v4, 1.0)  # fmt: skip
    return ((t0, t1, t2, t3, t4), (s0, s1, s2, s3, s4), (r0, r1, r2, r3, r4), (S0, S1, S2, S3, S4),
            (o0, o1, o2, o3, o4), 0.0 + u0 + u1 + u2 + u3 + u4, 0.0 + j0 + j1 + j2 + j3 + j4,
            0.0 + h0 + h1 + h2 + h3 + h4, g0 or g1 or g2 or g3 or g4, memory)  # fmt: skip


def project_weights(w: Any, lo: float) -> Any:
    """``w`` with every weight below ``lo`` raised to it (a copy; the projection of the weight law)."""
    out = w.copy()
    for i in range(len(out)):
        out[i] = max(out[i], lo)
    return out


def robust_dof(
    t: float, dt: float, a: float, b: float, am: float, bm: float, d: float, wi: float,
    x1: float, x2: float, x3: float, wd: float, up: float, first: bool, row: tuple[float, ...],
) -> tuple[float, float, float, float, float, float, float, float, bool, float, float, float, float,
           float]:  # fmt: skip
    """One DOF of :func:`robust_law`: ``(s, rho, S, tau, omega, U_i, J_i, H_i, guard_i, x1, x2, x3, w, u)``.

    ``a, b``: the raw E1, E2 (reported); ``am, bm``: the ones the law uses (pitch-clamped on theta);
    ``d``: a_S - a_M; ``x1..up``: this DOF's memory; ``row``: its row of ``OsmAdpRobust._dof``.
    """
    k, g, q, drho, rinf, mu, g2r, inv_gr, l1, l2, l3, rg, zw, rec, comp, _, _, ramp = row
    decay = drho * exp(-mu * t)
    rh = decay + rinf
    if first:
        x1, x2, x3 = am, bm, 0.0
    else:
        p1 = x1 + dt * x2 + 0.5 * dt * dt * (up + x3)
        p2 = x2 + dt * (up + x3)
        ev = bm - p2
        x1 = p1 + l1 * (am - p1)
        x2 = p2 + l2 * ev
        x3 = x3 + l3 * ev
    si = k * x1 + x2
    if zw > 0.0:
        # Widen at once to keep |s| <= zw rho_e; relax back with exp(-dt / T_r) per sample.
        need = abs(si) / zw - rh
        wd = wd * rec
        if wd < 1e-3 * rinf:  # recovered: the specified bound again
            wd = 0.0
        wd = max(wd, need)
    re = rh + wd
    Si, mi, guard = map_surface(si, re)
    c = 1.0
    if re < rg:
        c = (re / rg) * (re / rg)
    th = c * mi * Si * wi * inv_gr
    ff = (d + x3) / g
    if t < ramp:
        xr = t / ramp
        ff = ff * xr * xr * (3.0 - 2.0 * xr)
    if ff > comp:
        ff = comp
    elif ff < -comp:
        ff = -comp
    tht = th + atanh(ff)
    tt = tanh(tht if -_THETA_CAP < tht < _THETA_CAP else copysign(_THETA_CAP, tht))
    ax = abs(tht)
    ls = -2.0 * (ax + log1p(exp(-2.0 * ax)) - _LN2)  # ln sech^2, stable for large |x|
    taui = -g * tt
    hi = k * x2 + d + x3
    mbar = 2.0 * Si * mi
    qs = q * Si * Si
    phi = g2r * (2.0 * tht * tt + ls)
    om_i = mbar * (hi + taui)
    return (k * a + b, rh, Si, taui, om_i, qs + phi, wi * Si * Si, qs + phi + wi * om_i,
            guard or wd > 0.0, x1, x2, x3, wd, taui + d)  # fmt: skip


@dataclass(frozen=True)
class OsmAdpRobust:
    """OSM-ADP with an extended-state observer, compensation, a capped gain, pitch safety and a
    widening envelope (module docstring); each part can be switched off (the ablations)."""

    params: OsmAdpParams
    robust: RobustParams
    plants: Plants
    dt: float
    name: str = field(default="osm_adp_robust")
    dob: bool = True
    filtering: bool = True
    gain_cap: bool = True
    pitch: bool = True
    widen: bool = True
    _dof: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def initial_state(self) -> ControllerState:
        return ControllerState(tuple(self.params.W0), (0.0,) * MEMORY)

    def __post_init__(self) -> None:
        p, r, dt = self.params, self.robust, self.dt
        rows = []
        for i in range(5):
            po = math.exp(-r.observer_bandwidth[i] * dt)
            if self.filtering:
                l1 = 1.0 - math.exp(-r.position_bandwidth[i] * dt)
                l2, l3 = 1.0 - po * po, (1.0 - po) ** 2 / dt
            else:  # measured E1, E2; x3 a first-order disturbance observer of bandwidth omega_o
                l1, l2, l3 = 1.0, 1.0, (1.0 - po) / dt
            rows.append((
                p.K[i], p.gamma[i], p.Q1[i], p.rho0[i] - p.rho_inf[i], p.rho_inf[i], p.mu[i],
                p.gamma[i] ** 2 * p.R1[i], 1.0 / (p.gamma[i] * p.R1[i]),
                l1, l2, l3 if self.dob else 0.0, r.gain_bound[i] if self.gain_cap else 0.0,
                r.widen_threshold if self.widen else 0.0, math.exp(-dt / r.recovery_time),
                r.compensation_limit if self.dob else 0.0, r.pitch_limit if self.pitch else 0.0,
                r.pitch_rate_limit, r.compensation_ramp,
            ))  # fmt: skip
        object.__setattr__(self, "_dof", tuple(rows))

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
        mem = state.memory if len(state.memory) == MEMORY else (0.0,) * MEMORY
        tau, s_out, r_out, S_out, omega, cost, critic, hjb, guard, mem1 = robust_law(
            t, self.dt, x_master, e1, e2, da, w, mem, self._dof
        )
        res = _finish(
            self.plants, self.params.k1, self.params.weight_limit, self.dt, adapt, x_slave, w, f_m,
            (tau, e1, e2, s_out, r_out, S_out), cost, critic, hjb, guard, omega, mem1,
        )  # fmt: skip
        projected = tuple(project_weights(np.array(res.state.weights), self.robust.weight_floor).tolist())
        return res._replace(state=ControllerState(projected, mem1))


def make_robust(
    name: str, params: OsmAdpParams, robust: RobustParams, plants: Plants, dt: float
) -> OsmAdpRobust:
    """The variant or one of its ablations, by its name in :data:`ROBUST_CONTROLLERS`."""
    off = name.removeprefix("osm_adp_robust").removeprefix("_")
    flags = {"dob": off != "no_dob", "filtering": off != "no_filter", "gain_cap": off != "no_gain_cap",
             "pitch": off != "no_pitch", "widen": off != "no_widen"}  # fmt: skip
    return OsmAdpRobust(params, robust, plants, dt, name=name, **flags)
