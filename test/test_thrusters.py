"""Thruster layouts, allocation, thruster dynamics and failures (core/actuation, docs/thrusters.md)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from auv_sync_ros.config import THRUSTERS_DIR, layout_names, load_layout, load_scenario
from auv_sync_ros.core import Scenario, compute_metrics, simulate
from auv_sync_ros.core.actuation.allocation import Allocator, axis_capacity
from auv_sync_ros.core.actuation.dynamics import Actuation, FaultTolerantAllocation, ThrusterDynamics
from auv_sync_ros.core.actuation.thrusters import (
    Failure,
    Thruster,
    ThrusterLayout,
    Thrusters,
    parse_failures,
    parse_runtime_failures,
)
from auv_sync_ros.errors import ConfigError

SIX = load_layout("paper_six")
SCALE = np.array([60.0, 60.0, 60.0, 30.0, 40.0])


def test_library_layouts_load_and_b_is_the_closed_form() -> None:
    assert {"paper_six", "paper_five"} <= set(layout_names())
    # Column (d, (r x d)_y, (r x d)_z) = (d, r_z d_x - r_x d_z, r_x d_y - r_y d_x).
    expect = np.array([
        [1, 1, 0, 0, 0, 0],
        [0, 0, 0, 0, 1, 1],
        [0, 0, 1, 1, 0, 0],
        [0, 0, -0.6, 0.6, 0, 0],
        [0.25, -0.25, 0, 0, 0.7, -0.7],
    ])  # fmt: skip
    np.testing.assert_allclose(SIX.B, expect, atol=1e-15)
    assert load_layout("paper_five").n == 5
    assert load_layout(str(THRUSTERS_DIR / "paper_six.yaml")) == SIX


@pytest.mark.parametrize(
    ("thrusters", "message"),
    [
        ([Thruster("a", (0, 0, 0), (1, 0, 0))] * 1, "rank 1"),
        ([Thruster(f"t{i}", (0, 0, 0), d)
          for i, d in enumerate(((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1)))],
         "rank 3"),
        ([Thruster("a"), Thruster("a")], "names must be unique"),
    ],
)  # fmt: skip
def test_non_spanning_layout_is_refused(thrusters: list[Thruster], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        ThrusterLayout("bad", tuple(thrusters))


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"min_thrust": 10.0}, r"a\.min_thrust: must be in \[-1e\+06, 0\)"),
        ({"max_thrust": -5.0}, r"a\.max_thrust: must be in \(0, 1e\+06\]"),
        ({"direction": (0, 0, 0)}, r"a\.direction: must not be the zero vector"),
        ({"deadband": 200.0}, r"a\.deadband: must be < min"),
        ({"time_constant": -1.0}, r"a\.time_constant: must be in \[0, 10\]"),
    ],
)
def test_bad_thruster_values_name_the_key(kw: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Thruster("a", **kw)  # type: ignore[arg-type]


def test_failures_parse_from_list_or_text_and_are_checked() -> None:
    fl = parse_failures([{"index": 2, "time": 50, "mode": "stuck", "value": 10}, {"index": 0, "time": 5}])
    assert [f.text() for f in fl] == ["0@5:zero", "2@50:stuck=10"]
    assert parse_failures("0@5:zero; 2@50:stuck=10") == fl
    th = Thrusters(layout="paper_six", failures=[{"index": 1, "time": 50.0}], spec=SIX)  # type: ignore[arg-type]
    assert th.failures == "1@50:zero"
    for bad, msg in [
        (
            "9@50:zero",
            r"thrusters.failures\[0\].index: must be < 6 \(layout paper_six has 6 thrusters\), got 9",
        ),
        ("1@50:stuck=99", r"thrusters.failures\[0\].value: must be in \[-40, 51\]"),
        ("1@50:melted", r"thrusters.failures\[0\].mode: must be one of zero, stuck"),
        ("1@-3:zero", r"thrusters.failures\[0\].time: must be >= 0"),
        ("x", r"thrusters.failures\[0\]: must look like"),
        ("1@1:zero; 1@2:zero", "fails twice"),
    ]:
        with pytest.raises(ConfigError, match=bad and msg):
            Thrusters(layout="paper_six", failures=bad, spec=SIX)


def test_scenario_key_and_bad_input() -> None:
    sc = load_scenario(overrides=["thrusters.layout=paper_six", "thrusters.failures=1@50:zero"])
    assert sc.thrusters.spec == SIX and sc.thrusters.failure_list == (Failure(1, 50.0),)
    assert load_scenario().thrusters.spec is None  # none: today's body wrench
    with pytest.raises(ConfigError, match=re.escape("thrusters.layout: unknown layout 'nope'")):
        load_scenario(overrides=["thrusters.layout=nope"])
    with pytest.raises(ConfigError, match=re.escape("thruster_lag.time_constant: must be 0 with")):
        load_scenario(overrides=["thrusters.layout=paper_six", "thruster_lag.time_constant=0.2"])
    with pytest.raises(ConfigError, match=re.escape("thrusters.layout: layout 'paper_six' is not loaded")):
        simulate(Scenario(duration=0.02, thrusters=Thrusters(layout="paper_six")))


def test_cli_bad_layout_is_one_line_exit_2(tmp_path: object) -> None:
    from pathlib import Path

    p = Path(str(tmp_path)) / "flat.yaml"
    p.write_text("thrusters:\n  - {name: a, direction: [1, 0, 0]}\n  - {name: b, direction: [0, 1, 0]}\n")
    for override in (f"thrusters.layout={p}", "thrusters.layout=paper_six", "thrusters.layout=paper_six"):
        extra = ["--set", "thrusters.failures=7@1:zero"] if override.endswith("six") else []
        r = subprocess.run([sys.executable, "-m", "auv_sync_ros.cli", "simulate", "--set", override, *extra,
                            "--set", "duration=0.02", "--out", str(Path(str(tmp_path)) / "out")],
                           check=False, capture_output=True, text=True, timeout=120)  # fmt: skip
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert ("rank 2" in lines[0]) if "flat" in override else ("must be < 6" in lines[0])


def _objective(w: np.ndarray, b: np.ndarray, f: np.ndarray, tau: np.ndarray) -> float:
    return float(np.sum((w * (b @ f - tau)) ** 2))


@pytest.mark.parametrize("failed", [None, 0, 4])
def test_constrained_allocation_10000_demands_against_lsq_linear(failed: int | None) -> None:
    """Attainable demands reproduced to 1e-9; unattainable ones: the weighted objective equals
    scipy's bounded least squares (an independent solver) to 1e-6 (relative)."""
    alloc = Allocator(SIX, "constrained", (1.0, 1.0, 1.0, 10.0, 10.0))
    if failed is not None:
        alloc.plan({failed: 0.0})
    free = [i for i in range(SIX.n) if i != failed]
    b, w = SIX.B[:, free], alloc.weight
    rng = np.random.default_rng(21 + (failed or 0))
    n_demands = 10_000 if failed is None else 2_000
    counts = [0, 0]
    for _ in range(n_demands):
        tau = rng.normal(size=5) * SCALE * rng.uniform(0.05, 2.0)
        f = alloc.allocate(tau)
        assert np.all(f >= SIX.f_min - 1e-12) and np.all(f <= SIX.f_max + 1e-12)
        if failed is not None:
            assert f[failed] == 0.0
        ref = lsq_linear(w[:, None] * b, w * tau, bounds=(SIX.f_min[free], SIX.f_max[free]), method="bvls",
                         tol=1e-13, lsq_solver="exact")  # fmt: skip
        o_ref, o = _objective(w, b, ref.x, tau), _objective(w, SIX.B, f, tau)
        if o_ref < 1e-14:
            counts[0] += 1
            assert np.abs(SIX.B @ f - tau).max() <= 1e-9
        else:
            counts[1] += 1
            assert abs(o - o_ref) <= 1e-6 * max(1.0, o_ref)
    assert min(counts) > n_demands // 10  # both kinds of demand were drawn


def test_least_thrust_among_exact_solutions_satisfies_kkt() -> None:
    """``min ||f|| s.t. B f = tau, box``: optimal iff ``f = clip(B^T lam, f_min, f_max)`` for some lam
    (the KKT conditions of the QP: the gradient 2 f is B^T lam plus the active bounds' normals)."""
    alloc = Allocator(SIX)
    rng = np.random.default_rng(5)
    done = bound = 0
    while done < 500:
        tau = rng.normal(size=5) * SCALE * 0.7
        if not alloc.attainable(tau):
            continue
        f = alloc.allocate(tau)
        free = (f > SIX.f_min + 1e-9) & (f < SIX.f_max - 1e-9)
        lam = np.linalg.lstsq(SIX.B[:, free].T, f[free], rcond=None)[0]
        g = SIX.B.T @ lam
        np.testing.assert_allclose(g[free], f[free], atol=1e-8)
        assert np.all(g[f <= SIX.f_min + 1e-9] <= SIX.f_min[f <= SIX.f_min + 1e-9] + 1e-8)
        assert np.all(g[f >= SIX.f_max - 1e-9] >= SIX.f_max[f >= SIX.f_max - 1e-9] - 1e-8)
        bound += int(not free.all())
        done += 1
    assert bound > 10  # demands with active limits were among them


def test_pinv_is_the_anchor_pseudo_inverse_then_clamp() -> None:
    alloc = Allocator(SIX, "pinv")
    rng = np.random.default_rng(1)
    for _ in range(200):
        tau = rng.normal(size=5) * SCALE
        ref = np.clip(np.linalg.pinv(SIX.B) @ tau, SIX.f_min, SIX.f_max)
        np.testing.assert_allclose(alloc.allocate(tau), ref,
                                   atol=1e-12)  # fmt: skip


def test_envelope_per_axis_and_after_failures() -> None:
    env = axis_capacity(SIX)
    # X: both stern thrusters at the reverse limit 40 N each -> 80 N; M: both verticals 40 N x 0.6 m x 2.
    np.testing.assert_allclose(env[[0, 2, 3]], [80.0, 80.0, 48.0], rtol=1e-5)
    dead_vertical = axis_capacity(SIX, [Failure(2, 0.0)])
    assert dead_vertical[2] == 0.0 and dead_vertical[3] == 0.0  # Z and M share the remaining one
    np.testing.assert_allclose(axis_capacity(SIX, [Failure(0, 0.0)])[0], 40.0, rtol=1e-5)


def test_thruster_lag_is_the_exact_first_order_response() -> None:
    lay = ThrusterLayout("one", tuple(replace(t, time_constant=0.5) for t in SIX.thrusters))
    dyn = ThrusterDynamics(lay, (), 0.01)
    cmd = [20.0, 0, 0, 0, 0, 0]
    for k in range(100):
        mean = dyn.step(k, cmd)
    t1, t0 = 1.0, 0.99  # the mean over [0.99, 1.0) of 20 (1 - e^{-t/T})
    exact = 20.0 * (1.0 - 0.5 / 0.01 * (math.exp(-t0 / 0.5) - math.exp(-t1 / 0.5)))
    assert abs(mean[0] - exact) < 1e-12
    assert abs(dyn.thrust[0] - 20.0 * (1 - math.exp(-2.0))) < 1e-12


def test_failure_hits_the_plant_at_its_sample_and_the_allocator_one_later() -> None:
    th = Thrusters(layout="paper_six", failures="1@0.05:zero; 4@0.05:stuck=10", spec=SIX)
    act = Actuation(th, 0.01)
    tau = (40.0, 5.0, 3.0, 2.0, 4.0)
    rows = [act.step(k, tau) for k in range(8)]
    for k, (cmd, thrust, wrench) in enumerate(rows):
        if k >= 5:
            assert thrust[1] == 0.0 and thrust[4] == 10.0
        if k >= 6:  # re-planned: commands of the failed ones are their values
            assert cmd[1] == 0.0 and cmd[4] == 10.0
        np.testing.assert_allclose(wrench, SIX.B @ np.array(thrust), atol=1e-12)


def test_mission_with_layout_and_nominal_unchanged() -> None:
    sc = load_scenario(overrides=["thrusters.layout=paper_six", "duration=8", "thrusters.failures=0@6:zero"])
    tr = simulate(sc)
    assert tr.thrust is not None and tr.thrust_cmd is not None and tr.wrench_produced is not None
    assert tr.thrust.shape == (801, 6)
    assert np.all(tr.thrust >= SIX.f_min - 1e-9) and np.all(tr.thrust <= SIX.f_max + 1e-9)
    np.testing.assert_allclose(tr.wrench_produced, tr.thrust @ SIX.B.T, atol=1e-9)
    assert np.all(tr.thrust[600:, 0] == 0.0)
    m = compute_metrics(tr)
    assert m["thrust_used_Ns"] > 0 and m["peak_thrust_N"] <= 51.0 and 0 < m["saturation_share"] < 1
    assert len(m["wrench_shortfall_rms"]) == 5
    plain = compute_metrics(simulate(Scenario(duration=0.5)))
    assert "thrust_used_Ns" not in plain


def test_campaign_runs_a_layout_in_python_and_tables_its_thrust_metrics() -> None:
    from auv_sync_ros.campaign import _engine
    from auv_sync_ros.campaign.spec import load_plan
    from auv_sync_ros.config import SCENARIOS_DIR
    from auv_sync_ros.core.fast import simulate_fast

    sc = load_scenario(overrides=["thrusters.layout=paper_six", "duration=0.05"])
    assert _engine.engine_for(sc) is simulate and _engine.engine_for(Scenario()) is _engine.ENGINE
    with pytest.raises(ConfigError, match="thruster allocation and dynamics are not compiled"):
        simulate_fast(sc)
    cols = _engine.metric_columns(sc)
    assert {"thrust_used_Ns", "peak_thrust_N", "saturation_share", "wrench_shortfall_rms.psi"} <= set(cols)
    row = _engine.run_mission(sc, "osm_adp")
    assert row["status"] == "ok" and row["thrust_used_Ns"] > 0
    plan = load_plan(SCENARIOS_DIR.parent / "campaigns" / "thruster_failures.yaml", check_runs=True)
    assert plan.n_runs == 72 and plan.scenario(5).thrusters.failure_list[0].index == 2


def test_bench_section_reports_allocation_beside_the_controller_step() -> None:
    from auv_sync_ros.bench import validate_report
    from auv_sync_ros.bench.budget import QUICK
    from auv_sync_ros.bench.machine import machine_info
    from auv_sync_ros.bench.results import SCHEMA
    from auv_sync_ros.bench.thrusters import thruster_figures

    figs = thruster_figures(Scenario(duration=3.0), replace(QUICK, step_samples=60, step_repeats=2))
    ids = {f["id"]: f for f in figs}
    assert {"thrusters.alloc_p50_ratio", "thrusters.alloc_p99_ratio", "thrusters.alloc_p99_us"} <= set(ids)
    assert all(isinstance(f["value"], float) and f["value"] > 0 for f in figs)
    assert ids["thrusters.alloc_p99_ratio"]["target"] is not None
    report = {"schema": SCHEMA, "quick": True, "date": "2026-01-01T00:00:00+00:00", "machine": machine_info(),
              "load_average": {"start": [0.0] * 3, "end": [0.0] * 3}, "noise_note": "n", "figures": figs,
              "wall_time_s": 1.0}  # fmt: skip
    assert validate_report(report) == []


def test_runtime_failures_parse_by_index_or_name_and_refuse_in_one_line() -> None:
    got = parse_runtime_failures(SIX, "1, lat_stern", "lat_bow:10, 0:-5.5")
    assert got == {1: 0.0, 5: 0.0, 4: 10.0, 0: -5.5}
    assert parse_runtime_failures(SIX) == {}
    for oos, stuck, expect in [
        ("6", "", "out_of_service: '6' is not a thruster of layout paper_six (indices 0..5 or names"),
        ("", "lat_bow:46", "stuck: 'lat_bow:46': thrust must be in [-45, 45] N (thruster lat_bow)"),
        ("", "lat_bow", "stuck: must be THRUSTER:THRUST_N"),
        ("", "lat_bow:inf", "stuck: must be THRUSTER:THRUST_N"),
        ("", "4:1, lat_bow:2", "stuck: thruster 'lat_bow' is failed twice"),
        ("4", "4:1", "stuck: thruster '4' is failed twice"),
    ]:
        with pytest.raises(ConfigError) as err:
            parse_runtime_failures(SIX, oos, stuck)
        assert str(err.value).startswith(expect) and "\n" not in str(err.value), str(err.value)


def test_runtime_stuck_thruster_is_a_fixed_contribution_and_the_schedule_wins() -> None:
    fta = FaultTolerantAllocation(SIX, "constrained", (1.0, 1.0, 1.0, 10.0, 10.0), (Failure(4, 0.05),), 0.01)
    tau = (30.0, 5.0, 4.0, 3.0, 2.0)
    f, replanned = fta.allocate(0, tau)
    assert not replanned and np.abs(SIX.B @ f - tau).max() < 1e-9
    np.testing.assert_allclose(fta.envelope, axis_capacity(SIX), rtol=1e-12)
    fta.runtime = {4: 10.0}  # stuck at 10 N until its scheduled failure (0 N) is known, from k = 6
    f, replanned = fta.allocate(1, tau)
    assert replanned and f[4] == 10.0 and np.abs(SIX.B @ f - tau).max() < 1e-9
    ref = Allocator(SIX, "constrained", (1.0, 1.0, 1.0, 10.0, 10.0))
    ref.plan({4: 10.0})
    np.testing.assert_array_equal(f, ref.allocate(tau))
    np.testing.assert_array_equal(fta.envelope, axis_capacity(SIX, {4: 10.0}))
    assert not fta.allocate(5, tau)[1]
    f, replanned = fta.allocate(6, tau)
    assert replanned and f[4] == 0.0 and fta.known == {4: 0.0}


def test_the_envelope_message_round_trips_and_a_foreign_layout_is_refused() -> None:
    from auv_sync_ros.interface import cdr
    from auv_sync_ros.ros.conversions import envelope_dims, envelope_of

    names = [t.name for t in SIX.thrusters]
    enc = cdr.Float64ArrayEncoder(envelope_dims(names))
    data = [2.5, 80.0, 8.5, 80.0, 48.0, 6.0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 10.0, 0]
    dims, values = cdr.decode_float64_array(enc.encode(data))
    assert envelope_of(dims, values) == (2.5, (80.0, 8.5, 80.0, 48.0, 6.0), {"lat_bow": 10.0})
    assert envelope_of(dims, values[:-1]) is None  # too short
    assert envelope_of(dims, [math.nan, *values[1:]]) is None
    assert envelope_of([("t", 1, 0)], values[:1]) is None
