"""The offline closed loop: the paper's claims, metrics, and the trajectory file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_sync_ros.core import Scenario, Trajectory, compute_metrics, simulate
from auv_sync_ros.core.metrics import settling_times


@pytest.fixture(scope="module")
def runs():
    sc = Scenario()
    return {name: simulate(sc, name) for name in ("osm_adp", "adp")}


def test_osm_adp_beats_adp_on_steady_state_error_on_every_dof(runs):
    m = {k: compute_metrics(v) for k, v in runs.items()}
    osm, adp = np.array(m["osm_adp"]["steady_state_abs_error"]), np.array(m["adp"]["steady_state_abs_error"])
    assert np.all(osm < adp), (osm, adp)
    assert osm[3] < adp[3] / 10  # pitch especially (paper Section 4)


def test_osm_adp_uses_a_lower_peak_body_force(runs):
    osm = np.max(np.abs(runs["osm_adp"].wrench_s[:, :3]))
    adp = np.max(np.abs(runs["adp"].wrench_s[:, :3]))
    assert osm < adp


def test_osm_adp_settles_and_ends_near_table_3(runs):
    m = compute_metrics(runs["osm_adp"])
    assert all(t is not None and t < 15.0 for t in m["settling_time_s"])
    assert m["cost_final"] == pytest.approx(0.041, abs=0.01)  # paper Table 3 final value
    assert m["envelope_violations"] == 0


def test_sample_layout_is_zero_order_hold_at_the_controller_rate(runs):
    tr = runs["osm_adp"]
    assert len(tr) == 20001 and tr.t[1] == pytest.approx(0.01)
    np.testing.assert_allclose(tr.e1, tr.eta_s - tr.eta_m, atol=1e-15)
    # Weights row k are the ones used at sample k: row 0 is W(0).
    np.testing.assert_array_equal(tr.weights[0], [5.0] * 5)


def test_plant_substeps_converge(runs):
    fine = simulate(Scenario(duration=20.0, plant_substeps=4))
    coarse = runs["osm_adp"]
    np.testing.assert_allclose(fine.eta_s[-1], coarse.eta_s[2000], atol=1e-6)


def test_metrics_schema_and_json(runs):
    m = compute_metrics(runs["adp"], wall_time_s=1.0)
    keys = """controller duration_s dt_s settling_time_s settling_time_fine_s steady_state_abs_error
        max_abs_tau max_abs_wrench_s total_variation_tau max_sliding_ratio envelope_violations
        cost_initial cost_final wall_time_s""".split()
    for key in keys:
        assert key in m
    for key in ("settling_time_s", "steady_state_abs_error", "max_abs_tau", "total_variation_tau"):
        assert len(m[key]) == 5
    json.dumps(m, allow_nan=False)


def test_settling_time_definition():
    t = np.arange(6) * 1.0
    e = np.array(
        [[1.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.01, 0.0, 1.0], [0.2, 0.0, 1.0], [0.0, 0.0, 1.0], [0, 0, 1]]
    )
    assert settling_times(t, e, 0.05) == [4.0, 0.0, None]


def test_trajectory_round_trips_through_npz(tmp_path, runs):
    tr = runs["osm_adp"]
    tr.save_npz(tmp_path / "t.npz")
    back = Trajectory.load_npz(tmp_path / "t.npz")
    assert back.controller == "osm_adp" and back.dt == tr.dt
    np.testing.assert_array_equal(back.weights, tr.weights)
    np.testing.assert_array_equal(back.guard, tr.guard)
