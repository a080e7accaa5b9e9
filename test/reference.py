"""Independent numpy matrix implementations of the model and controllers, for the tests only.

Written from Fossen's 6-DOF matrices and the paper's matrix formulas (not from the scalar core), so
agreement between the two is evidence, not tautology: C is Fossen's C_RB for diagonal M with the
roll row and column removed, R_dot comes from central differences of R, and the OSM-ADP law is
evaluated in the paper's matrix form Theta = Rbar grad_phi^T W / 2 with Rbar = gamma^-1 R1^-1 M^T.
"""

from __future__ import annotations

import numpy as np

from auv_sync_ros.core import VehicleParams


def R(eta: np.ndarray) -> np.ndarray:
    th, ps = eta[3], eta[4]
    cz, sz, cy, sy = np.cos(ps), np.sin(ps), np.cos(th), np.sin(th)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    out = np.zeros((5, 5))
    out[:3, :3] = rz @ ry
    out[3, 3] = 1.0
    out[4, 4] = 1.0 / np.cos(th)
    return out


def C_times_nu(nu: np.ndarray, p: VehicleParams) -> np.ndarray:
    u, v, w, q, r = nu
    m11, m22, m33, m55, m66 = p.inertia  # 5-DOF m44 is pitch (Fossen m55), m55 is yaw (Fossen m66)
    m44 = 1.0  # roll inertia: multiplies p = 0 only
    pr = 0.0
    c6 = np.array(
        [
            [0, 0, 0, 0, m33 * w, -m22 * v],
            [0, 0, 0, -m33 * w, 0, m11 * u],
            [0, 0, 0, m22 * v, -m11 * u, 0],
            [0, m33 * w, -m22 * v, 0, m66 * r, -m55 * q],
            [-m33 * w, 0, m11 * u, -m66 * r, 0, m44 * pr],
            [m22 * v, -m11 * u, 0, m55 * q, -m44 * pr, 0],
        ]
    )
    nu6 = np.array([u, v, w, pr, q, r])
    return np.delete(c6 @ nu6, 3)


def D_times_nu(nu: np.ndarray, p: VehicleParams) -> np.ndarray:
    return (np.array(p.linear_damping) + np.array(p.quadratic_damping) * np.abs(nu)) * nu


def g(eta: np.ndarray, p: VehicleParams) -> np.ndarray:
    return np.array([0, 0, 0, p.bg * p.weight * np.sin(eta[3]), 0])


def body_rhs(x: np.ndarray, tau: np.ndarray, p: VehicleParams) -> np.ndarray:
    eta, nu = x[:5], x[5:]
    M = np.diag(p.inertia)
    nu_dot = np.linalg.solve(M, tau - C_times_nu(nu, p) - D_times_nu(nu, p) - g(eta, p))
    return np.concatenate([R(eta) @ nu, nu_dot])


def earth_accel(x: np.ndarray, tau: np.ndarray, p: VehicleParams) -> np.ndarray:
    """eta_dd = R nu_dot + R_dot nu, R_dot by central differences along eta_dot."""
    eta, nu = x[:5], x[5:]
    eta_dot = R(eta) @ nu
    h = 1e-6
    r_dot = (R(eta + h * eta_dot) - R(eta - h * eta_dot)) / (2 * h)
    return R(eta) @ body_rhs(x, tau, p)[5:] + r_dot @ nu


def _log_sech2(x):
    """log(sech(x)^2) = log 4 - 2|x| - 2 log(1 + exp(-2|x|)): finite where cosh(x) overflows."""
    a = np.abs(x)
    return np.log(4.0) - 2.0 * a - 2.0 * np.log1p(np.exp(-2.0 * a))


def osm_adp_step(t, xm, xs, W, sc):
    """One OSM-ADP sample in matrix form; returns tau, wrench, U, H and finite-difference dH/dW."""
    o = sc.osm_adp
    pm, ps = sc.master, sc.slave
    xm, xs = np.asarray(xm), np.asarray(xs)
    tau_m = np.array(sc.master_input)
    zero = np.zeros(5)
    a_m = earth_accel(xm, zero, pm)  # drift: input-free acceleration
    a_s = earth_accel(xs, zero, ps)
    E1 = xs[:5] - xm[:5]
    E2 = R(xs[:5]) @ xs[5:] - R(xm[:5]) @ xm[5:]
    K, gam, Q1, R1 = (np.diag(np.array(v)) for v in (o.K, o.gamma, o.Q1, o.R1))
    rho = (np.array(o.rho0) - np.array(o.rho_inf)) * np.exp(-np.array(o.mu) * t) + np.array(o.rho_inf)
    s = K @ E1 + E2
    S = 0.5 * np.log((1 + s / rho) / (1 - s / rho))  # Eq. (19)
    Mm = np.diag(1.0 / (rho * (1 - (s / rho) ** 2)))
    h = K @ E2 + a_s - a_m

    def theta(w):
        grad_phi = np.diag(2 * S)
        rbar = np.linalg.inv(gam) @ np.linalg.inv(R1) @ Mm.T
        return rbar @ grad_phi.T @ w / 2

    def hjb(w):
        th = theta(w)
        mbar = np.diag(2 * S) @ Mm
        return S @ Q1 @ S + w @ (mbar @ h) + np.diag(R1) @ (np.diag(gam) ** 2 * _log_sech2(th))

    W = np.asarray(W, dtype=float)
    th = theta(W)
    tau = -np.diag(gam) * np.tanh(th)
    phi = np.diag(gam) ** 2 * np.diag(R1) * (2 * th * np.tanh(th) + _log_sech2(th))
    U = S @ Q1 @ S + phi.sum()
    eps = 1e-6
    grad = np.array([(hjb(W + eps * e) - hjb(W - eps * e)) / (2 * eps) for e in np.eye(5)])
    f_m = R(xm[:5]) @ np.linalg.solve(np.diag(pm.inertia), tau_m)
    wrench = np.diag(ps.inertia) @ np.linalg.solve(R(xs[:5]), tau + f_m)
    return {"tau": tau, "wrench": wrench, "U": U, "H": hjb(W), "dHdW": grad, "s": s, "S": S}
