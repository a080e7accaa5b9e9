"""Navigation core (issue 20): sensor models, the EKF against closed forms and a textbook KF, the
delayed-fix re-fusion, gating and refusal, the offline loop and its consistency on `navigation`."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import Scenario, body_rhs, plant_step, simulate
from auv_sync_ros.core.navigation.estimator import (
    Estimator,
    EstimatorParams,
    N,
    check_estimator,
    ekf_predict,
    ekf_update,
    process_jacobian,
)
from auv_sync_ros.core.navigation.loop import chi2_band
from auv_sync_ros.core.navigation.sensors import (
    DepthParams,
    DvlParams,
    ImuParams,
    Readings,
    SensorSuite,
    UsblParams,
    UsblReading,
    VehicleSensors,
    wrap,
)
from auv_sync_ros.errors import ConfigError, ModelError, UnsupportedError

SC = Scenario()
ALL = VehicleSensors(ImuParams(enabled=True), DvlParams(enabled=True), DepthParams(enabled=True),
                     UsblParams(enabled=True))  # fmt: skip


def _series(suite: SensorSuite, n: int, x: tuple[float, ...] = SC.x0_master) -> list[Readings]:
    return [suite.sample(k, x) for k in range(n)]


# -- sensors --------------------------------------------------------------------------------------


def test_sensors_off_by_default_and_scenario_unchanged() -> None:
    sc = Scenario()
    assert not sc.sensors.master.on and not sc.sensors.slave.on and not sc.navigation.on
    assert sc == Scenario(sensors=sc.sensors, navigation=sc.navigation)


def test_sensor_readings_are_a_pure_function_of_seed_and_k() -> None:
    a = _series(SensorSuite(ALL, "master", 7, SC.dt), 2500)
    b = _series(SensorSuite(ALL, "master", 7, SC.dt), 2500)
    assert a == b
    c = _series(SensorSuite(ALL, "master", 8, SC.dt), 2500)
    assert a != c
    # The gyro bias walk asked out of order (block 2, then block 0) gives the same numbers.
    s = SensorSuite(ALL, "master", 7, SC.dt)
    late = s.gyro_bias(2100)
    assert s.gyro_bias(5) == SensorSuite(ALL, "master", 7, SC.dt).gyro_bias(5)
    assert s.gyro_bias(2100) == late


def test_sensor_schedule_rates_latency_and_dropouts() -> None:
    suite = SensorSuite(ALL, "slave", 1, SC.dt)
    rd = _series(suite, 20001)
    imu = [k for k, r in enumerate(rd) if r.imu is not None]
    dvl = [k for k, r in enumerate(rd) if r.dvl is not None]
    dep = [k for k, r in enumerate(rd) if r.depth is not None]
    usbl = [(k, r.usbl.k) for k, r in enumerate(rd) if r.usbl is not None]
    assert imu == list(range(20001))
    assert all(k % 20 == 0 for k in dvl) and 0.95 < len(dvl) / 1001 < 0.995  # 5 Hz, 2 % dropouts
    assert dep == list(range(0, 20001, 10))
    assert [k for k, _ in usbl] == list(range(50, 20001, 100))  # 1 Hz, 0.5 s late, stamped at the fix
    assert all(k - j == 50 for k, j in usbl)


def test_sensor_noise_levels_match_their_parameters() -> None:
    x = (0.0, 0.0, 30.0, 0.1, 3.1, 0.5, 0.0, 0.1, 0.0, 0.0)  # 28 m under the USBL head at (0, 0, 2)
    p = replace(ALL, usbl=replace(ALL.usbl, outlier=0.0, head=(0.0, 0.0, 2.0)),
                dvl=replace(ALL.dvl, dropout=0.0, scale_factor=0.0),
                imu=replace(ALL.imu, gyro_bias_std=0.0, gyro_bias_walk=0.0,
                            attitude_correlation_time=0.0))  # white: 1e5 independent samples # fmt: skip
    rd = _series(SensorSuite(p, "master", 3, SC.dt), 100001, x)
    pitch = np.array([r.imu.pitch for r in rd if r.imu])
    yaw = np.array([r.imu.yaw for r in rd if r.imu])
    n2 = p.imu.attitude_noise_std**2
    assert np.std(pitch) == pytest.approx(math.sqrt(p.imu.pitch_std**2 + n2), rel=0.02)
    yaw_err = np.angle(np.exp(1j * (yaw - 3.1)))
    assert np.std(yaw_err) == pytest.approx(math.sqrt(p.imu.yaw_std**2 + n2), rel=0.02)
    assert np.all(np.abs(yaw) <= math.pi)  # wrapped, as an AHRS gives it
    gyro = np.array([r.imu.q for r in rd if r.imu])
    assert np.std(gyro) == pytest.approx(p.imu.gyro_noise_density * 10.0, rel=0.02)  # density sqrt(100 Hz)
    u = np.array([r.dvl.u for r in rd if r.dvl])
    assert np.std(u) == pytest.approx(0.003, rel=0.05) and np.mean(u) == pytest.approx(0.5, abs=5e-4)
    fx = np.array([r.usbl.x for r in rd if r.usbl])
    assert np.std(fx) == pytest.approx(0.1 + 0.01 * 28.0, rel=0.1)  # grows with the slant range


def test_ahrs_attitude_error_is_gauss_markov_plus_white_noise() -> None:
    """The AHRS's 0.2 / 1 deg are accuracies of a filtered output, not white noise per sample: the
    error is first-order Gauss-Markov (stationary std = the datasheet's, lag-j autocorrelation
    exp(-j dt / T_c)) plus a small white noise, whose variance is the one the reading carries (the
    slowly varying part is the filter's to estimate, as the gyro's bias). T_c = 0 is white."""
    x = (0.0, 0.0, 30.0, 0.1, 0.3, 0.5, 0.0, 0.1, 0.0, 0.0)
    tc = 0.2  # 1e4 correlation times in the series, for tight statistics
    gm = replace(ALL, imu=replace(ALL.imu, attitude_correlation_time=tc, attitude_noise_std=0.0))
    rd = _series(SensorSuite(gm, "slave", 4, SC.dt), 200001, x)
    e = np.array([(r.imu.pitch - x[3], r.imu.yaw - x[4]) for r in rd])
    assert np.std(e, axis=0) == pytest.approx((gm.imu.pitch_std, gm.imu.yaw_std), rel=0.03)
    for lag in (1, 20, 60):
        rho = [np.corrcoef(e[:-lag, i], e[lag:, i])[0, 1] for i in (0, 1)]
        assert rho == pytest.approx([math.exp(-lag * SC.dt / tc)] * 2, abs=0.02)
    late = SensorSuite(gm, "slave", 4, SC.dt)  # asked out of order (a late block first): the same
    assert late.sample(150000, x).imu == rd[150000].imu
    want = (rd[150000].imu.pitch - x[3], rd[150000].imu.yaw - x[4])
    assert late.attitude_error(150000) == pytest.approx(want, rel=0, abs=1e-15)
    # The default adds the white part, and the reading's variance is that part's alone.
    full = replace(ALL, imu=replace(ALL.imu, attitude_correlation_time=tc))
    suite = SensorSuite(full, "slave", 4, SC.dt)
    f = np.array([(r.imu.pitch - x[3]) - suite.attitude_error(k)[0]
                  for k, r in enumerate(_series(suite, 50001, x))])  # fmt: skip
    assert np.std(f) == pytest.approx(full.imu.attitude_noise_std, rel=0.02)
    assert abs(np.corrcoef(f[:-1], f[1:])[0, 1]) < 0.02
    assert rd[0].imu.var[:2] == (0.0, 0.0)
    assert suite.sample(0, x).imu.var[:2] == (full.imu.attitude_noise_std**2,) * 2
    white = replace(gm, imu=replace(gm.imu, attitude_correlation_time=0.0))
    ew = np.array([r.imu.yaw - x[4] for r in _series(SensorSuite(white, "slave", 4, SC.dt), 50001, x)])
    assert abs(np.corrcoef(ew[:-1], ew[1:])[0, 1]) < 0.02
    assert np.std(ew) == pytest.approx(white.imu.yaw_std, rel=0.02)


def test_dvl_scale_factor_and_usbl_outliers() -> None:
    x = (0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    p = replace(ALL, dvl=replace(ALL.dvl, velocity_std=(0.0, 0.0, 0.0), scale_factor=0.01),
                usbl=replace(ALL.usbl, std=0.0, range_std=0.0, outlier=0.2, outlier_std=5.0))  # fmt: skip
    rd = _series(SensorSuite(p, "master", 2, SC.dt), 50001, x)
    assert {r.dvl.u for r in rd if r.dvl} == {1.01}
    out = [r.usbl for r in rd if r.usbl and abs(r.usbl.x) > 1e-12]
    assert 0.15 < len(out) / 500 < 0.25


def test_wrap() -> None:
    for a in (0.0, 3.0, -3.0, 7.0, -7.0, 100.0, math.pi, -math.pi):
        w = wrap(a)
        assert -math.pi < w <= math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


# -- the filter's steps ---------------------------------------------------------------------------


@pytest.mark.parametrize("vehicle", ["master", "slave"])
def test_process_jacobian_matches_finite_differences(vehicle: str) -> None:
    p = getattr(SC, vehicle)
    x = (1.0, 2.0, 3.0, 0.3, 1.2, 0.5, -0.2, 0.1, 0.05, -0.07)
    a = process_jacobian(x, p, True)
    num = np.zeros((10, 10))
    for j in range(10):
        xp, xm = list(x), list(x)
        xp[j] += 1e-6
        xm[j] -= 1e-6
        num[:, j] = (
            np.array(body_rhs(0, xp, (1, 2, 3, 4, 5), p)) - np.array(body_rhs(0, xm, (1, 2, 3, 4, 5), p))
        ) / 2e-6
    np.testing.assert_allclose(a[:10, :10], num, atol=1e-8)
    assert not a[10:].any() and not a[:, 10:].any()
    kin = process_jacobian(x, p, False)
    np.testing.assert_array_equal(kin[:5], a[:5])
    assert not kin[5:].any()


def test_ekf_update_equals_the_textbook_joint_kalman_update() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        m = rng.standard_normal((N, N))
        p = m @ m.T + 0.1 * np.eye(N)
        s = rng.standard_normal(N)
        rows = [(5, -1, 0.3, 0.02, False), (8, 10, -0.1, 0.001, False), (2, -1, 1.0, 0.5, False)]
        h = np.zeros((3, N))
        for a, (i, j, *_r) in enumerate(rows):
            h[a, i] = 1.0
            if j >= 0:
                h[a, j] = 1.0
        z = np.array([r[2] for r in rows])
        r = np.diag([r[3] for r in rows])
        y = z - h @ s
        sm = h @ p @ h.T + r
        k = p @ h.T @ np.linalg.inv(sm)
        s2, p2, d2, ok = ekf_update(s, p, rows, 1e6)
        assert ok
        np.testing.assert_allclose(s2, s + k @ y, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(p2, (np.eye(N) - k @ h) @ p, rtol=1e-8, atol=1e-10)
        assert d2 == pytest.approx(float(y @ np.linalg.solve(sm, y)), rel=1e-9)
        # The gate: rejected (state untouched) when d2 >= gate^2.
        s3, p3, _, ok = ekf_update(s, p, rows, math.sqrt(d2) * 0.999)
        assert not ok and s3 is s and p3 is p


def test_the_filter_runs_its_own_kernels_compiled() -> None:
    """One implementation: the compiled predict/update are the module's functions (their code
    objects), give their floats exactly, and are what the Estimator calls."""
    from auv_sync_ros.core.jit import VehicleConsts
    from auv_sync_ros.core.navigation import estimator as est

    k = est.kernels()
    assert k.predict.py_func.__code__ is est.predict_kernel.__code__
    assert k.update.py_func.__code__ is est.update_kernel.__code__
    assert k.output.py_func.__code__ is est.output_kernel.__code__
    e = Estimator(EstimatorParams(), SC.slave, SC.dt, SC.x0_slave)
    assert e._kpredict is k.predict and e._kupdate is k.update and e._koutput is k.output
    rng = np.random.default_rng(3)
    consts = VehicleConsts.of(SC.slave)
    spec = np.array([[0, 3, -1, 0], [1, 4, -1, 1], [2, 8, 10, 0], [3, 9, 11, 0]], dtype=np.int64)
    for _ in range(20):
        m = rng.standard_normal((N, N))
        p = m @ m.T + 0.1 * np.eye(N)
        s = rng.standard_normal(N) * 0.1
        u = tuple(rng.standard_normal(5).tolist())
        for aided in (True, False):
            got = k.predict(s, p, u, consts, 0.01, p, aided)
            want = est.predict_kernel(s, p, u, SC.slave, 0.01, p, aided)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
            assert got[2] == want[2]
        values, var = tuple(rng.standard_normal(4).tolist()), (1e-4, 0.0, 1e-6, 1e-6)
        got_u = k.update(s, p, values, var, spec, 1e6)
        want_u = est.update_kernel(s, p, values, var, spec, 1e6)
        np.testing.assert_array_equal(got_u[0], want_u[0])
        np.testing.assert_array_equal(got_u[1], want_u[1])
        assert got_u[2:] == want_u[2:]
        held = [(rng.standard_normal(N), rng.standard_normal((N, N)))]
        held.append((held[0][0].copy(), held[0][1].copy()))
        got_o = k.output(*held[0], s, got[0], p, got[1], 0.96)
        want_o = est.output_kernel(*held[1], s, got[0], p, got[1], 0.96)
        assert got_o[0] == want_o[0]
        np.testing.assert_array_equal(got_o[1], want_o[1])
        np.testing.assert_array_equal(held[0][0], held[1][0])
        np.testing.assert_array_equal(held[0][1], held[1][1])


def test_filter_equals_a_textbook_ekf_in_numpy() -> None:
    """The kinematic EKF against an independent one: numpy matrices, the Jacobian by central
    differences of the kinematics, the joint update ``K = P H^T (H P H^T + R)^-1``."""
    dt, q = 0.1, np.full(N, 1e-5)

    def kin(x: np.ndarray) -> np.ndarray:
        th, ps, u, v, w = x[3], x[4], x[5], x[6], x[7]
        rz = np.array([[np.cos(ps), -np.sin(ps), 0], [np.sin(ps), np.cos(ps), 0], [0, 0, 1]])
        ry = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
        out = np.zeros(N)
        out[:3] = rz @ ry @ np.array([u, v, w])
        out[3], out[4] = x[8], x[9] / np.cos(th)
        return out

    def rk4(x: np.ndarray) -> np.ndarray:
        k1 = kin(x)
        k2 = kin(x + 0.5 * dt * k1)
        k3 = kin(x + 0.5 * dt * k2)
        k4 = kin(x + dt * k3)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    s = np.zeros(N)
    s[5], s[8], s[9] = 0.5, 0.002, 0.02
    p = np.eye(N) * 0.01
    sk, pk = s.copy(), p.copy()
    rng = np.random.default_rng(1)
    h = np.zeros((3, N))
    h[0, 0] = h[1, 6] = h[2, 9] = h[2, 11] = 1.0  # x, v, and the gyro r + b_r
    for k in range(200):
        s, p = ekf_predict(s, p, (0.0,) * 5, SC.master, dt, np.diag(q), aided=False)
        a = np.zeros((N, N))
        for j in range(N):
            d = np.zeros(N)
            d[j] = 1e-6
            a[:, j] = (kin(sk + d) - kin(sk - d)) / 2e-6
        f = np.eye(N) + a * dt
        sk, pk = rk4(sk), f @ pk @ f.T + np.diag(q) * dt
        if k % 3 == 0:
            z = np.array([0.05 * k + rng.normal(), rng.normal() * 0.1, 0.02 + rng.normal() * 0.01])
            s, p, _, _ = ekf_update(s, p, [(0, -1, z[0], 1.0, False), (6, -1, z[1], 0.01, False),
                                           (9, 11, z[2], 1e-4, False)], 1e6)  # fmt: skip
            kk = pk @ h.T @ np.linalg.inv(h @ pk @ h.T + np.diag([1.0, 0.01, 1e-4]))
            sk, pk = sk + kk @ (z - h @ sk), (np.eye(N) - kk @ h) @ pk
        np.testing.assert_allclose(s, sk, rtol=1e-6, atol=1e-7)  # central differences: ~1e-10 per entry
        np.testing.assert_allclose(p, pk, rtol=1e-6, atol=1e-7)


def _readings(vs: VehicleSensors, n: int, seed: int = 4) -> tuple[list[Readings], list[tuple[float, ...]]]:
    suite = SensorSuite(vs, "master", seed, SC.dt)
    x, out, xs = SC.x0_master, [], []
    for k in range(n):
        out.append(suite.sample(k, x))
        xs.append(x)
        x = plant_step(k * SC.dt, x, SC.master_input, SC.master, SC.dt)
    return out, xs


def test_a_delayed_fix_is_fused_at_its_stamp_not_as_current() -> None:
    """The re-fusion gives exactly the filter that had each fix at its own stamp (latency 0); of the
    filter's state, no output lag (there the correction reaches the output from its arrival on)."""
    rd, _ = _readings(ALL, 450)
    raw = EstimatorParams(output_time_constant=0.0)
    est = Estimator(raw, SC.master, SC.dt, SC.x0_master)
    at_stamp = [r._replace(usbl=None) for r in rd]
    for r in rd:
        if r.usbl is not None:
            at_stamp[r.usbl.k] = at_stamp[r.usbl.k]._replace(usbl=r.usbl)
    ref = Estimator(raw, SC.master, SC.dt, SC.x0_master)
    naive = Estimator(raw, SC.master, SC.dt, SC.x0_master)
    for k in range(450):
        e = est.step(k, rd[k], SC.master_input)
        f = ref.step(k, at_stamp[k], SC.master_input)
        u = rd[k].usbl
        g = naive.step(k, rd[k] if u is None else rd[k]._replace(usbl=u._replace(k=k)), SC.master_input)
        if k % 100 >= 50:  # every fix stamped <= t_k has arrived (1 Hz, 0.5 s late)
            np.testing.assert_allclose(e.x, f.x, rtol=0, atol=1e-12)
            np.testing.assert_allclose(e.cov, f.cov, rtol=0, atol=1e-15)
    assert est.counts["pose1"].fused == ref.counts["pose1"].fused == 4
    assert max(abs(a - b) for a, b in zip(e.x, g.x, strict=True)) > 1e-6  # fused as current: not the same


def test_the_output_passes_each_correction_through_a_lag_and_publishes_its_covariance() -> None:
    """``output_time_constant`` (docs/navigation.md, "The published estimate"): one fix at sample 50,
    nothing else fused, so its correction ``c = s_50 - s_50^-`` is the only one. The published
    estimate is the filter's state less ``a^(k-49) c`` from sample 50 on, ``a = 1 - dt / tau``, its
    covariance ``P_k + a^(2 (k-49)) (P_50^- - P_50)``; before the fix, and for tau = 0, the filter's
    own; the filter itself is the same with or without the lag. A tau inside (0, dt) is refused."""
    tau, n = 0.25, 250
    a = 1.0 - SC.dt / tau
    fix = UsblReading(50, 0.3, -0.2, 0.1, (1e-3,) * 3)
    lagged = Estimator(EstimatorParams(output_time_constant=tau), SC.master, SC.dt, SC.x0_master)
    raw = Estimator(EstimatorParams(output_time_constant=0.0), SC.master, SC.dt, SC.x0_master)
    unfixed = Estimator(EstimatorParams(output_time_constant=0.0), SC.master, SC.dt, SC.x0_master)
    for k in range(n):
        r = Readings(usbl=fix if k == 50 else None)
        e, f = lagged.step(k, r, SC.master_input), raw.step(k, r, SC.master_input)
        unfixed.step(k, Readings(), SC.master_input)
        np.testing.assert_array_equal(lagged.s, raw.s)  # the filter is untouched by its output
        np.testing.assert_array_equal(lagged.p, raw.p)
        if k < 50:
            assert e.x == f.x
            np.testing.assert_array_equal(e.cov, f.cov)
            continue
        if k == 50:
            c = raw.s[:10] - unfixed.s[:10]  # the correction: the posterior less the prediction
            dp = unfixed.p - raw.p  # the covariance it removed
            assert np.max(np.abs(c[:3])) > 0.05
        w = a ** (k - 49)
        np.testing.assert_allclose(e.x, np.asarray(f.x) - w * c, rtol=0, atol=1e-12)
        np.testing.assert_allclose(e.cov, f.cov + w * w * dp, rtol=0, atol=1e-15)
    assert abs(e.x[0] - f.x[0]) < 1e-3 * abs(c[0])  # faded: 200 samples of a = 0.96
    with pytest.raises(ConfigError, match=r"navigation.slave.output_time_constant: must be 0 \(off\) or >= "
                       r"the sample period 0.01 s, got 0.005"):  # fmt: skip
        check_estimator(EstimatorParams(name="navigation.slave", output_time_constant=0.005), ALL, SC.dt)


def test_gating_and_refusal_are_counted() -> None:
    rd, _ = _readings(ALL, 300)
    est = Estimator(EstimatorParams(pose1_rejection_threshold=4.0), SC.master, SC.dt, SC.x0_master)
    bad = {60: rd[60]._replace(usbl=UsblReading(10, 100.0, 2.0, 2.0, (0.01,) * 3)),  # 98 m off: gated
           70: rd[70]._replace(imu=rd[70].imu._replace(pitch=math.nan)),  # NaN: refused
           80: rd[80]._replace(dvl=rd[80].dvl._replace(u=1e3) if rd[80].dvl else None),  # absurd: refused
           90: rd[90]._replace(depth=rd[90].depth._replace(var=-1.0)),  # negative variance: refused
           95: rd[95]._replace(usbl=UsblReading(0, math.inf, 0.0, 0.0, (1.0,) * 3))}  # fmt: skip
    for k in range(300):
        e = est.step(k, bad.get(k, rd[k]), SC.master_input)
        assert all(map(math.isfinite, e.x))
    c = est.counts
    assert c["pose1"].rejected == 1 and c["pose1"].refused == 1
    assert c["imu0"].refused == 1 and c["twist0"].refused == 1 and c["pose0"].refused == 1
    assert c["imu0"].fused == 2 * 299  # attitude and rates blocks, every sample but the NaN one


def test_a_silent_sensor_is_reported_and_the_covariance_grows() -> None:
    rd, _ = _readings(ALL, 800)
    # The filter's own covariance (no output lag, whose held-back part of each fix fades over ~1 s).
    est = Estimator(EstimatorParams(sensor_timeout=2.0, output_time_constant=0.0), SC.master, SC.dt,
                    SC.x0_master)
    var = []
    for k in range(800):
        r = rd[k] if k < 300 else rd[k]._replace(usbl=None)  # the USBL stops at 3 s
        var.append(est.step(k, r, SC.master_input).cov[0, 0])
        if k == 449:  # last fix delivered at 2.5 s
            assert est.silent(k) == []
    assert est.silent(799) == ["pose1"]
    assert var[300] < var[550] < var[799]  # no x aiding: only the prediction's growth (DVL-aided: slow)


def test_estimator_parameters_give_one_line_errors() -> None:
    with pytest.raises(ConfigError, match=r"navigation.slave.imu0_config\[3\]: roll cannot be fused"):
        load_scenario(
            scenario="navigation", overrides=["navigation.slave.imu0_config=[0,0,0,1,0,0,0,0,0,0,0,0,0,0,0]"]
        )
    with pytest.raises(ConfigError, match=r"imu0_config\[4\]: must be 0 or 1, got 0.5"):
        EstimatorParams(imu0_config=(0.0,) * 4 + (0.5,) + (0.0,) * 10)
    with pytest.raises(
        ConfigError, match=r"navigation.master.frequency: must be the controller rate 1/dt = 100 Hz"
    ):
        load_scenario(scenario="navigation", overrides=["navigation.master.frequency=50.0"])
    with pytest.raises(ConfigError, match=r"navigation.master.history_length: must be >= the USBL latency"):
        load_scenario(scenario="navigation", overrides=["navigation.master.history_length=0.2"])
    with pytest.raises(ConfigError, match=r"noise.slave: must be off with navigation.mode: estimator"):
        load_scenario(scenario="navigation", overrides=["noise.slave.pose_std=[0.1,0,0,0,0]"])
    with pytest.raises(ConfigError, match=r"sensors.master.dvl.dropout: must be in \[0, 1\)"):
        load_scenario(scenario="navigation", overrides=["sensors.master.dvl.dropout=1.0"])
    with pytest.raises(ConfigError, match=r"navigation.mode: estimator needs a sensor of each vehicle"):
        Scenario(navigation=replace(Scenario().navigation, mode="estimator"))


def test_a_diverged_estimate_is_a_model_error() -> None:
    s = np.zeros(N)
    s[3] = 1.55
    s[8] = 10.0
    with pytest.raises(ModelError, match="estimator: the predicted state left the model's domain"):
        ekf_predict(s, np.eye(N), (0.0,) * 5, SC.master, 0.01, np.eye(N), True)


def test_nees_is_the_linear_solve_of_a_positive_definite_covariance() -> None:
    """The compiled Cholesky solve of nees() against numpy's LU solve, on random covariances of
    condition numbers up to 1e10 (the filter's P spans metres to microradians)."""
    from auv_sync_ros.core.navigation import Estimate, nees

    rng = np.random.default_rng(3)
    for _ in range(50):
        q, _ = np.linalg.qr(rng.normal(size=(N, N)))
        cov = q @ np.diag(10.0 ** rng.uniform(-10, 0, N)) @ q.T
        x = tuple(rng.normal(size=10))
        e = Estimate(tuple(np.add(x, rng.normal(size=10) * 1e-3)), cov)
        d = np.subtract(e.x, x)
        d[4] = math.remainder(d[4], 2.0 * math.pi)
        want = d @ np.linalg.solve(cov[:10, :10], d)
        assert nees(x, e) == pytest.approx(want, rel=1e-6)


def test_nees_of_a_singular_covariance_is_a_number_not_an_exception() -> None:
    """A filter with zero process noise comes to know some states exactly (P numerically singular):
    its NEES is the least-squares e^T P^+ e, and the mission goes on."""
    from auv_sync_ros.core.navigation import Estimate, nees

    cov = np.eye(N)
    cov[3, 3] = cov[8, 8] = cov[3, 8] = cov[8, 3] = 1.0  # theta and q known only as their sum
    x = (0.0,) * 10
    e = Estimate((0.1, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.2, 0.0), cov)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(cov[:10, :10], np.ones(10))
    assert nees(x, e) == pytest.approx(0.1**2 + (0.2 + 0.2) ** 2 / 4)  # P+ of [[1, 1], [1, 1]] is it / 4
    assert nees(x, Estimate(e.x, np.eye(N))) == pytest.approx(0.01 + 0.04 + 0.04)


def test_chi2_band_is_within_one_percent_of_scipy() -> None:
    for dof in (10, 12):
        lo, hi = chi2_band(dof)
        assert lo == pytest.approx(stats.chi2.ppf(0.025, dof), rel=1e-2)
        assert hi == pytest.approx(stats.chi2.ppf(0.975, dof), rel=5e-3)


# -- the offline loop -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def nav_run() -> tuple[Scenario, object]:
    # The whole 200-s mission the target is of: AUV-S, in AUV-M's frame, inherits AUV-M's
    # conservative x and y, and 40-80 s windows of it sit at 88-90 % (docs/navigation.md).
    sc = load_scenario(scenario="navigation")
    return sc, simulate(sc, "osm_adp")


def test_navigation_loop_keeps_true_states_and_the_estimates(nav_run: tuple[Scenario, object]) -> None:
    _, tr = nav_run
    assert tr.eta_s_meas is not None and tr.nees_m is not None and tr.nav_std_s.shape == (len(tr), 10)
    np.testing.assert_array_equal(tr.e1, tr.eta_s - tr.eta_m)  # the metrics' E1 is the true one
    err = tr.eta_s_meas - tr.eta_s
    assert 1e-4 < np.sqrt(np.mean(err[:, 0] ** 2)) < 0.05  # an estimate, not the truth


def test_navigation_estimator_is_consistent(nav_run: tuple[Scenario, object]) -> None:
    """NEES of the 10-state after 10 s: >= 90 % of the samples inside the 95 % chi-square band
    (issue 20's target) and at most 5 % above it (an overconfident filter gates good data and
    diverges). The whole mission's figures: docs/navigation.md, "Consistency"."""
    _, tr = nav_run
    lo, hi = chi2_band(10)
    after = tr.t >= 10.0
    for nees in (tr.nees_m[after], tr.nees_s[after]):
        assert np.all(np.isfinite(nees))
        assert np.mean((nees >= lo) & (nees <= hi)) >= 0.90
        assert np.mean(nees > hi) <= 0.05


def test_without_the_unmodelled_forcing_the_default_q_is_conservative() -> None:
    """Why `navigation` has a white body wrench: against a truth with no process noise at all the
    filter's Q > 0 has nothing to match, its covariance is too large (mean NEES well below the 10 of
    a chi-square with 10 dof) and the band is missed from below."""
    off = [f"waves.{v}.white_density=[0,0,0,0,0]" for v in ("master", "slave")]
    sc = load_scenario(scenario="navigation", overrides=["duration=40.0", *off])
    tr = simulate(sc, "osm_adp")
    lo, _ = chi2_band(10)
    after = tr.t >= 10.0
    for nees in (tr.nees_m[after], tr.nees_s[after]):
        assert np.mean(nees) < 5.0 and np.mean(nees < lo) > 0.3


def test_compiled_core_refuses_navigation_and_campaigns_fall_back_loudly() -> None:
    from auv_sync_ros.campaign import _engine
    from auv_sync_ros.core.fast import simulate_fast

    sc = load_scenario(scenario="navigation", overrides=["duration=0.05"])
    with pytest.raises(
        UnsupportedError, match=r"compiled core does not run navigation\.mode: estimator"
    ) as ei:
        simulate_fast(sc, "osm_adp")
    assert ei.value.feature == "navigation.mode"
    note = _engine.engine_note(sc)
    assert _engine.engine_for(sc) is simulate and "Python engine" in (note or "")
    assert _engine.engine_note(Scenario()) is None and _engine.engine_for(Scenario()) is _engine.ENGINE
    row = _engine.run_mission(sc, "pid")
    assert row["status"] == "ok"
