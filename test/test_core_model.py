"""The 5-DOF plant: structure, energy, frames, RK4 order, and the master's helix (note §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from auv_sync_ros.core import (
    PAPER_MASTER,
    PAPER_SLAVE,
    Scenario,
    VehicleParams,
    body_rhs,
    body_to_earth,
    check_state,
    earth_rhs,
    earth_terms,
    earth_to_body,
    rk4_step,
)
from auv_sync_ros.core.vehicle import body_input_for, input_gain, kinetic_energy
from auv_sync_ros.errors import ConfigError, ModelError
from test import reference as ref

finite = st.floats(-3.0, 3.0, allow_nan=False)
angle = st.floats(-1.3, 1.3, allow_nan=False)
states = st.tuples(finite, finite, finite, angle, st.floats(-50, 50), finite, finite, finite, finite, finite)
vehicles = st.sampled_from([PAPER_MASTER, PAPER_SLAVE])


@settings(max_examples=200, deadline=None)
@given(x=states, p=vehicles)
def test_coriolis_does_no_work(x, p):
    # nu^T C(nu) nu = 0: with the input cancelling D nu + g, the kinetic energy is stationary.
    nu = np.array(x[5:])
    u = ref.D_times_nu(nu, p) + ref.g(np.array(x[:5]), p)
    nu_dot = np.array(body_rhs(0.0, x, tuple(u), p)[5:])
    power = float(nu @ (np.array(p.inertia) * nu_dot))
    assert abs(power) <= 1e-9 * (1.0 + float(np.sum(np.array(p.inertia) * nu * nu)))
    assert abs(float(nu @ ref.C_times_nu(nu, p))) <= 1e-9 * (1 + float(nu @ nu) ** 1.5 * 300)


@settings(max_examples=200, deadline=None)
@given(x=states, tau=st.tuples(*[finite] * 5), p=vehicles)
def test_body_rhs_matches_fossen_matrix_form(x, tau, p):
    ours = np.array(body_rhs(0.0, x, tau, p))
    theirs = ref.body_rhs(np.array(x), np.array(tau), p)
    np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(x=states, tau=st.tuples(*[finite] * 5), p=vehicles)
def test_earth_frame_acceleration_matches_numerical_R_dot(x, tau, p):
    eta_dot, a = earth_terms(x, p)
    np.testing.assert_allclose(eta_dot, ref.R(np.array(x[:5])) @ np.array(x[5:]), rtol=1e-12, atol=1e-12)
    ours = np.array(a) + np.array(input_gain(x, p, tau))
    np.testing.assert_allclose(ours, ref.earth_accel(np.array(x), np.array(tau), p), rtol=1e-6, atol=1e-7)
    # body_input_for inverts input_gain.
    np.testing.assert_allclose(body_input_for(x, p, input_gain(x, p, tau)), tau, rtol=1e-10, atol=1e-10)


@settings(max_examples=100, deadline=None)
@given(x=states)
def test_frame_conversions_are_inverse(x):
    np.testing.assert_allclose(earth_to_body(body_to_earth(x)), x, rtol=1e-12, atol=1e-12)


def test_kinetic_energy_decays_without_input_or_restoring_moment():
    p = VehicleParams(**{**_fields(PAPER_SLAVE), "bg": 0.0})
    x = (0.0, 0.0, 0.0, 0.3, 0.0, 1.0, -0.5, 0.4, 0.2, -0.3)
    energies = [kinetic_energy(x, p)]
    for _ in range(3000):
        x = rk4_step(body_rhs, 0.0, x, (0.0,) * 5, 0.01, p)
        energies.append(kinetic_energy(x, p))
    e = np.array(energies)
    assert np.all(np.diff(e) < 0.0)
    assert e[-1] < 1e-3 * e[0]


def test_body_and_earth_frame_integrations_agree_over_the_mission():
    sc = Scenario()
    xb = sc.x0_master
    xe = body_to_earth(xb)
    dt = sc.dt
    for k in range(sc.steps):
        xb = rk4_step(body_rhs, k * dt, xb, sc.master_input, dt, sc.master)
        xe = rk4_step(earth_rhs, k * dt, xe, sc.master_input, dt, sc.master)
    np.testing.assert_allclose(body_to_earth(xb), xe, rtol=0, atol=1e-8)


def test_rk4_converges_at_fourth_order():
    p, u = PAPER_MASTER, (1.0, 1.0, 1.0, 1.0, 1.0)
    x0 = (0.0, 0.0, 0.0, 0.2, 0.1, 0.5, 0.1, -0.1, 0.1, 0.3)
    T = 2.0

    def run(dt):
        x = x0
        for k in range(round(T / dt)):
            x = rk4_step(body_rhs, k * dt, x, u, dt, p)
        return np.array(x)

    exact = run(T / 8192)
    errs = [np.max(np.abs(run(T / n) - exact)) for n in (16, 32, 64, 128)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.8) & (orders < 4.3)), orders


def test_master_reaches_its_steady_helix_like_an_independent_integrator():
    sc = Scenario()
    x = sc.x0_master
    for k in range(sc.steps):
        x = rk4_step(body_rhs, k * sc.dt, x, sc.master_input, sc.dt, sc.master)
    sol = solve_ivp(
        lambda t, y: ref.body_rhs(y, np.array(sc.master_input), sc.master),
        (0.0, sc.duration),
        np.array(sc.x0_master),
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
    )
    np.testing.assert_allclose(x, sol.y[:, -1], rtol=0, atol=1e-6)
    # Steady helix: constant body velocities and pitch, constant yaw rate, climbing (z decreasing, NED).
    nu_dot = np.array(body_rhs(0.0, x, sc.master_input, sc.master)[5:])
    assert np.max(np.abs(nu_dot)) < 1e-8
    eta_dot = np.array(body_to_earth(x)[5:])
    assert eta_dot[2] < 0 and eta_dot[4] > 0.1
    horizontal = math.hypot(x[5] * math.cos(x[3]) + x[7] * math.sin(x[3]), x[6])
    assert abs(math.hypot(eta_dot[0], eta_dot[1]) - horizontal) < 1e-9


def test_state_checks_reject_nonfinite_and_vertical():
    check_state((0.0,) * 10)
    with pytest.raises(ModelError, match="non-finite"):
        check_state((0.0,) * 9 + (float("nan"),))
    with pytest.raises(ModelError, match="theta"):
        check_state((0.0, 0.0, 0.0, math.radians(89.0)) + (0.0,) * 6)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mass", -1.0, "mass: must be > 0"),
        ("inertia", (1.0, 2.0), "inertia: must have 5 elements"),
        ("linear_damping", (1.0, 1.0, 0.0, 1.0, 1.0), r"linear_damping\[2\]: must be > 0"),
        ("quadratic_damping", (1.0, 1.0, float("inf"), 1.0, 1.0), r"quadratic_damping\[2\]: must be finite"),
        ("buoyancy", 1.0, "must equal"),
    ],
)
def test_vehicle_parameters_are_validated(field, value, message):
    with pytest.raises(ConfigError, match=message):
        VehicleParams(**{**_fields(PAPER_SLAVE), field: value})


def _fields(p: VehicleParams) -> dict:
    return {
        k: getattr(p, k)
        for k in (
            "name",
            "mass",
            "inertia",
            "linear_damping",
            "quadratic_damping",
            "weight",
            "buoyancy",
            "bg",
        )
    }
