"""The one plant step: RK4 under zero-order hold, and the model's domain checked at one limit."""

from __future__ import annotations

import math

import pytest

from auv_sync_ros.core import PAPER_MASTER, PAPER_SLAVE, THETA_LIMIT, body_rhs, plant_step, rk4_step, simulate
from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.errors import ModelError

X0 = (1.0, -2.0, 3.0, 0.1, 0.4, 0.5, -0.2, 0.1, 0.05, -0.03)
U = (10.0, -5.0, 3.0, 1.0, -2.0)


@pytest.mark.parametrize("substeps", [1, 3])
def test_plant_step_is_substeps_rk4_steps(substeps: int) -> None:
    dt = 0.01
    h = dt / substeps
    x = X0
    for j in range(substeps):
        x = rk4_step(body_rhs, 2.0 + j * h, x, U, h, PAPER_SLAVE)
    assert plant_step(2.0, X0, U, PAPER_SLAVE, dt, substeps) == x


def _pitching(theta: float, q: float) -> tuple[float, ...]:
    return (0.0, 0.0, 0.0, theta, 0.0, 0.0, 0.0, 0.0, q, 0.0)


def test_state_crossing_the_model_limit_is_refused_at_that_limit() -> None:
    # Lands between THETA_LIMIT (85 deg) and 1.5 rad: the offline loop used to check from 1.5 rad
    # only, so this state went on unchecked while the plant node (from 1.4 rad) refused it.
    x = _pitching(THETA_LIMIT - 0.004, 1.0)
    nxt = rk4_step(body_rhs, 0.0, x, (0.0,) * 5, 0.01, PAPER_MASTER)
    assert THETA_LIMIT <= abs(nxt[3]) < 1.5
    with pytest.raises(ModelError, match=r"master state at t = 0\.01 s: \|theta\| = 85\.\d deg >= 85 deg"):
        plant_step(0.0, x, (0.0,) * 5, PAPER_MASTER, 0.01)


def test_state_just_inside_the_limit_passes() -> None:
    x = _pitching(THETA_LIMIT - 0.02, 0.0)
    out = plant_step(0.0, x, (0.0,) * 5, PAPER_MASTER, 0.01)
    assert abs(out[3]) < THETA_LIMIT


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_is_refused(bad: float) -> None:
    with pytest.raises(ModelError, match=r"slave state at t = 0\.01 s: non-finite value"):
        plant_step(0.0, X0, (bad, 0.0, 0.0, 0.0, 0.0), PAPER_SLAVE, 0.01)


def test_simulate_stops_at_the_same_limit() -> None:
    # A master that starts pitching at 2 rad/s reaches 85 deg within the first second.
    sc = Scenario(duration=2.0, nu0_master=(0.0, 0.0, 0.0, 2.0, 0.0), eta0_master=(0.0, 0.0, 0.0, 1.2, 0.0))
    with pytest.raises(ModelError, match=r"master state at t = \d\.\d\d s: \|theta\| = 8[5-9]\.\d deg"):
        simulate(sc, "osm_adp")
