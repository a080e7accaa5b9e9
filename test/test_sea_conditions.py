"""Sea conditions in the core: current through nu_r, waves, noise, lag, mismatch, determinism."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import PAPER_MASTER, PAPER_SLAVE, Scenario, Trajectory, simulate
from auv_sync_ros.core.conditions import (
    BLOCK,
    Current,
    OdometryNoise,
    PlantConditions,
    Sea,
    ThrusterLag,
    WaveForcing,
    make_sea,
)
from auv_sync_ros.core.vehicle import body_to_earth, plant_step
from test import reference as ref


def _rhs_reference(x: np.ndarray, tau: np.ndarray, p, vc: np.ndarray) -> np.ndarray:
    """Fossen's relative-velocity kinetics from the test's matrix model; nu_c_dot by central
    differences of J1(eta)^T vc along the model's kinematics."""
    eta, nu = x[:5], x[5:]

    def nu_c(e: np.ndarray) -> np.ndarray:
        return np.concatenate([ref.R(e)[:3, :3].T @ vc, [0.0, 0.0]])

    nr = nu - nu_c(eta)
    rest = ref.C_times_nu(nr, p) + ref.D_times_nu(nr, p) + ref.g(eta, p)
    nr_dot = np.linalg.solve(np.diag(p.inertia), tau - rest)
    eta_dot = ref.R(eta) @ nu
    h = 1e-6
    nc_dot = (nu_c(eta + h * eta_dot) - nu_c(eta - h * eta_dot)) / (2 * h)
    return np.concatenate([eta_dot, nr_dot + nc_dot])


@pytest.mark.parametrize("p", [PAPER_SLAVE, PAPER_MASTER])
def test_current_step_matches_an_independent_matrix_model(p) -> None:
    """plant_step integrates (eta, nu_r) with the nominal RHS; the reference integrates nu itself,
    with nu_dot = nu_r_dot + d/dt(J1^T) v_c, in numpy, with 5x finer RK4 steps."""
    rng = np.random.default_rng(5)
    for _ in range(2):
        x0 = np.concatenate([rng.normal(size=3), rng.uniform(-0.5, 0.5, 2), rng.normal(size=5) * 0.3])
        tau, vc = rng.normal(size=5) * np.array([20, 20, 20, 1, 1]), rng.normal(size=3) * 0.5
        x = tuple(x0)
        for k in range(50):
            x = plant_step(k * 0.01, x, tuple(tau), p, 0.01, 1, tuple(vc))
        y, h = x0.copy(), 0.002
        for _ in range(250):
            k1 = _rhs_reference(y, tau, p, vc)
            k2 = _rhs_reference(y + h / 2 * k1, tau, p, vc)
            k3 = _rhs_reference(y + h / 2 * k2, tau, p, vc)
            k4 = _rhs_reference(y + h * k3, tau, p, vc)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        np.testing.assert_allclose(np.array(x), y, rtol=0, atol=1e-6)
    # A zero current is the paper's model, exactly.
    x = tuple(rng.normal(size=10) * 0.3)
    assert plant_step(0.0, x, (1.0,) * 5, p, 0.01, 1, (0.0, 0.0, 0.0)) == pytest.approx(
        plant_step(0.0, x, (1.0,) * 5, p, 0.01), rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("p", [PAPER_SLAVE, PAPER_MASTER])
def test_neutral_vehicle_without_input_drifts_with_the_current(p) -> None:
    """tau_v = 0, W = B: the vehicle ends up at nu_r = 0, i.e. eta_dot = [v_c; 0; 0] (closed form)."""
    vc = (0.3, -0.2, 0.05)
    x = (0.0, 0.0, 0.0, 0.1, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(12_000):  # 600 s: many times the slowest time constant m11 / X_u (23 s for AUV-M)
        x = plant_step(k * 0.05, x, (0.0,) * 5, p, 0.05, 1, vc)
    eta_dot = body_to_earth(x)[5:]
    assert np.abs(np.array(eta_dot[:3]) - vc).max() < 1e-9
    assert np.abs(eta_dot[3:]).max() < 1e-9 and abs(x[3]) < 1e-9  # pitch restored by BG, no yaw rate
    # ...and it took the current's drift, not a fixed point: it moved 600 s x v_c, less the spin-up.
    assert x[0] > 0.3 * 600 - 0.3 * 60


def test_current_off_costs_nothing_and_changes_nothing() -> None:
    x = (0.1, 0.2, 0.3, 0.05, 0.4, 0.5, 0.1, 0.0, 0.01, 0.02)
    u = (1.0,) * 5
    assert plant_step(0.0, x, u, PAPER_SLAVE, 0.01) == plant_step(0.0, x, u, PAPER_SLAVE, 0.01, 1, None)


def test_gauss_markov_current_is_stationary_limited_and_the_same_ocean_for_both() -> None:
    c = Current(speed=0.3, variation=0.05, time_constant=5.0, max_speed=1.0, direction=0.5)
    m = Sea(PlantConditions("master", 9, current=c), 0.1)
    s = Sea(PlantConditions("slave", 9, current=c), 0.1)
    v = np.array([m.current_at(k) for k in range(30_000)])
    assert np.array_equal(v, np.array([s.current_at(k) for k in range(30_000)]))
    speed = np.hypot(v[:, 0], v[:, 1])
    assert speed.mean() == pytest.approx(0.3, abs=0.01)
    assert speed.std() == pytest.approx(0.05, rel=0.1)  # 600 correlation times
    np.testing.assert_allclose(np.arctan2(v[:, 1], v[:, 0]), 0.5)
    # Lag-1 autocorrelation exp(-dt/T_c).
    e = speed - speed.mean()
    assert float(e[1:] @ e[:-1] / (e @ e)) == pytest.approx(math.exp(-0.1 / 5.0), abs=0.01)
    lim = Sea(PlantConditions("master", 9, current=replace(c, variation=1.0, max_speed=0.5)), 0.01)
    w = np.array([lim.current_at(k) for k in range(5000)])
    assert np.hypot(w[:, 0], w[:, 1]).max() <= 0.5 + 1e-12 and np.hypot(w[:, 0], w[:, 1]).min() >= 0.0


def test_random_numbers_are_a_function_of_seed_stream_and_step_only() -> None:
    nz = OdometryNoise(pose_std=(0.1,) * 5, twist_std=(0.01,) * 5)
    a = Sea(PlantConditions("slave", 3, noise=nz), 0.01)
    b = Sea(PlantConditions("slave", 3, noise=nz), 0.01)
    x = (0.0,) * 10
    ks = [0, 5, BLOCK + 3, 2, 3 * BLOCK, 1]
    assert [a.measure(k, x) for k in ks] == [b.measure(k, x) for k in reversed(ks)][::-1]
    other = Sea(PlantConditions("master", 3, noise=nz), 0.01)  # another stream
    reseeded = Sea(PlantConditions("slave", 4, noise=nz), 0.01)
    assert a.measure(7, x) != other.measure(7, x) and a.measure(7, x) != reseeded.measure(7, x)
    # The current recomputes from the start when asked for an earlier sample.
    c = Sea(PlantConditions("master", 1, current=Current(speed=0.2, variation=0.1)), 0.01)
    late = c.current_at(2000)
    c.current_at(10)
    assert c.current_at(2000) == late


def test_noise_statistics_bias_and_covariance() -> None:
    nz = OdometryNoise(pose_std=(0.05, 0.05, 0.01, 0.002, 0.004), pose_bias=(0.02, 0, 0, 0, 0),
                       twist_std=(0.01,) * 5, twist_bias=(0, 0.003, 0, 0, 0))  # fmt: skip
    sea = Sea(PlantConditions("slave", 0, noise=nz), 0.01)
    x = (1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
    y = np.array([sea.measure(k, x) for k in range(40_000)]) - np.array(x)
    np.testing.assert_allclose(y.mean(axis=0), nz.pose_bias + nz.twist_bias, atol=4 * 0.05 / 200)
    np.testing.assert_allclose(y.std(axis=0), nz.pose_std + nz.twist_std, rtol=0.03)
    pose, twist = (np.array(c).reshape(6, 6) for c in sea.covariance())
    np.testing.assert_allclose(np.diag(pose), [0.05**2, 0.05**2, 0.01**2, 0.0, 0.002**2, 0.004**2])
    np.testing.assert_allclose(np.diag(twist), [1e-4, 1e-4, 1e-4, 0.0, 1e-4, 1e-4])


def test_wave_wrench_periodic_part_and_random_part_statistics() -> None:
    w = WaveForcing(amplitude=(10.0, 0, 0, 0, 2.0), period=(5.0,) * 5, phase=(0.3, 0, 0, 0, 0),
                    random_std=(0, 4.0, 0, 0, 0), random_period=7.0, random_damping=0.1)  # fmt: skip
    sea = Sea(PlantConditions("slave", 2, waves=w), 0.2)
    f = np.array([sea.wave_wrench(k) for k in range(50_000)])
    t = np.arange(50_000) * 0.2
    np.testing.assert_allclose(f[:, 0], 10.0 * np.sin(2 * np.pi * t / 5.0 + 0.3), atol=1e-9)
    assert np.all(f[:, 2] == 0.0)
    assert f[:, 1].std() == pytest.approx(4.0, rel=0.1)
    # Narrow band: the spectrum peaks at the peak period.
    spec = np.abs(np.fft.rfft(f[:, 1])) ** 2
    freq = np.fft.rfftfreq(len(t), 0.2)
    assert 1 / freq[1 + np.argmax(spec[1:])] == pytest.approx(7.0, rel=0.1)


def test_thruster_lag_is_the_exact_first_order_response() -> None:
    T = 0.3
    sea = Sea(PlantConditions("slave", 0, lag=ThrusterLag((T,) * 5)), 0.01)
    calm = PAPER_SLAVE
    x = (0.0,) * 10
    u = (100.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(50):
        x_lag = sea.step(k, x, u, calm, 1)
        # The applied wrench over sample k is the mean of 100 (1 - exp(-t/T)) over [t_k, t_k+1).
        t0, t1 = k * 0.01, (k + 1) * 0.01
        mean = 100.0 * (1 - T / 0.01 * (math.exp(-t0 / T) - math.exp(-t1 / T)))
        np.testing.assert_allclose(x_lag, plant_step(t0, x, (mean, 0.0, 0.0, 0.0, 0.0), calm, 0.01),
                                   rtol=1e-12, atol=1e-18)
        assert sea.tau_a[0] == pytest.approx(100.0 * (1 - math.exp(-t1 / T)), rel=1e-12)
        x = x_lag
    with pytest.raises(ValueError, match="thruster lag"):
        sea.step(3, x, u, calm, 1)


def test_mismatch_changes_the_controller_model_not_the_plants() -> None:
    sc = load_scenario(None, ["mismatch.slave.inertia=[1.1, 1.2, 1.2, 1.15, 1.15]",
                              "mismatch.slave.damping=0.8",
                              "mismatch.master.bg=0.5"])  # fmt: skip
    model = sc.controller_model()
    assert model.slave.inertia == pytest.approx((215 * 1.1, 265 * 1.2, 265 * 1.2, 80 * 1.15, 80 * 1.15))
    assert model.slave.linear_damping == pytest.approx(tuple(0.8 * d for d in PAPER_SLAVE.linear_damping))
    quad = tuple(0.8 * d for d in PAPER_SLAVE.quadratic_damping)
    assert model.slave.quadratic_damping == pytest.approx(quad)
    assert model.master.bg == pytest.approx(PAPER_MASTER.bg * 0.5)
    assert model.master.inertia == PAPER_MASTER.inertia
    assert sc.slave == PAPER_SLAVE and sc.master == PAPER_MASTER
    assert Scenario().controller_model() is not None and Scenario().controller_model() == Scenario()
    short = replace(sc, duration=5.0)
    a, b = simulate(short), simulate(Scenario(duration=5.0))
    assert np.array_equal(a.eta_m, b.eta_m)  # AUV-M's plant is not the controller's business
    assert np.abs(a.wrench_s - b.wrench_s).max() > 1.0


def test_conditions_off_is_the_nominal_path() -> None:
    sc = Scenario()
    for role in ("master", "slave"):
        assert make_sea(sc.plant_conditions(role), sc.dt) is None


def test_noisy_trajectory_keeps_true_states_and_round_trips(tmp_path) -> None:
    sc = load_scenario(None, ["duration=3.0", "noise.slave.pose_std=0.05", "noise.master.twist_std=0.01"])
    traj = simulate(sc)
    assert traj.eta_s_meas is not None and traj.nu_m_meas is not None
    np.testing.assert_array_equal(traj.e1, traj.eta_s - traj.eta_m)  # the true E1
    assert 0.02 < np.abs(traj.eta_s_meas - traj.eta_s).std() < 0.08
    np.testing.assert_array_equal(traj.nu_s_meas, traj.nu_s)  # no twist noise on AUV-S
    traj.save_npz(tmp_path / "t.npz")
    back = Trajectory.load_npz(tmp_path / "t.npz")
    np.testing.assert_array_equal(back.eta_s_meas, traj.eta_s_meas)
    # A file from before the optional fields (and a calm run) loads with them None.
    calm = simulate(Scenario(duration=1.0))
    calm.save_npz(tmp_path / "c.npz")
    with np.load(tmp_path / "c.npz") as z:
        assert "eta_s_meas" not in z.files
    assert Trajectory.load_npz(tmp_path / "c.npz").eta_s_meas is None


def test_same_seed_same_run_other_seed_other_run() -> None:
    over = ["duration=2.0", "current.speed=0.3", "current.variation=0.1", "waves.slave.random_std=20",
            "noise.slave.pose_std=0.05", "thruster_lag.time_constant=0.2"]  # fmt: skip
    a = simulate(load_scenario(None, [*over, "seed=5"]))
    b = simulate(load_scenario(None, [*over, "seed=5"]))
    c = simulate(load_scenario(None, [*over, "seed=6"]))
    assert np.array_equal(a.eta_s, b.eta_s) and np.array_equal(a.wrench_s, b.wrench_s)
    assert not np.array_equal(a.eta_s, c.eta_s)


def test_random_wave_part_is_the_exact_discretisation_of_fossens_model() -> None:
    """The block/modal computation equals the plain recursion x[k] = Phi x[k-1] + L n[k] (Phi by
    numpy's eigen-decomposition of A, L by Cholesky of P - Phi P Phi^T), y = K x2."""
    dt, T0, lam, std = 0.05, 6.0, 0.2, 3.0
    w = WaveForcing(random_std=(0.0, std, 0.0, 0.0, 0.0), random_period=T0, random_damping=lam)
    sea = Sea(PlantConditions("master", 11, waves=w), dt)
    n = np.vstack([sea.waves.normals.array(b) for b in range(3)])[:, 2:4]  # the DOF's two columns
    w0 = 2 * np.pi / T0
    A = np.array([[0.0, 1.0], [-w0 * w0, -2 * lam * w0]])
    ev, V = np.linalg.eig(A)
    Phi = (V @ np.diag(np.exp(ev * dt)) @ np.linalg.inv(V)).real
    P = np.diag([1 / (4 * lam * w0**3), 1 / (4 * lam * w0)])
    L = np.linalg.cholesky(P - Phi @ P @ Phi.T)
    x = np.sqrt(np.diag(P)) * n[0]
    ys = [x[1]]
    for k in range(1, 3 * BLOCK):
        x = Phi @ x + L @ n[k]
        ys.append(x[1])
    want = std * np.sqrt(4 * lam * w0) * np.array(ys)
    got = np.array([sea.wave_wrench(k)[1] for k in range(3 * BLOCK)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * std)


def test_white_wrench_is_held_white_noise_of_its_density_on_its_own_stream() -> None:
    """``white_density`` S: per sample S / sqrt(dt) n[k] (so the impulse over a sample has variance
    S^2 dt), uncorrelated from sample to sample, on a stream of its own: adding it leaves the random
    wave part's numbers as they were."""
    dt, s = 0.01, (0.0, 0.5, 0.0, 0.0, 0.08)
    waves = WaveForcing(random_std=(0, 4.0, 0, 0, 0), random_period=7.0)
    both = replace(waves, white_density=s)
    a = Sea(PlantConditions("slave", 3, waves=waves), dt)
    b = Sea(PlantConditions("slave", 3, waves=both), dt)
    fa = np.array([a.wave_wrench(k) for k in range(20_000)])
    fb = np.array([b.wave_wrench(k) for k in range(20_000)])
    white = fb - fa
    assert np.all(white[:, [0, 2, 3]] == 0.0)
    for i in (1, 4):
        w = white[:, i]
        assert w.std() == pytest.approx(s[i] / math.sqrt(dt), rel=0.03)
        assert abs(np.corrcoef(w[1:], w[:-1])[0, 1]) < 0.03
    assert abs(np.corrcoef(white[:, 1], white[:, 4])[0, 1]) < 0.03
    assert abs(np.corrcoef(white[:, 1], fa[:, 1])[0, 1]) < 0.05
    master = Sea(PlantConditions("master", 3, waves=both), dt)
    assert master.wave_wrench(5)[1] - a.wave_wrench(5)[1] != white[5, 1]  # each vehicle its own
    assert WaveForcing(white_density=s).on and not WaveForcing().on


def test_white_wrench_of_the_models_q_drives_the_velocity_as_a_random_walk_of_that_q() -> None:
    """The density the navigation scenario gives (S = m_ii sqrt(Q)) makes the body velocity of a
    vehicle with no damping nor restoring (a free mass) a random walk of intensity Q: Var(u(T)) = Q T."""
    dt, q, m = 0.01, 1e-7, PAPER_SLAVE.inertia
    p = replace(PAPER_SLAVE, linear_damping=(1e-12,) * 5, quadratic_damping=(0.0,) * 5, bg=0.0)
    s = tuple(mi * math.sqrt(q) for mi in m)
    ends = []
    for seed in range(200):
        sea = Sea(PlantConditions("slave", seed, waves=WaveForcing(white_density=s)), dt)
        x = (0.0,) * 10
        for k in range(200):
            x = sea.step(k, x, (0.0,) * 5, p, 1)
        ends.append(x[5:10])
    var = np.var(np.array(ends), axis=0)
    np.testing.assert_allclose(var[:3], q * 200 * dt, rtol=0.25)  # 200 seeds: ~10 % std of a variance
