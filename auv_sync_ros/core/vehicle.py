"""5-DOF Fossen model of an AUV (roll neglected), body-frame and earth-frame forms, and RK4.

Conventions (equations note §1-§2, paper Section 2.1, Eqs. (1)-(4)):

* earth frame NED, body frame FRD;
* ``eta = [x, y, z, theta, psi]`` (m, rad), ``nu = [u, v, w, q, r]`` (m/s, rad/s);
* input ``tau_v = [X, Y, Z, M, N]`` (N, N·m), body frame.

Body form, Eq. (1)::

    eta_dot = R(eta) nu,           R = blkdiag(Rz(psi) Ry(theta), 1, 1/cos(theta))
    M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau_v

Earth-frame form, Eq. (4) with the signs of the note::

    eta_dd = R M^-1 tau_v + a(eta, eta_dot),   a = R_dot nu - R M^-1 (C(nu) nu + D(nu) nu + g(eta))

States are plain tuples of floats: with 5-element vectors the cost of numpy is call overhead, and
the offline simulator must run 20,000 steps of two vehicles in well under a second. Every function
here is scalar Python written out per DOF; ``test/`` checks it against independent numpy matrix
implementations of the same equations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.errors import ConfigError, ModelError

Vec5 = tuple[float, float, float, float, float]
State = tuple[float, ...]
"""10 floats: ``(x, y, z, theta, psi, u, v, w, q, r)`` (body form) or ``(eta, eta_dot)`` (earth form)."""

DOF_NAMES = ("x", "y", "z", "theta", "psi")
THETA_LIMIT = math.radians(85.0)
"""|theta| beyond which the model refuses a state: 1/cos(theta) in R is singular at 90 deg."""


@dataclass(frozen=True)
class VehicleParams:
    """Hydrodynamic parameters of one vehicle (paper Tables 1 and 2).

    Each parameter is declared on its field (:func:`~auv_sync_ros.core.schema.param`: unit,
    range, description); :func:`~auv_sync_ros.core.schema.validate` checks them and error
    messages are prefixed with ``name``.

    Parameters
    ----------
    name : str
        Label that prefixes error messages (``master``, ``slave``, or ``vehicle`` on a plant node).
    mass, inertia, linear_damping, quadratic_damping, weight, buoyancy, bg
        See their declarations below; the model assumes W = B (neutral buoyancy), as the paper does.
    """

    name: str = "vehicle"
    mass: float = param(
        1.0, "rigid-body mass m (informational: the dynamics use inertia)", unit="kg", lo=0.0, lo_open=True,
        read_only=True,
    )  # fmt: skip
    inertia: Vec5 = param(
        (1.0,) * 5, "diagonal of M with added mass, m11 m22 m33 m44 m55", unit="kg, kg, kg, kg m^2, kg m^2",
        lo=0.0, lo_open=True, read_only=True,
    )  # fmt: skip
    linear_damping: Vec5 = param(
        (1.0,) * 5, "linear damping X_u Y_v Z_w M_q N_r", unit="kg/s, kg/s, kg/s, kg m^2/s, kg m^2/s",
        lo=0.0, lo_open=True, read_only=True,
    )  # fmt: skip
    quadratic_damping: Vec5 = param(
        (1.0,) * 5, "quadratic damping X_u|u| Y_v|v| Z_w|w| M_q|q| N_r|r|",
        unit="kg/m, kg/m, kg/m, kg m^2, kg m^2", lo=0.0, read_only=True,
    )  # fmt: skip
    weight: float = param(0.0, "weight W = m g", unit="N", lo=0.0, read_only=True)
    buoyancy: float = param(0.0, "buoyancy B; must equal weight", unit="N", lo=0.0, read_only=True)
    bg: float = param(
        0.0, "metacentric height BG (restoring pitch moment BG W sin(theta))", unit="m",
        lo=0.0, read_only=True,
    )  # fmt: skip
    # Derived once: 1/m_ii, used in every derivative evaluation.
    inv_inertia: Vec5 = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = self.name
        validate(self, f"{p}.")
        if abs(self.weight - self.buoyancy) > 1e-9 * max(1.0, self.weight):
            raise ConfigError(f"{p}.buoyancy", f"must equal {p}.weight (the model is neutrally buoyant)")
        m = self.inertia
        object.__setattr__(self, "inv_inertia", (1.0 / m[0], 1.0 / m[1], 1.0 / m[2], 1.0 / m[3], 1.0 / m[4]))


def check_state(x: Sequence[float], what: str = "state") -> None:
    """Raise :class:`ModelError` unless ``x`` is 10 finite floats with |theta| < :data:`THETA_LIMIT`."""
    if len(x) != 10:
        raise ModelError(f"{what}: needs 10 values (eta, nu), got {len(x)}")
    for v in x:
        if not math.isfinite(v):
            raise ModelError(f"{what}: non-finite value {v}")
    if abs(x[3]) >= THETA_LIMIT:
        raise ModelError(
            f"{what}: |theta| = {math.degrees(abs(x[3])):.1f} deg >= {math.degrees(THETA_LIMIT):.0f} deg"
        )


def body_rhs(t: float, x: Sequence[float], u: Sequence[float], params: VehicleParams) -> State:
    """Body-frame state derivative, Eq. (1).

    Parameters
    ----------
    t : float
        Time (s); the model is time-invariant.
    x : 10 floats
        ``(eta, nu)``.
    u : 5 floats
        Body input ``tau_v = [X, Y, Z, M, N]`` (N, N·m).
    params : VehicleParams

    Returns
    -------
    tuple of 10 floats
        ``(eta_dot, nu_dot)``.
    """
    _, _, _, th, ps, uu, vv, ww, qq, rr = x
    m11, m22, m33, _, _ = params.inertia
    i1, i2, i3, i4, i5 = params.inv_inertia
    l1, l2, l3, l4, l5 = params.linear_damping
    n1, n2, n3, n4, n5 = params.quadratic_damping
    ct = math.cos(th)
    st = math.sin(th)
    cp = math.cos(ps)
    sp = math.sin(ps)
    # C(nu) nu for diagonal M and p = 0 (note §2); nu^T C nu = 0.
    c1 = m33 * ww * qq - m22 * vv * rr
    c2 = m11 * uu * rr
    c3 = -m11 * uu * qq
    c4 = (m11 - m33) * uu * ww
    c5 = (m22 - m11) * uu * vv
    return (
        cp * ct * uu - sp * vv + cp * st * ww,
        sp * ct * uu + cp * vv + sp * st * ww,
        -st * uu + ct * ww,
        qq,
        rr / ct,
        (u[0] - c1 - (l1 + n1 * abs(uu)) * uu) * i1,
        (u[1] - c2 - (l2 + n2 * abs(vv)) * vv) * i2,
        (u[2] - c3 - (l3 + n3 * abs(ww)) * ww) * i3,
        (u[3] - c4 - (l4 + n4 * abs(qq)) * qq - params.bg * params.weight * st) * i4,
        (u[4] - c5 - (l5 + n5 * abs(rr)) * rr) * i5,
    )


def body_to_earth(x: Sequence[float]) -> State:
    """``(eta, nu) -> (eta, eta_dot)`` with ``eta_dot = R(eta) nu``."""
    _, _, _, th, ps, uu, vv, ww, qq, rr = x
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    return (
        x[0], x[1], x[2], th, ps,
        cp * ct * uu - sp * vv + cp * st * ww,
        sp * ct * uu + cp * vv + sp * st * ww,
        -st * uu + ct * ww,
        qq,
        rr / ct,
    )  # fmt: skip


def earth_to_body(x: Sequence[float]) -> State:
    """``(eta, eta_dot) -> (eta, nu)`` with ``nu = R^-1 eta_dot``, ``R^-1 = blkdiag(J1^T, 1, cos(theta))``."""
    _, _, _, th, ps, xd, yd, zd, thd, psd = x
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    return (
        x[0], x[1], x[2], th, ps,
        cp * ct * xd + sp * ct * yd - st * zd,
        -sp * xd + cp * yd,
        cp * st * xd + sp * st * yd + ct * zd,
        thd,
        ct * psd,
    )  # fmt: skip


def earth_terms(x: Sequence[float], params: VehicleParams) -> tuple[Vec5, Vec5]:
    """Earth-frame velocity and drift acceleration of the body state ``x = (eta, nu)``.

    Returns
    -------
    eta_dot : 5 floats
        ``R(eta) nu``.
    a : 5 floats
        ``R_dot nu - R M^-1 (C(nu) nu + D(nu) nu + g(eta))`` (m/s², rad/s²), so that
        ``eta_dd = R M^-1 tau_v + a`` (note §2; the paper's ``C_i eta_dot + D_i eta_dot + G_i``).
    """
    _, _, _, th, ps, uu, vv, ww, qq, rr = x
    m11, m22, m33, _, _ = params.inertia
    i1, i2, i3, i4, i5 = params.inv_inertia
    l1, l2, l3, l4, l5 = params.linear_damping
    n1, n2, n3, n4, n5 = params.quadratic_damping
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    ict = 1.0 / ct
    thd = qq
    psd = rr * ict
    # Body accelerations without input: -M^-1 (C nu + D nu + g).
    b1 = -(m33 * ww * qq - m22 * vv * rr + (l1 + n1 * abs(uu)) * uu) * i1
    b2 = -(m11 * uu * rr + (l2 + n2 * abs(vv)) * vv) * i2
    b3 = -(-m11 * uu * qq + (l3 + n3 * abs(ww)) * ww) * i3
    b4 = -((m11 - m33) * uu * ww + (l4 + n4 * abs(qq)) * qq + params.bg * params.weight * st) * i4
    b5 = -((m22 - m11) * uu * vv + (l5 + n5 * abs(rr)) * rr) * i5
    cpct, spct, cpst, spst = cp * ct, sp * ct, cp * st, sp * st
    eta_dot = (
        cpct * uu - sp * vv + cpst * ww,
        spct * uu + cp * vv + spst * ww,
        -st * uu + ct * ww,
        thd,
        psd,
    )
    # R b + R_dot nu, with R_dot from d/dt of Rz(psi) Ry(theta) and of 1/cos(theta).
    a = (
        cpct * b1 - sp * b2 + cpst * b3
        + (-spct * psd - cpst * thd) * uu - cp * psd * vv + (-spst * psd + cpct * thd) * ww,
        spct * b1 + cp * b2 + spst * b3
        + (cpct * psd - spst * thd) * uu - sp * psd * vv + (cpst * psd + spct * thd) * ww,
        -st * b1 + ct * b3 - ct * thd * uu - st * thd * ww,
        b4,
        b5 * ict + rr * st * thd * ict * ict,
    )  # fmt: skip
    return eta_dot, a


def input_gain(x: Sequence[float], params: VehicleParams, tau_v: Sequence[float]) -> Vec5:
    """Earth-frame acceleration produced by the body input: ``R(eta) M^-1 tau_v``."""
    th, ps = x[3], x[4]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    i1, i2, i3, i4, i5 = params.inv_inertia
    f1, f2, f3 = tau_v[0] * i1, tau_v[1] * i2, tau_v[2] * i3
    return (
        cp * ct * f1 - sp * f2 + cp * st * f3,
        sp * ct * f1 + cp * f2 + sp * st * f3,
        -st * f1 + ct * f3,
        tau_v[3] * i4,
        tau_v[4] * i5 / ct,
    )


def body_input_for(x: Sequence[float], params: VehicleParams, accel: Sequence[float]) -> Vec5:
    """Body input producing the earth-frame acceleration ``accel``: ``M R^-1 accel`` (inverts input_gain)."""
    th, ps = x[3], x[4]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    m1, m2, m3, m4, m5 = params.inertia
    a1, a2, a3 = accel[0], accel[1], accel[2]
    return (
        m1 * (cp * ct * a1 + sp * ct * a2 - st * a3),
        m2 * (-sp * a1 + cp * a2),
        m3 * (cp * st * a1 + sp * st * a2 + ct * a3),
        m4 * accel[3],
        m5 * ct * accel[4],
    )


def earth_rhs(t: float, x: Sequence[float], u: Sequence[float], params: VehicleParams) -> State:
    """Earth-frame state derivative, Eq. (4): ``x = (eta, eta_dot)``, returns ``(eta_dot, eta_dd)``."""
    xb = earth_to_body(x)
    eta_dot, a = earth_terms(xb, params)
    g = input_gain(xb, params, u)
    return (
        eta_dot[0], eta_dot[1], eta_dot[2], eta_dot[3], eta_dot[4],
        g[0] + a[0], g[1] + a[1], g[2] + a[2], g[3] + a[3], g[4] + a[4],
    )  # fmt: skip


Rhs = Callable[[float, Sequence[float], Sequence[float], VehicleParams], State]


def rk4_step(
    f: Rhs, t: float, x: Sequence[float], u: Sequence[float], dt: float, params: VehicleParams
) -> State:
    """One classical fourth-order Runge-Kutta step of ``x_dot = f(t, x, u, params)`` with ``u`` held.

    Parameters
    ----------
    f : callable
        ``f(t, x, u, params) -> x_dot`` for a 10-element state, e.g. :func:`body_rhs`.
    t, dt : float
        Start time and step (s); ``dt > 0``.
    x : 10 floats
        State at ``t``.
    u : 5 floats
        Input held constant over ``[t, t + dt)`` (zero-order hold).
    params : VehicleParams

    Returns
    -------
    tuple of 10 floats
        State at ``t + dt``.

    Notes
    -----
    Written out per component: on 10-element states a loop or comprehension costs as much as
    the four derivative evaluations together.
    """
    h2 = 0.5 * dt
    x0, x1, x2, x3, x4, x5, x6, x7, x8, x9 = x
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = f(t, x, u, params)
    b0, b1, b2, b3, b4, b5, b6, b7, b8, b9 = f(
        t + h2,
        (
            x0 + h2 * a0,
            x1 + h2 * a1,
            x2 + h2 * a2,
            x3 + h2 * a3,
            x4 + h2 * a4,
            x5 + h2 * a5,
            x6 + h2 * a6,
            x7 + h2 * a7,
            x8 + h2 * a8,
            x9 + h2 * a9,
        ),
        u,
        params,
    )
    c0, c1, c2, c3, c4, c5, c6, c7, c8, c9 = f(
        t + h2,
        (
            x0 + h2 * b0,
            x1 + h2 * b1,
            x2 + h2 * b2,
            x3 + h2 * b3,
            x4 + h2 * b4,
            x5 + h2 * b5,
            x6 + h2 * b6,
            x7 + h2 * b7,
            x8 + h2 * b8,
            x9 + h2 * b9,
        ),
        u,
        params,
    )
    d0, d1, d2, d3, d4, d5, d6, d7, d8, d9 = f(
        t + dt,
        (
            x0 + dt * c0,
            x1 + dt * c1,
            x2 + dt * c2,
            x3 + dt * c3,
            x4 + dt * c4,
            x5 + dt * c5,
            x6 + dt * c6,
            x7 + dt * c7,
            x8 + dt * c8,
            x9 + dt * c9,
        ),
        u,
        params,
    )
    h6 = dt / 6.0
    return (
        x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0),
        x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1),
        x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2),
        x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3),
        x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4),
        x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5),
        x6 + h6 * (a6 + 2.0 * (b6 + c6) + d6),
        x7 + h6 * (a7 + 2.0 * (b7 + c7) + d7),
        x8 + h6 * (a8 + 2.0 * (b8 + c8) + d8),
        x9 + h6 * (a9 + 2.0 * (b9 + c9) + d9),
    )


def kinetic_energy(x: Sequence[float], params: VehicleParams) -> float:
    """``nu^T M nu / 2`` (J)."""
    return 0.5 * sum(m * v * v for m, v in zip(params.inertia, x[5:10], strict=True))


def plant_step(
    t: float,
    x: Sequence[float],
    u: Sequence[float],
    params: VehicleParams,
    dt: float,
    substeps: int = 1,
    current: Sequence[float] | None = None,
) -> State:
    """Advance one vehicle over one controller sample ``[t, t + dt)`` under zero-order hold.

    The one plant step: :func:`~auv_sync_ros.core.sim.simulate` and the ROS plant node both call
    it, so the offline run and the graph integrate, and refuse states, identically.

    Parameters
    ----------
    t : float
        Sample time t_k (s).
    x : 10 floats
        Body-form state ``(eta, nu)`` at ``t``, Eq. (1).
    u : 5 floats
        Body input ``tau_v = [X, Y, Z, M, N]`` (N, N·m), held over the sample.
    params : VehicleParams
    dt : float
        Sample period (s).
    substeps : int
        RK4 steps of ``dt / substeps`` each.
    current : 3 floats, optional
        Ocean current ``v_c`` (NED, m/s), constant over the sample; see Notes. The other sea
        conditions reach the plant through ``u`` (:class:`~auv_sync_ros.core.conditions.Sea`).

    Returns
    -------
    tuple of 10 floats
        State at ``t + dt``.

    Raises
    ------
    ModelError
        If the state leaves the model's domain (non-finite, or ``|theta| >=``
        :data:`THETA_LIMIT`): the vehicle cannot be simulated further.

    Notes
    -----
    With a current, Fossen's relative-velocity form (equations note §7; Handbook 2nd ed., §8.3
    and §10.3): ``nu_c = [J1(eta)^T v_c; 0; 0]``, ``nu_r = nu - nu_c``, and for an irrotational
    current constant over the sample the kinetics are those of Eq. (1) in ``nu_r``::

        M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau_v,   eta_dot = R(eta) nu_r + [v_c; 0; 0]

    so the step integrates ``(eta, nu_r)`` with :func:`body_rhs` itself, adds the exact drift
    ``v_c dt`` to the position and returns ``nu = nu_r + nu_c(eta)``: the same ODE as writing
    ``nu_dot = nu_r_dot + d/dt(J1^T) v_c``, at the nominal step's cost. With ``tau_v = 0`` and
    ``W = B`` the vehicle settles at ``nu_r = 0``: it drifts with ``eta_dot = [v_c; 0; 0]``.
    """
    try:
        if current is None:
            x = integrate(t, x, u, params, dt, substeps, False, 0.0, 0.0, 0.0)
        else:
            x = integrate(t, x, u, params, dt, substeps, True, current[0], current[1], current[2])
    except (ValueError, OverflowError):  # an infinite angle inside RK4: cos(inf)
        where = f"{params.name} state at t = {t + dt:.2f} s"
        raise ModelError(f"{where}: non-finite value in the integration") from None
    if not in_domain(x):
        check_state(x, f"{params.name} state at t = {t + dt:.2f} s")
    return tuple(x)


def integrate(
    t: float,
    x: Sequence[float],
    u: Sequence[float],
    params: VehicleParams,
    dt: float,
    substeps: int,
    drift: bool,
    vx: float,
    vy: float,
    vz: float,
) -> State:
    """The integration of :func:`plant_step` without its checks, the current ``(vx, vy, vz)`` applied
    if ``drift`` (a kernel: :mod:`auv_sync_ros.core.fast` compiles this very function)."""
    h = dt / substeps
    if drift:
        x = _relative(x, vx, vy, vz, -1.0, 0.0)
    for j in range(substeps):
        x = rk4_step(body_rhs, t + j * h, x, u, h, params)
    if drift:
        x = _relative(x, vx, vy, vz, 1.0, dt)
    return tuple(x)


def in_domain(x: Sequence[float]) -> bool:
    """Whether :func:`plant_step` accepts ``x`` without a closer look (:func:`check_state`).

    One comparison and one sum instead of check_state's ten isfinite calls: a NaN or Inf
    anywhere makes the sum non-finite, and a NaN theta fails the comparison.
    """
    return abs(x[3]) < THETA_LIMIT and math.isfinite(sum(x))


def _relative(x: Sequence[float], vx: float, vy: float, vz: float, sign: float, dt: float) -> State:
    """``x`` with ``sign * nu_c(eta)`` added to its linear body velocity, ``nu_c = J1(eta)^T v_c``,
    and ``v_c dt`` to its position."""
    th, ps = x[3], x[4]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    h = cp * vx + sp * vy
    return (
        x[0] + vx * dt, x[1] + vy * dt, x[2] + vz * dt, th, ps,
        x[5] + sign * (ct * h - st * vz),
        x[6] + sign * (cp * vy - sp * vx),
        x[7] + sign * (st * h + ct * vz),
        x[8], x[9],
    )  # fmt: skip
