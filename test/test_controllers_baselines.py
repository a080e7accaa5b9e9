"""PID and SMC baselines, the OSM-ADP ablations: laws by hand, bounds, memory, anti-windup, tuning."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_sync_ros.core import CONTROLLERS, ControllerState, Scenario, make_controller, simulate
from auv_sync_ros.core.baselines import PidParams, SmcParams, pid_gains, smc_gains
from auv_sync_ros.core.vehicle import body_input_for, earth_terms, input_gain

SC = Scenario()
XM = (0.3, -0.2, 0.1, 0.05, 0.4, 0.5, 0.1, -0.05, 0.02, 0.03)
XS = (0.1, 0.1, 0.3, 0.0, 0.35, 0.2, 0.0, 0.0, 0.0, 0.01)

pos = st.floats(-5.0, 5.0, allow_nan=False)
ang = st.floats(-1.2, 1.2, allow_nan=False)
rate = st.floats(-2.0, 2.0, allow_nan=False)
states = st.tuples(pos, pos, pos, ang, st.floats(-20, 20), rate, rate, rate, rate, rate)


def _drift(xm, xs):
    """E1, E2 and d = a_S - a_M, independently of the controllers' helper."""
    vs, as_ = earth_terms(xs, SC.slave)
    vm, am = earth_terms(xm, SC.master)
    e1 = np.subtract(xs[:5], xm[:5])
    return e1, np.subtract(vs, vm), np.subtract(as_, am)


def test_every_controller_is_built_and_steps_from_its_initial_state():
    for name in CONTROLLERS:
        ctrl = make_controller(name, SC)
        res = ctrl.step(0.0, SC.x0_master, SC.x0_slave, ctrl.initial_state())
        assert ctrl.name == name
        assert all(np.isfinite(res.wrench))


def test_pid_law_by_hand_and_integral_in_memory():
    pid = make_controller("pid", SC)
    p = SC.pid
    e1, e2, d = _drift(XM, XS)
    st0 = ControllerState((), (0.1, -0.2, 0.0, 0.05, 0.0))
    res = pid.step(2.0, XM, XS, st0)
    want = -(np.multiply(p.kp, e1) + np.multiply(p.ki, st0.memory) + np.multiply(p.kd, e2)) - d
    np.testing.assert_allclose(res.tau, np.clip(want, -np.array(p.gamma), p.gamma), atol=1e-12)
    np.testing.assert_allclose(res.state.memory, np.add(st0.memory, SC.dt * e1), atol=1e-15)
    # The body command realises tau through the master's input feedforward, as every controller.
    fm = input_gain(XM, SC.master, SC.master_input)
    np.testing.assert_allclose(res.wrench, body_input_for(XS, SC.slave, np.add(res.tau, fm)), rtol=1e-12)
    # Frozen adaptation holds the integral too.
    assert pid.step(2.0, XM, XS, st0, adapt=False).state == st0


def test_pid_anti_windup_clamps_and_stops_integrating_into_the_clip():
    sc = dataclasses.replace(SC, pid=dataclasses.replace(SC.pid, integral_limit=(0.05,) * 5))
    pid = make_controller("pid", sc)
    far = (10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # slave far behind: x, y, z clip
    st0 = ControllerState((), (0.0,) * 5)
    res = pid.step(0.0, far, SC.x0_slave, st0)
    assert np.all(np.abs(res.tau) <= np.array(sc.pid.gamma))
    assert res.tau[:3] == (10.0, 10.0, 10.0)
    assert res.state.memory[:3] == (0.0, 0.0, 0.0)  # clipped upwards, E1 < 0 would push further
    near = (0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mem = ControllerState((), (0.049, 0.0, 0.0, 0.0, 0.0))
    for _ in range(5):
        mem = pid.step(0.0, (0.0,) * 10, near, mem).state  # E1_x = +0.2: integrates up to the clamp
    assert mem.memory[0] == pytest.approx(0.05)


def test_smc_law_by_hand_inside_and_outside_the_boundary_layer():
    smc = make_controller("smc", SC)
    p = SC.smc
    e1, e2, d = _drift(XM, XS)
    s = np.multiply(p.K, e1) + e2
    want = -(np.multiply(p.K, e2) + d) - np.multiply(p.k, np.clip(s / np.array(p.boundary_layer), -1, 1))
    res = smc.step(1.0, XM, XS, smc.initial_state())
    np.testing.assert_allclose(res.tau, np.clip(want, -np.array(p.gamma), p.gamma), atol=1e-12)
    assert res.state == smc.initial_state()
    thin = dataclasses.replace(SC, smc=dataclasses.replace(p, boundary_layer=(0.06,) * 5))
    out = make_controller("smc", thin).step(1.0, XM, XS, smc.initial_state())
    assert np.all(np.abs(out.tau) <= np.array(p.gamma))


@settings(max_examples=60, deadline=None)
@given(xm=states, xs=states, t=st.floats(0.0, 30.0))
def test_every_controller_keeps_its_bound(xm, xs, t):
    for name in CONTROLLERS:
        ctrl = make_controller(name, SC)
        res = ctrl.step(t, xm, xs, ctrl.initial_state())
        gamma = getattr(SC, "adp" if name == "adp" else name if name in ("pid", "smc") else "osm_adp").gamma
        assert all(abs(v) <= g for v, g in zip(res.tau, gamma, strict=True)), name
        assert all(abs(v) <= m for v, m in zip(res.wrench, SC.wrench_limit, strict=True)), name


@pytest.mark.parametrize("name", ["pid", "smc"])
def test_baselines_feed_forward_master_accel_instead_of_the_model(name):
    """The baselines command AUV-M's acceleration plus feedback: given AUV-M's exact acceleration
    they send the same wrench as with the model, and no part of AUV-M's model is used."""
    _, am = earth_terms(XM, SC.master)
    fm = input_gain(XM, SC.master, SC.master_input)
    acc = [a + f for a, f in zip(am, fm, strict=True)]
    ctrl = make_controller(name, SC)
    model = ctrl.step(1.0, XM, XS, ctrl.initial_state())
    est = ctrl.step(1.0, XM, XS, ctrl.initial_state(), master_accel=acc)
    np.testing.assert_allclose(est.wrench, model.wrench, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(est.tau, np.add(model.tau, fm), atol=1e-12)
    wrong = dataclasses.replace(SC, master=dataclasses.replace(SC.master, mass=1.0, bg=0.5),
                                master_input=(9.0,) * 5)  # fmt: skip
    other = make_controller(name, wrong).step(1.0, XM, XS, ctrl.initial_state(), master_accel=acc)
    assert other.wrench == est.wrench


def test_ablations_switch_off_one_part_each():
    short = dataclasses.replace(SC, duration=3.0)
    fixed = simulate(short, "osm_adp_fixed")
    assert np.all(fixed.weights == fixed.weights[0])
    assert not np.all(simulate(short, "osm_adp").weights == fixed.weights[0])
    noppc = simulate(short, "osm_adp_noppc")
    np.testing.assert_array_equal(noppc.S, noppc.s)
    assert not noppc.guard.any()
    # Without the mapping the gain near s = 0 is W / r (5 1/s), not W / (r rho^2): tau(0) is the paper's
    # -gamma tanh(W s / (gamma r)).
    s0 = np.array(noppc.s[0])
    gamma = np.array(SC.osm_adp.gamma)
    np.testing.assert_allclose(noppc.tau[0], -gamma * np.tanh(5.0 * s0 / gamma))


def test_pole_placement_of_the_tuned_structure():
    """pid_gains places all three poles of p^3 + kd p^2 + kp p + ki at -omega; smc_gains places the
    surface pole K and the boundary-layer pole k / phi at -omega."""
    w = 0.7
    g = pid_gains(w)
    roots = np.roots([1.0, g["kd"][0], g["kp"][0], g["ki"][0]])
    np.testing.assert_allclose(roots.real, -w, atol=1e-4)
    assert g["integral_limit"][0] * g["ki"][0] == pytest.approx(10.0)
    h = smc_gains(w)
    assert h["K"][0] == w and h["k"][0] / h["boundary_layer"][0] == pytest.approx(w)
    assert PidParams() == PidParams(**pid_gains(0.628)) and SmcParams() == SmcParams(**smc_gains(1.09))


@pytest.mark.slow
def test_tuning_procedure_reproduces_the_defaults(compiled_core):
    """The whole procedure (~20 nominal 200-s missions) on the compiled core, which returns
    simulate()'s Trajectory (test_fast_core.py); its two end points are checked on simulate() here."""
    from auv_sync_ros.analysis.tune import _with, peak_tau, tune
    from auv_sync_ros.core.baselines import PID_BANDWIDTH, SMC_BANDWIDTH
    from auv_sync_ros.core.fast import simulate_fast

    res = tune(engine=simulate_fast)
    assert f"{res['pid']['omega']:.3g}" == f"{PID_BANDWIDTH:.3g}"
    assert f"{res['smc']['omega']:.3g}" == f"{SMC_BANDWIDTH:.3g}"
    assert res["pid"]["peak"] == pytest.approx(res["target_peak"], rel=1e-3)
    assert peak_tau(SC, "osm_adp") == res["target_peak"]
    assert peak_tau(_with(SC, "pid", res["pid"]["omega"]), "pid") == res["pid"]["peak"]


def test_bench_times_every_step_side_by_side_with_its_ratio_to_the_paper():
    from auv_sync_ros.bench import offline

    figs, trajs = offline.core_figures(dataclasses.replace(SC, duration=0.5), runs=1, step_samples=10,
                                       step_repeats=2)  # fmt: skip
    ids = {f["id"]: f for f in figs}
    assert set(trajs) == set(CONTROLLERS)
    for name in CONTROLLERS:
        assert ids[f"step.{name}.us"]["value"] > 0
        if name != "osm_adp":
            ratio = ids[f"step.{name}.ratio"]
            assert ratio["target"] == {"op": "<=", "value": 2.0}
            assert ratio["value"] > 0
