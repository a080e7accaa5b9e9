"""The standoff offset (core/standoff.py): its kinematics against finite differences, the shaping
filter, the start from AUV-S's relative pose, the envelope under a goal step, bad offsets, and
offset 0 = the paper."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.core.standoff import (
    Standoff,
    StandoffParams,
    dock_error,
    offset_problem,
    relative_pose,
    standoff_errors,
)
from auv_sync_ros.errors import ConfigError

ZERO5 = (0.0,) * 5


def _motion(t: float) -> tuple[float, float, float, float, np.ndarray]:
    """A synthetic AUV-M yaw psi(t) (rate, acceleration) and offset o(t) with its derivatives."""
    psi, r, rd = 0.4 + 0.3 * t + 0.1 * t * t, 0.3 + 0.2 * t, 0.2
    o = np.array([-5.0 + 0.2 * t + 0.05 * t * t, 1.0 - 0.1 * t * t, 1.0 + 0.3 * t, 0.2 + 0.1 * t])
    return psi, r, rd, t, o


def _desired(t: float) -> np.ndarray:
    """eta_d - eta_M = P(psi) o in x, y, z, psi (closed form)."""
    psi, _, _, _, o = _motion(t)
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * o[0] - s * o[1], s * o[0] + c * o[1], o[2], o[3]])


def test_shift_rate_and_feed_forward_match_finite_differences() -> None:
    t, h = 1.3, 1e-4
    psi, r, rd, _, o = _motion(t)
    v = np.array([0.2 + 0.1 * t, -0.2 * t, 0.3, 0.1])
    a = np.array([0.1, -0.2, 0.0, 0.0])
    x_m = (0.0, 0.0, 0.0, 0.0, psi, 0.0, 0.0, 0.0, 0.0, r)  # theta = 0: psi_dot = r
    e1, e2, da, ff = standoff_errors((ZERO5, ZERO5, ZERO5, ZERO5), x_m, rd, (*o, *v, *a))
    d0, dp, dm = _desired(t), _desired(t + h), _desired(t - h)
    dot = (dp - dm) / (2 * h)
    ddot = (dp - 2 * d0 + dm) / (h * h)
    idx = [0, 1, 2, 4]
    np.testing.assert_allclose(-np.array(e1)[idx], d0, atol=1e-12)
    np.testing.assert_allclose(-np.array(e2)[idx], dot, atol=1e-7)
    np.testing.assert_allclose(np.array(ff)[idx], ddot, atol=1e-5)
    assert e1[3] == e2[3] == ff[3] == 0.0 and da == ZERO5  # no pitch offset; the drift is untouched


def test_relative_pose_inverts_the_shift() -> None:
    x_m = (3.0, -2.0, 1.5, 0.1, 0.7, 1.2, 0.3, -0.1, 0.02, 0.15)
    x_s = (-20.0, 14.0, 4.0, -0.05, 0.2, 0.5, -0.2, 0.1, 0.0, -0.1)
    o, v = relative_pose(x_m, x_s)
    from auv_sync_ros.core.controllers import errors_model

    sc = Scenario()
    errs = errors_model(x_m, x_s, sc.master, sc.slave, sc.master_input)
    e1, e2, _, _ = standoff_errors(errs, x_m, 0.0, (*o, *v, 0.0, 0.0, 0.0, 0.0))
    for i in (0, 1, 2, 4):
        assert abs(e1[i]) < 1e-12 and abs(e2[i]) < 1e-12
    dist, head = dock_error(x_m, x_s, o)
    assert dist < 1e-12 and head < 1e-12


def test_filter_respects_its_limits_and_reaches_the_goal_without_overshoot() -> None:
    p = StandoffParams()
    sd = Standoff((-5.0, 2.0, 1.0, 0.5), p, 0.01)
    sd.started = True  # from o = 0, at rest
    rows = np.array([sd.reference(k * 0.01, (0.0,) * 10, (0.0,) * 10) for k in range(12000)])
    o, v, a = rows[:, :4], rows[:, 4:8], rows[:, 8:]
    assert np.all(np.abs(v) <= np.array(p.max_rate) + 1e-12)
    assert np.all(np.abs(a) <= np.array(p.max_accel) + 1e-12)
    goal = np.array([-5.0, 2.0, 1.0, 0.5])
    np.testing.assert_allclose(o[-1], goal, atol=1e-3)
    assert np.all(o[:, 0] >= goal[0] - 1e-6) and np.all(o[:, 1] <= goal[1] + 1e-6)  # no overshoot
    # constant acceleration over a sample: the position is the exact integral of the rate
    np.testing.assert_allclose(np.diff(o, axis=0), 0.005 * (v[1:] + v[:-1]), atol=1e-12)


def test_offset_zero_is_the_paper_and_off() -> None:
    sc = Scenario()
    assert sc.make_standoff() is None
    assert load_scenario().make_standoff() is None


def _goal_step(p: StandoffParams, duration: float) -> Scenario:
    return replace(Scenario(), duration=duration, offset=(-5.0, 0.0, 1.0, 0.0),
                   standoff=replace(p, dock_offset=(-2.0, 0.0, 0.5, 0.0), dock_time=30.0))  # fmt: skip


def test_a_shaped_goal_step_stays_inside_the_envelope_an_unshaped_one_does_not() -> None:
    shaped = simulate(_goal_step(StandoffParams(), 100.0))
    assert np.max(np.abs(shaped.s) / shaped.rho) < 0.1 and not shaped.guard.any()
    assert np.all(shaped.e1[0, [0, 1, 2, 4]] == 0.0)  # started from AUV-S's relative pose
    raw = StandoffParams(bandwidth=10.0, max_rate=(100.0,) * 4, dock_max_rate=(100.0,) * 4,
                         max_accel=(100.0,) * 4)  # fmt: skip
    unshaped = simulate(_goal_step(raw, 40.0))
    assert np.max(np.abs(unshaped.s) / unshaped.rho) > 1.0 and unshaped.guard.any()
    # the shaped mission holds the final standoff: within 2 cm of the docking pose at the end
    dist, _ = dock_error(np.r_[shaped.eta_m[-1], shaped.nu_m[-1]], np.r_[shaped.eta_s[-1], shaped.nu_s[-1]],
                         (-2.0, 0.0, 0.5, 0.0))  # fmt: skip
    assert dist < 0.02


@pytest.mark.parametrize(
    ("value", "needle"),
    [((0.5, 0.0, 0.0, 0.0), "inside its hull"), ((math.nan, 0.0, 0.0, 0.0), "finite"),
     ((-5.0, 0.0, 0.0, 4.0), "relative heading"), ((1.0, 2.0), "4 elements")],
)  # fmt: skip
def test_bad_offsets_are_refused_with_one_line(value: tuple[float, ...], needle: str) -> None:
    problem = offset_problem(value, 1.5)
    assert problem is not None and needle in problem and "\n" not in problem
    assert offset_problem((0.0,) * 4, 1.5) is None and offset_problem((-5.0, 0.0, 1.0, 0.0), 1.5) is None


def test_the_scenario_refuses_an_offset_inside_the_hull() -> None:
    with pytest.raises(ConfigError, match=r"^offset: 0.5 m from AUV-M is inside its hull"):
        load_scenario(overrides=["offset=[0.5, 0, 0, 0]"])
    with pytest.raises(ConfigError, match=r"^standoff.dock_offset: .*inside its hull"):
        load_scenario(overrides=["standoff.dock_offset=[0.2, 0, 0.3, 0]"])


def test_the_recovery_mission_docks_and_its_metrics_say_when() -> None:
    import json

    from auv_sync_ros.core import compute_metrics, fast

    sc = load_scenario(scenario="recovery")
    assert math.dist(sc.eta0_slave[:3], sc.eta0_master[:3]) > 30.0  # tens of metres away
    traj = fast.simulate_fast(sc, "osm_adp")
    m = compute_metrics(traj, scenario=sc)
    json.dumps(m, allow_nan=False)
    assert m["docked"] is True and 185.0 < m["docking_time"] < 200.0
    assert m["dock_distance"] < 0.01 and m["dock_heading_error"] < 1e-3
    assert m["envelope_violations"] == 0
    # independently: the first sample ending docking.dwell of samples within both tolerances
    c, s = np.cos(traj.eta_m[:, 4]), np.sin(traj.eta_m[:, 4])
    dx, dy, dz, dpsi = sc.standoff.dock_offset
    err = traj.eta_s - traj.eta_m - np.column_stack([c * dx - s * dy, s * dx + c * dy, np.full_like(c, dz),
                                                     0 * c, np.full_like(c, dpsi)])  # fmt: skip
    inside = (np.linalg.norm(err[:, :3], axis=1) < 0.1) & (np.abs(err[:, 4]) < 0.05)
    n = round(sc.docking.dwell / sc.dt)
    runs = np.convolve(inside.astype(int), np.ones(n + 1, dtype=int), mode="valid")
    first = int(np.flatnonzero(runs == n + 1)[0]) + n
    assert m["docking_time"] == pytest.approx(traj.t[first], abs=1.5 * sc.dt)
    held = replace(sc, standoff=replace(sc.standoff, dock_time=0.0))  # never closes in: no docking pose
    assert compute_metrics(fast.simulate_fast(replace(held, duration=10.0), "osm_adp"), scenario=held)[
        "docked"] is None  # fmt: skip
    assert compute_metrics(traj)["docked"] is None  # no scenario given


def test_the_recorded_docking_criterion_round_trips_and_bad_ones_are_one_line() -> None:
    """What the launcher stores in a bag's custom data gives the analysis the same criterion."""
    from auv_sync_ros.core.metrics import docking_criterion, docking_scenario

    assert docking_criterion(Scenario()) is None  # the paper's mission: nothing recorded
    sc = load_scenario(scenario="recovery")
    back = docking_scenario(docking_criterion(sc) or "")
    assert back.docking == sc.docking
    assert back.standoff.dock_offset == sc.standoff.dock_offset
    assert back.standoff.dock_time == sc.standoff.dock_time
    for bad, needle in (("{", "does not parse"), ('{"dock_offset": [0, 0, 0, 0]}', "does not parse"),
                        ('{"dock_offset": [0.1, 0, 0, 0], "dock_time": 5, "position_tolerance": 0.1, '
                         '"heading_tolerance": 0.05, "dwell": 1}', "inside its hull")):  # fmt: skip
        with pytest.raises(ConfigError) as err:
            docking_scenario(bad)
        assert needle in str(err.value) and "\n" not in str(err.value), str(err.value)
