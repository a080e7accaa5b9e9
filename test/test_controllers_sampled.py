"""osm_adp_sampled: the implicit policy solves its equation, keeps the paper's structure, and stays
smooth at tight bounds where the paper's sampled law chatters (docs/sampled-osm-adp.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_sync_ros.core import ControllerState, Scenario, compute_metrics, make_controller, simulate
from auv_sync_ros.core.performance import log_sech2, rho
from auv_sync_ros.core.vehicle import earth_terms

SC = Scenario()
SAMPLED = make_controller("osm_adp_sampled", SC)

small = st.floats(-0.3, 0.3, allow_nan=False)
states = st.tuples(small, small, small, st.floats(-0.2, 0.2), st.floats(-3, 3), *[small] * 5)
weights5 = st.tuples(*[st.floats(0.0, 50.0, allow_nan=False)] * 5)


def _implicit_residual(sc: Scenario, t: float, xm, xs, w, tau) -> np.ndarray:
    """tau_i + gamma_i tanh(Theta_i(s+)) with s+ the surface one sample later under the held tau."""
    p, dt = sc.osm_adp, sc.dt
    vs, as_ = earth_terms(xs, sc.slave)
    vm, am = earth_terms(xm, sc.master)
    e1 = np.subtract(xs[:5], xm[:5])
    e2 = np.subtract(vs, vm)
    d = np.subtract(as_, am)
    k, g, r = np.array(p.K), np.array(p.gamma), np.array(p.R1)
    s = k * e1 + e2
    s_next = s + dt * (k * e2 + d + tau) + 0.5 * k * (d + tau) * dt**2
    rho1 = np.array([rho(t + dt, a, b, c) for a, b, c in zip(p.rho0, p.rho_inf, p.mu, strict=True)])
    z = s_next / rho1
    theta = np.array(w) * np.arctanh(z) / (g * r * rho1 * (1.0 - z**2))
    # The gain floor: the small-signal gain of rho - rho_inf + min(rho_inf, gain_bound).
    ri = np.array(p.rho_inf)
    theta *= (rho1 / (rho1 - ri + np.minimum(ri, p.gain_bound))) ** 2
    return np.asarray(tau) + g * np.tanh(theta)


@settings(max_examples=120, deadline=None)
@given(xm=states, xs=states, w=weights5, t=st.floats(0.0, 40.0))
def test_policy_is_the_paper_policy_at_the_end_of_the_sample(xm, xs, w, t):
    res = SAMPLED.step(t, xm, xs, ControllerState(w))
    if res.guard:
        return  # the bound is out of reach in one sample: z+ clamped, tested below
    assert np.abs(_implicit_residual(SC, t, xm, xs, w, np.array(res.tau))).max() < 1e-9
    assert all(abs(v) < g for v, g in zip(res.tau, SC.osm_adp.gamma, strict=True))


@settings(max_examples=60, deadline=None)
@given(xm=states, xs=states, w=weights5, t=st.floats(0.0, 40.0))
def test_hjb_is_the_hamiltonian_of_the_applied_input_and_omega_its_gradient(xm, xs, w, t):
    res = SAMPLED.step(t, xm, xs, ControllerState(w))
    if res.guard:
        return  # M at the clamped z: not the formula below
    p = SC.osm_adp
    S, s, r = np.array(res.S), np.array(res.s), np.array(res.rho)
    m = 1.0 / (r * (1.0 - (s / r) ** 2))
    g, rr = np.array(p.gamma), np.array(p.R1)
    theta = np.arctanh(-np.array(res.tau) / g)
    phi = g**2 * rr * (2.0 * theta * np.tanh(theta) + np.array([log_sech2(x) for x in theta]))
    omega = np.array(res.omega)
    h = omega / (2.0 * S * m) - np.array(res.tau) if np.all(np.abs(S) > 1e-6) else None
    want = float(np.sum(np.array(p.Q1) * S**2) + phi.sum() + np.dot(w, omega))
    assert math.isclose(res.hjb, want, rel_tol=1e-7, abs_tol=1e-7)
    cost = float(np.sum(np.array(p.Q1) * S**2) + phi.sum())
    assert math.isclose(res.cost, cost, rel_tol=1e-7, abs_tol=1e-9)
    if h is not None:  # omega = Mbar (h + tau) with h = K E2 + a_S - a_M
        vs, as_ = earth_terms(xs, SC.slave)
        vm, am = earth_terms(xm, SC.master)
        h_ref = np.array(p.K) * np.subtract(vs, vm) + np.subtract(as_, am)
        np.testing.assert_allclose(h, h_ref, rtol=1e-5, atol=1e-6)


def test_tends_to_the_paper_law_as_dt_goes_to_zero():
    # Without the gain floor (gain_bound = rho_inf), which departs from the paper's gain on purpose.
    osm = dataclasses.replace(SC.osm_adp, gain_bound=SC.osm_adp.rho_inf)
    fine = dataclasses.replace(SC, dt=1e-6, duration=1.0, osm_adp=osm)
    xm, xs = (0.2, 0.1, 0.0, 0.0, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0), SC.x0_slave
    a = make_controller("osm_adp_sampled", fine).step(30.0, xm, xs, SAMPLED.initial_state())
    b = make_controller("osm_adp", fine).step(30.0, xm, xs, SAMPLED.initial_state())
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-3)
    np.testing.assert_allclose(a.s, b.s, rtol=0, atol=0)


def test_out_of_reach_bound_clamps_and_saturates():
    """|s+| beyond rho+ even with tau = -+gamma: z+ clamped, flagged, tau at (not past) the bound."""
    xs = (0.0, 0.0, 0.0, 0.0, 0.0, -50.0, 0.0, 0.0, 0.0, 0.0)
    res = SAMPLED.step(60.0, (0.0,) * 10, xs, SAMPLED.initial_state())
    assert res.guard
    assert 9.99 < res.tau[0] <= 10.0 and all(math.isfinite(v) for v in res.wrench)


def test_tight_bound_smooth_where_the_paper_law_chatters():
    """A short mission whose bound reaches rho_inf = 0.1 within a few seconds (mu = 2): the paper's
    sampled law crosses lambda dt = 2 and chatters; the implicit one stays smooth, inside the envelope."""
    osm = dataclasses.replace(SC.osm_adp, rho_inf=(0.1,) * 5, mu=(2.0,) * 5)
    sc = dataclasses.replace(SC, osm_adp=osm, duration=8.0)
    paper = compute_metrics(simulate(sc, "osm_adp"))
    mine = compute_metrics(simulate(sc, "osm_adp_sampled"))
    assert sum(paper["total_variation_tau"]) > 100 * sum(mine["total_variation_tau"])
    assert mine["envelope_violations"] == 0
    nominal = compute_metrics(simulate(dataclasses.replace(SC, duration=8.0), "osm_adp"))
    assert sum(mine["total_variation_tau"]) < 2.0 * sum(nominal["total_variation_tau"])


def test_a_looser_bound_keeps_the_steady_state_gain_of_gain_bound():
    """rho_inf = 0.3 (above gain_bound): steady-state |E1| no worse than the paper's law at its own 0.2
    on every DOF (issue 13); with gain_bound >= rho_inf the floor is off and the error is larger."""
    short = dataclasses.replace(SC, duration=40.0)

    def steady(name: str, **gains) -> np.ndarray:
        sc = dataclasses.replace(short, osm_adp=dataclasses.replace(SC.osm_adp, **gains))
        return np.array(compute_metrics(simulate(sc, name))["steady_state_abs_error"])

    ref = steady("osm_adp")
    floored = steady("osm_adp_sampled", rho_inf=(0.3,) * 5)
    unfloored = steady("osm_adp_sampled", rho_inf=(0.3,) * 5, gain_bound=(0.3,) * 5)
    assert np.all(floored <= ref)
    assert unfloored[0] > 1.5 * ref[0]
