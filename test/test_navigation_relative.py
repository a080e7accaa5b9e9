"""AUV-S's relative fix to AUV-M (issue 20): the sensor, the filter that navigates in AUV-M's frame,
its one-line errors, and what it does to the closed loop on `navigation` against AUV-S's own USBL."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.core.metrics import compute_metrics
from auv_sync_ros.core.navigation.estimator import Estimator, EstimatorParams
from auv_sync_ros.core.navigation.loop import NavigationLoop
from auv_sync_ros.core.navigation.sensors import (
    DepthParams,
    Readings,
    RelativeParams,
    RelativeReading,
    SensorSuite,
    UsblReading,
    VehicleSensors,
)
from auv_sync_ros.errors import ConfigError

SC = Scenario()
REL = VehicleSensors(depth=DepthParams(enabled=True), relative=RelativeParams(enabled=True))
XS = (1.0, -2.0, 3.0, 0.0, 0.3, 0.5, 0.0, 0.0, 0.0, 0.0)


def _master(k: int) -> tuple[float, ...]:
    return (4.0 + 0.01 * k, 2.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)


# -- the sensor -----------------------------------------------------------------------------------


def test_the_relative_fix_is_of_both_truths_at_its_instant() -> None:
    """Fixes every 100 samples, delivered 10 later (0.1 s) with the stamp of their instant; the
    value is AUV-S's position less AUV-M's *at that instant* plus noise of 1 cm + 0.5 % of the range;
    without AUV-M's truth nothing is delivered (counted)."""
    suite = SensorSuite(REL, "slave", 3, SC.dt)
    got = {}
    for k in range(20_000):
        # What the plant's lockstep waits for: AUV-M's truth of the instant of the fix due at k.
        assert suite.relative_due(k) == (k - 10 if k % 100 == 10 else None)
        r = suite.sample(k, XS, _master if k < 19_000 else None)
        if r.relative is not None:
            got[k] = r.relative
    assert sorted(got)[:3] == [10, 110, 210] and all(f.k == k - 10 for k, f in got.items())
    assert len(got) == 190 and suite.relative_missed == 10  # the last 10 fixes: no truth of AUV-M
    d = np.array([[f.x, f.y, f.z] for f in got.values()])
    want = np.array([np.subtract(XS[:3], _master(f.k)[:3]) for f in got.values()])
    err = d - want
    rng = np.linalg.norm(want, axis=1)
    std = 0.01 + 0.005 * rng
    inlier = np.all(np.abs(err) < 5 * std[:, None], axis=1)
    assert 0.9 < inlier.mean() < 1.0  # 2 % outliers of 1 m
    z = err[inlier] / std[inlier, None]
    assert abs(float(np.std(z)) - 1.0) < 0.1
    # The fix reports the variance of the range it measured, as the USBL does.
    f = next(iter(got.values()))
    assert f.var[0] == pytest.approx((0.01 + 0.005 * math.sqrt(f.x**2 + f.y**2 + f.z**2)) ** 2)


def test_relative_fix_errors_are_one_line() -> None:
    with pytest.raises(ConfigError, match=r"sensors\.master\.relative\.enabled: the relative fix is AUV-S's"):
        load_scenario(scenario="navigation", overrides=["sensors.master.relative.enabled=true"])
    with pytest.raises(ConfigError, match=r"history_length: must be >= the relative fix latency"):
        load_scenario(scenario="navigation", overrides=["sensors.slave.relative.latency=3.0"])
    with pytest.raises(ConfigError, match=r"navigation\.slave\.pose2_config\[5\]: yaw cannot be fused"):
        yaw = "navigation.slave.pose2_config=[1,1,0,0,0,1,0,0,0,0,0,0,0,0,0]"
        load_scenario(scenario="navigation", overrides=[yaw])
    from auv_sync_ros.launch import Graph

    with pytest.raises(ConfigError, match=r"sensors\.slave\.relative\.enabled: needs a sensor of AUV-M"):
        Graph(load_scenario(overrides=["sensors.slave.relative.enabled=true"]))


# -- the filter in AUV-M's frame ------------------------------------------------------------------


def _slave(inputs: tuple[str, ...] = ("pose0", "pose2"), lag: float = 0.25) -> Estimator:
    return Estimator(EstimatorParams(output_time_constant=lag), SC.slave, SC.dt, XS, inputs)


def test_a_relative_fix_is_the_fix_of_auv_m_s_estimate_plus_the_difference() -> None:
    """Fused as the absolute fix ``p_M_hat(t_j) + d`` at its stamp would be (the USBL path, re-fused
    from t_j), on the axes ``pose2_config`` names (x, y), by a filter already as unsure of its place
    as AUV-S is of its place in AUV-M's frame: the first fix enters the frame, adding AUV-M's
    position covariance (a start covariance larger by it is the same: nothing depends on position).
    Of the filter's state: no output lag (the reference's correction would reach the output at its
    own stamp's sample, not at the relative fix's arrival)."""
    cov_m = np.diag([4e-4, 9e-4, 1e-4])
    frame = np.diag([4e-4, 9e-4, 0.0])
    p0 = list(EstimatorParams().initial_estimate_covariance)
    p0[0] += 4e-4
    p0[1] += 9e-4
    rel = _slave(lag=0.0)
    ref = Estimator(EstimatorParams(pose1_config=EstimatorParams().pose2_config,
                                    initial_estimate_covariance=tuple(p0), output_time_constant=0.0),
                    SC.slave, SC.dt, XS, ("pose0", "pose1"))  # fmt: skip
    for k in range(60):
        rel.reference(k, (4.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), cov_m)  # AUV-M at rest
        fix = RelativeReading(k - 10, -3.1, -3.8, 2.0, (1e-4,) * 3) if k == 30 else None
        a = rel.step(k, Readings(relative=fix), (0.0,) * 5)
        usbl = UsblReading(20, 0.9, -1.8, 3.0, (1e-4,) * 3) if k == 30 else None
        b = ref.step(k, Readings(usbl=usbl), (0.0,) * 5)
        if k < 30:  # no fix yet: AUV-S's absolute estimate, nothing of AUV-M's frame
            np.testing.assert_allclose(a.cov[:3, :3] + frame, b.cov[:3, :3], rtol=0, atol=1e-15)
        else:
            np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
            # The filter's own covariance is the reference's; what it outputs adds the frame's (x, y).
            np.testing.assert_allclose(rel.p, b.cov, rtol=0, atol=1e-15)
            np.testing.assert_allclose(a.cov[:3, :3] - b.cov[:3, :3], frame, rtol=0, atol=1e-15)
    assert rel.counts["pose2"].fused == 1 and rel.counts["pose2"].refused == 0


def test_the_position_moves_with_auv_m_s_frame_and_a_fix_without_it_is_refused() -> None:
    """A correction of AUV-M's estimate (its position jumps by 5 cm at sample 40) moves AUV-S's
    position by the same 5 cm at the same sample, once AUV-S is in the frame (after its first fix);
    AUV-M's motion at its estimated velocity moves nothing. A fix whose instant has no estimate of
    AUV-M is refused and counted."""
    def run(speed: float, jump: float) -> tuple[Estimator, np.ndarray]:
        est = _slave()
        xs = []
        for k in range(80):
            px = 4.0 + speed * SC.dt * k + (jump if k >= 40 else 0.0)
            est.reference(k, (px, 2.0, 1.0, 0.0, 0.0, speed, 0.0, 0.0, 0.0, 0.0), np.eye(3) * 1e-4)
            fix = RelativeReading(0, -3.0, -4.0, 2.0, (1e-4,) * 3) if k == 10 else None
            xs.append(est.step(k, Readings(relative=fix), (0.0,) * 5).x)
        return est, np.array(xs)

    est, jumped = run(1.0, 0.05)
    _, moving = run(1.0, 0.0)
    _, still = run(0.0, 0.0)
    np.testing.assert_allclose(moving, still, rtol=0, atol=1e-12)
    d = jumped - moving
    np.testing.assert_allclose(d[:40], 0.0, atol=1e-12)
    np.testing.assert_allclose(d[40:, 0], 0.05, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[40:, 1:], 0.0, atol=1e-12)
    est.step(80, Readings(relative=RelativeReading(-500, 0.0, 0.0, 0.0, (1e-4,) * 3)), (0.0,) * 5)
    assert est.counts["pose2"].refused == 1 and est.counts["pose2"].fused == 1


def test_the_heading_turns_with_auv_m_s_frame_and_its_variance_is_added() -> None:
    """A correction of AUV-M's heading (its estimate jumps by 0.02 rad at sample 40) turns AUV-S's
    heading by the same 0.02 rad at the same sample, once AUV-S is in the frame; AUV-M turning at its
    estimated rate turns nothing. AUV-S's heading is AUV-M's frame's, so the variance it outputs adds
    AUV-M's heading variance, as its position's adds AUV-M's position covariance."""
    def run(rate: float, jump: float, offset: float | None = None) -> tuple[np.ndarray, list[float]]:
        est = _slave()
        xs, var = [], []
        for k in range(80):
            psi = rate * SC.dt * k + (jump if k >= 40 else 0.0)
            if offset is not None:  # AUV-M's heading offset so that it crosses pi, then wrapped
                psi = math.remainder(psi + offset, 2.0 * math.pi)
            est.reference(k, (4.0, 2.0, 1.0, 0.0, psi, 0.0, 0.0, 0.0, 0.0, rate), np.eye(3) * 1e-4, 4e-5)
            fix = RelativeReading(0, -3.0, -4.0, 2.0, (1e-4,) * 3) if k == 10 else None
            e = est.step(k, Readings(relative=fix), (0.0,) * 5)
            xs.append(e.x)
            var.append(e.cov[4, 4] - est.p[4, 4])
        return np.array(xs), var

    jumped, var = run(0.1, 0.02)
    turning, _ = run(0.1, 0.0)
    still, _ = run(0.0, 0.0)
    np.testing.assert_allclose(turning[:, 4], still[:, 4], rtol=0, atol=1e-12)
    # AUV-M's heading as the graph gives it, wrapped to (-pi, pi] from its quaternion, turns
    # AUV-S's as the unwrapped one does (across the wrap, a step of 2 pi less the turn).
    wrapped = run(0.1, 0.0, offset=math.pi - 0.5 * 0.1 * SC.dt * 80)[0]
    np.testing.assert_allclose(wrapped[:, 4], turning[:, 4], rtol=0, atol=1e-12)
    d = jumped[:, 4] - turning[:, 4]
    np.testing.assert_allclose(d[:40], 0.0, atol=1e-12)
    np.testing.assert_allclose(d[40:], 0.02, rtol=0, atol=1e-12)
    assert var[:10] == [0.0] * 10 and var[10:] == pytest.approx([4e-5] * 70, rel=1e-9)


def test_with_the_link_auv_s_is_kept_in_the_frame_of_auv_m_as_the_link_gives_it() -> None:
    """With the acoustic link, AUV-S's frame is AUV-M as the link gives it (the controller's AUV-M,
    ``NavigationLoop.slave(..., frame)``; ``simulate()`` passes the link's output): a jump of that
    state by 5 cm at sample 150 (a delivery after a lost packet) moves AUV-S's published position
    by 5 cm at the same sample and from then on, so the E1 the controller regulates does not jump;
    without a frame given, AUV-S's frame is AUV-M's estimate and nothing moves."""
    sc = load_scenario(scenario="navigation", overrides=["link.enabled=true", "master_knowledge=measured",
                                                         "duration=2.5"])  # fmt: skip
    tr = simulate(sc, "osm_adp")
    xm, xs = np.hstack([tr.eta_m, tr.nu_m]), np.hstack([tr.eta_s, tr.nu_s])

    def run(jump: float | None) -> np.ndarray:
        nav, out = NavigationLoop(sc), []
        for k in range(len(tr)):
            us = tuple(tr.wrench_s[k - 1]) if k else (0.0,) * 5
            em = nav.master(k, tuple(xm[k]), sc.master_input)
            frame = None if jump is None else (em[0] + (jump if k >= 150 else 0.0), *em[1:])
            out.append(nav.slave(k, tuple(xs[k]), us, frame))
        return np.array(out)

    base, moved, unframed = run(0.0), run(0.05), run(None)
    d = moved[:, 0] - base[:, 0]
    np.testing.assert_array_equal(d[:150], 0.0)
    np.testing.assert_allclose(d[150:], 0.05, rtol=0, atol=1e-9)  # the fixes of 1 and 2 s in it too
    np.testing.assert_array_equal(base, unframed)  # the frame given is AUV-M's estimate: the same


# -- the closed loop ------------------------------------------------------------------------------


@pytest.mark.slow
def test_relative_navigation_meets_the_targets_where_two_absolute_fixes_do_not() -> None:
    """`navigation` (200 s, seed 5), OSM-ADP, true states: issue 20's targets, steady |E1|_x <= 5e-3 m
    and TV(tau_x) <= 100, with AUV-S's relative fix and the estimators' output lag
    (docs/navigation.md measures 0.0017 m and 8; without the lag 0.0012 m and 160), and many times
    that error with AUV-S's own USBL instead (two absolute errors)."""
    own = ["sensors.slave.relative.enabled=false", "sensors.slave.usbl.enabled=true",
           "sensors.slave.usbl.head=[0.0,0.0,2.0]", "navigation.slave.pose1_rejection_threshold=4.0"]
    out = {}
    for name, over in (("relative", []), ("own usbl", own)):
        sc = load_scenario(scenario="navigation", overrides=over)
        m = compute_metrics(simulate(sc, "osm_adp"), scenario=sc)
        out[name] = (m["steady_state_abs_error"][0], m["total_variation_tau"][0])
        assert m["envelope_violations"] == 0
    print(out)
    (e_rel, tv_rel), (e_own, _) = out["relative"], out["own usbl"]
    assert e_rel <= 5e-3 and tv_rel <= 100.0
    assert e_own >= 3 * e_rel
