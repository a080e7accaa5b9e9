"""``osm_adp_robust`` (core/robust.py, docs/robust-at-sea.md): each ingredient does what the note
derives, against closed forms; the ablations switch exactly one off; the compiled mission is
simulate() with every ingredient acting; the paper's osm_adp is untouched by it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import CONTROLLERS, Scenario, compute_metrics, fast, make_controller, simulate
from auv_sync_ros.core.robust import (
    ABLATIONS,
    MEMORY,
    ROBUST_CONTROLLERS,
    OsmAdpRobust,
    RobustParams,
    project_weights,
    robust_dof,
    robust_law,
)
from auv_sync_ros.errors import ConfigError
from test.test_fast_core import assert_same

DT = 0.01


def _ctrl(name: str = "osm_adp_robust", **robust: object) -> OsmAdpRobust:
    sc = Scenario()
    if robust:
        sc = replace(sc, robust=replace(sc.robust, **robust))
    ctrl = make_controller(name, sc)
    assert isinstance(ctrl, OsmAdpRobust)
    return ctrl


def test_every_variant_is_a_registered_controller() -> None:
    assert set(ROBUST_CONTROLLERS) <= set(CONTROLLERS)
    assert len(ROBUST_CONTROLLERS) == 1 + len(ABLATIONS)
    for name in ROBUST_CONTROLLERS:
        assert make_controller(name, Scenario()).name == name


def test_each_ablation_switches_off_its_part_only() -> None:
    full = _ctrl()._dof
    # Row: k g q drho rinf mu g2r inv_gr l1 l2 l3 rho_g z_w rec comp pitch qlim ramp.
    changed = {"no_dob": {10, 14}, "no_filter": {8, 9, 10}, "no_gain_cap": {11}, "no_widen": {12},
               "no_pitch": {15}}  # fmt: skip
    for ablation, cols in changed.items():
        rows = _ctrl(f"osm_adp_robust_{ablation}")._dof
        for r_full, r_abl in zip(full, rows, strict=True):
            diff = {i for i, (a, b) in enumerate(zip(r_full, r_abl, strict=True)) if a != b}
            assert diff == cols, (ablation, diff)
    nd = _ctrl("osm_adp_robust_no_dob")._dof
    assert all(r[10] == 0.0 and r[14] == 0.0 for r in nd)
    nf = _ctrl("osm_adp_robust_no_filter")._dof
    assert all(r[8] == 1.0 and r[9] == 1.0 for r in nf)


def test_bad_robust_parameters_are_refused_with_their_name() -> None:
    with pytest.raises(ConfigError, match=r"robust\.widen_threshold"):
        RobustParams(widen_threshold=1.5)
    with pytest.raises(ConfigError, match=r"robust\.observer_bandwidth"):
        RobustParams(observer_bandwidth=(0.0,) * 5)


def _dof_run(row: tuple[float, ...], n: int, delta: float, e1: float = 0.0, e2: float = 0.0) -> list[tuple]:
    """One DOF of the error model E2_dot = tau + delta (d = 0), closed by robust_dof, exact ZOH."""
    x1 = x2 = x3 = wd = up = 0.0
    out = []
    for k in range(n):
        r = robust_dof(k * DT, DT, e1, e2, e1, e2, 0.0, 5.0, x1, x2, x3, wd, up, k == 0, row)
        x1, x2, x3, wd, up = r[9:]
        tau = r[3]
        e1, e2 = e1 + DT * e2 + 0.5 * DT * DT * (tau + delta), e2 + DT * (tau + delta)
        out.append((*r, e1, e2))
    return out


def test_the_observer_estimates_a_constant_disturbance_and_the_policy_cancels_it() -> None:
    # A constant unmodelled acceleration of 2 m/s^2 on x: x3 -> delta (double pole at 3 1/s:
    # e^{-3 t}(1 + 3 t) < 1e-6 by t = 7 s), E1 -> 0 (compensated), and tau -> -delta.
    row = _ctrl()._dof[0]
    run = _dof_run(row, 1500, 2.0, e1=0.5)
    last = run[-1]
    assert last[11] == pytest.approx(2.0, abs=1e-5)  # x3
    assert last[3] == pytest.approx(-2.0, abs=1e-4)  # tau
    assert abs(last[-2]) < 1e-4  # E1
    # Without the observer the same law leaves the offset of the paper's gain: E1 -> -delta / (K lambda).
    nodob = _dof_run(_ctrl("osm_adp_robust_no_dob")._dof[0], 1500, 2.0, e1=0.5)
    assert abs(nodob[-1][-2]) > 100 * abs(last[-2])


def test_the_policy_stays_inside_gamma_whatever_the_disturbance_estimate() -> None:
    row = _ctrl()._dof[0]
    for x3 in (-1e6, -50.0, 0.0, 50.0, 1e6):
        for e1 in (-100.0, 0.0, 100.0):
            r = robust_dof(1.0, DT, e1, 0.0, e1, 0.0, 0.0, 5.0, e1, 0.0, x3, 0.0, 0.0, False, row)
            assert abs(r[3]) < row[1]
    # At s = 0 (and a prediction that matches: u + x3 = 0) the command is exactly -(d + x3).
    r = robust_dof(50.0, DT, 0.0, 0.0, 0.0, 0.0, 1.5, 5.0, 0.0, 0.0, 0.5, 0.0, -0.5, False, row)
    assert r[3] == pytest.approx(-2.0, rel=1e-9)


def test_the_bound_widens_to_keep_the_surface_inside_and_recovers() -> None:
    ctrl = _ctrl()
    row, zw, T = ctrl._dof[0], ctrl.robust.widen_threshold, ctrl.robust.recovery_time
    t = 60.0  # rho = rho_inf = 0.2 to 1e-13
    r = robust_dof(t, DT, 0.9, 0.0, 0.9, 0.0, 0.0, 5.0, 0.9, 0.0, 0.0, 0.0, 0.0, False, row)
    rho, w = r[1], r[12]
    assert rho == pytest.approx(0.2)  # the reported bound is the specified one
    s_f = r[9] * row[0] + r[10]
    assert abs(s_f) / (rho + w) == pytest.approx(zw, rel=1e-12)  # widened just enough
    assert r[8]  # reported
    # The surface back at 0: the widening decays as exp(-t / T_r) and the flag clears at w = 0.
    w0 = w
    x1 = x2 = 0.0
    for k in range(1, 101):
        r = robust_dof(t + k * DT, DT, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, x1, x2, 0.0, w, 0.0, False, row)
        x1, x2, w = 0.0, 0.0, r[12]
    assert w == pytest.approx(w0 * math.exp(-1.0 / T), rel=1e-9)
    # Off (no_widen): no widening, the paper's guard instead.
    row_nw = _ctrl("osm_adp_robust_no_widen")._dof[0]
    r = robust_dof(t, DT, 0.9, 0.0, 0.9, 0.0, 0.0, 5.0, 0.9, 0.0, 0.0, 0.0, 0.0, False, row_nw)
    assert r[12] == 0.0 and r[8]  # clamped by the envelope guard (|s| > Z_MAX rho)


def test_the_pitch_reference_is_clamped_in_angle_and_rate() -> None:
    ctrl = _ctrl()
    lim, qlim = ctrl.robust.pitch_limit, ctrl.robust.pitch_rate_limit
    mem = (0.0,) * MEMORY
    xm = [0.0] * 10
    xm[3], xm[8] = math.radians(50.0), 0.4  # AUV-M (as seen) pitched beyond the limit, pitching up
    e1 = (0.0, 0.0, 0.0, -math.radians(50.0), 0.0)  # AUV-S level
    e2 = (0.0, 0.0, 0.0, -0.4, 0.0)
    out = robust_law(1.0, DT, xm, e1, e2, (0.0,) * 5, (5.0,) * 5, mem, ctrl._dof)
    memory = out[9]
    assert memory[3] == pytest.approx(-lim)  # x1 of theta: against the clamped reference
    assert memory[8] == pytest.approx(0.0)  # reference rate 0 beyond the limit
    assert out[1][3] == pytest.approx(e1[3] + e2[3])  # the reported s is the raw one
    xm[3], xm[8] = 0.1, 1.0  # inside the limit, pitching fast: the rate is clamped
    out = robust_law(1.0, DT, xm, (0.0, 0.0, 0.0, -0.1, 0.0), (0.0, 0.0, 0.0, -1.0, 0.0), (0.0,) * 5,
                     (5.0,) * 5, mem, ctrl._dof)  # fmt: skip
    assert out[9][8] == pytest.approx(-qlim)
    off = _ctrl("osm_adp_robust_no_pitch")
    out = robust_law(1.0, DT, xm, (0.0, 0.0, 0.0, -0.1, 0.0), (0.0, 0.0, 0.0, -1.0, 0.0), (0.0,) * 5,
                     (5.0,) * 5, mem, off._dof)  # fmt: skip
    assert out[9][8] == pytest.approx(-1.0)


def test_weights_are_projected_above_the_floor() -> None:
    w = np.array([5.0, -2.0, 0.5, 1.0, 3.0])
    assert project_weights(w, 1.0).tolist() == [5.0, 1.0, 1.0, 1.0, 3.0]
    assert w.tolist() == [5.0, -2.0, 0.5, 1.0, 3.0]  # a copy


def test_a_harsh_mission_with_every_ingredient_acting_is_simulate() -> None:
    # The harsh sea pitches AUV-M past the 30 deg limit and lets the link predict far; AUV-S starts
    # 6 m behind, so |s(0)| = 6 > rho0 = 3: the bound is widened from the first sample, then recovers.
    sc = load_scenario(scenario="harsh", overrides=["duration=60", "slave.eta0[0]=-4.0"])
    a, b = simulate(sc, "osm_adp_robust"), fast.simulate_fast(sc, "osm_adp_robust")
    assert_same(b, a)
    assert np.any(np.abs(a.eta_m_seen[:, 3]) > _ctrl().robust.pitch_limit)  # the pitch clamp acted
    assert a.guard[0] and not np.all(a.guard)  # widened at once, recovered later
    assert np.all(np.abs(a.S) < 10.0)  # the mapping never saturated (|z| <= z_w)
    assert np.all(a.weights >= 1.0)  # projected


def test_on_the_paper_scenario_it_keeps_the_transient_and_improves_the_steady_state() -> None:
    sc = replace(Scenario(), duration=40.0)
    r, p = simulate(sc, "osm_adp_robust"), simulate(sc, "osm_adp")
    peak = np.max(np.abs(r.wrench_s[:, :3]), axis=0)
    np.testing.assert_allclose(peak, np.max(np.abs(p.wrench_s[:, :3]), axis=0), rtol=0.1)
    assert r.cost[0] == pytest.approx(p.cost[0], rel=1e-9)  # U(0): the same policy at t = 0
    late = r.t > 30.0
    assert np.all(np.mean(np.abs(r.e1[late]), axis=0) <= np.mean(np.abs(p.e1[late]), axis=0))


def _paper_table(traj: object) -> dict[str, np.ndarray]:
    """The metrics of the paper's table (docs/robust-at-sea.md §4 "Nominal") where lower is better."""
    m = compute_metrics(traj)
    return {k: np.asarray(m[k], dtype=float) for k in (
        "settling_time_s", "steady_state_abs_error", "max_abs_wrench_s", "total_variation_tau",
        "envelope_violations", "cost_final")}  # fmt: skip


def test_on_the_nominal_mission_it_is_within_10_percent_of_osm_adp_on_every_metric() -> None:
    # The paper's table on 40 s of the nominal mission (every difference is in the first 10 s; the
    # 200 s figures are in the doc): no metric worse than osm_adp's by more than 10 %, U(0) equal.
    sc = load_scenario(scenario="nominal", overrides=["duration=40"])
    p = simulate(sc, "osm_adp")
    r = simulate(sc, "osm_adp_robust")
    ref, got = _paper_table(p), _paper_table(r)
    for key, value in got.items():
        assert np.all(value <= 1.1 * ref[key] + 1e-12), (key, value, ref[key])
    assert r.cost[0] == pytest.approx(p.cost[0], rel=1e-9)
    # The ramp is what meets it: compensating the model's drift from t = 0 cancels AUV-S's Munk
    # moments while it closes its offset at full force (~2x the paper's peak pitch moment).
    at_once = replace(sc, robust=replace(sc.robust, compensation_ramp=0.0))
    now = _paper_table(simulate(at_once, "osm_adp_robust"))
    assert now["max_abs_wrench_s"][3] > 2.0 * ref["max_abs_wrench_s"][3]


def test_the_envelope_rule_says_infeasible_only_after_rho_converged_and_a_full_window() -> None:
    from auv_sync_ros.core.performance import EnvelopeCheck

    chk = EnvelopeCheck((3.0,) * 5, (0.2,) * 5, (0.5,) * 5, window=10.0, share=0.1)
    assert chk.t_converged == pytest.approx(math.log(2.8 / 0.01) / 0.5)  # 11.27 s
    rng = np.random.default_rng(0)
    ratios = np.abs(rng.normal(0.0, 0.5, 4000))  # |s|/rho >= 1 in 4.6 % of the samples
    for k, r in enumerate(ratios):
        chk.add(k * DT, float(r) if k < 2500 else float(r) * 3.0)  # x3 from t = 25 s: 50 % violated
        if k * DT < chk.t_converged + 9.9:
            assert chk.verdict() is None  # a converging bound, or not a full window yet
        if k == 2499:
            assert chk.verdict() is None and chk.violation_share < 0.1  # 4.6 %: violated, not infeasible
    msg = chk.verdict()
    assert msg is not None and msg.startswith("envelope infeasible: ")
    q99 = float(np.quantile(ratios[3000:] * 3.0, 0.99))
    assert f"{q99:.2f} x rho" in msg or abs(float(msg.split(" at ")[1].split(" x")[0]) - q99) < 0.05


def test_the_harsh_sea_makes_the_paper_envelope_infeasible_for_both_controllers() -> None:
    # Measured s of the harsh sea (odometry noise alone: sigma_s ~ 0.06 against rho_inf = 0.2) and the
    # rule of the monitor: infeasible within the first 60 s, for the paper's law and the variant.
    from auv_sync_ros.core.performance import EnvelopeCheck

    sc = load_scenario(scenario="harsh", overrides=["duration=60"])
    for name in ("osm_adp", "osm_adp_robust"):
        tr = fast.simulate_fast(sc, name)
        chk = EnvelopeCheck(sc.osm_adp.rho0, sc.osm_adp.rho_inf, sc.osm_adp.mu)
        for t, r in zip(tr.t, np.max(np.abs(tr.s) / tr.rho, axis=1), strict=True):
            chk.add(float(t), float(r))
        assert chk.verdict() is not None, name
