"""The acoustic link and the acceleration estimate (core/link.py), offline, and their bad input."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.cli import main
from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.core.link import LinkParams, MasterChannel, MasterEstimatorParams, needs_channel
from auv_sync_ros.core.vehicle import earth_terms, input_gain
from auv_sync_ros.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01


def _channel(measured: bool = True, tau: float = 0.0, **link: object) -> MasterChannel:
    return MasterChannel(LinkParams(**{"enabled": True, "loss": 0.0, **link}),  # type: ignore[arg-type]
                         MasterEstimatorParams(tau=tau), measured, DT)  # fmt: skip


def _accelerating(k: int, a: float = 0.2) -> tuple[float, ...]:
    """A state moving north at constant acceleration ``a`` (psi = theta = 0: body = earth frame)."""
    t = k * DT
    return (0.5 * a * t * t, 1.0, 2.0, 0.0, 0.0, a * t, 0.0, 0.0, 0.0, 0.0)


def test_the_paper_needs_no_channel_and_its_run_is_untouched() -> None:
    sc = Scenario()
    assert not needs_channel(sc)
    traj = simulate(Scenario(duration=1.0))
    assert traj.eta_m_seen is None and traj.master_age is None
    assert needs_channel(load_scenario(None, ["master_knowledge=measured"]))
    assert needs_channel(load_scenario(None, ["link.enabled=true"]))


def test_off_link_passes_every_sample_at_once() -> None:
    ch = MasterChannel(LinkParams(), MasterEstimatorParams(), False, DT)
    for k in range(50):
        x = _accelerating(k)
        out = ch.step(k, x)
        assert out.x == x and out.age == 0.0 and out.accel is None
    assert (ch.received, ch.lost) == (50, 0)


@pytest.mark.parametrize(("rate", "sent_at"), [(2.0, [0, 50, 100, 150]), (3.0, [0, 34, 67, 100, 134])])
def test_transmissions_on_the_sample_grid_and_latency_rounded_up(rate: float, sent_at: list[int]) -> None:
    # 0.015 s of latency is 2 samples: a packet never arrives before its latency has passed.
    ch = _channel(rate=rate, latency=0.015, between="hold")
    fresh = [k for k in range(sent_at[-1] + 3) if ch.step(k, _accelerating(k)).fresh]
    assert fresh == [k + 2 for k in sent_at]


def test_hold_gives_the_last_delivered_state_and_its_age() -> None:
    ch = _channel(rate=2.0, latency=0.3, between="hold")
    outs = [ch.step(k, _accelerating(k)) for k in range(200)]
    assert outs[29].x == _accelerating(0) and math.isclose(outs[29].age, 0.29)
    assert outs[80].x == _accelerating(50) and math.isclose(outs[80].age, 0.3)
    assert outs[129].x == _accelerating(50) and math.isclose(outs[129].age, 0.79)


def test_predict_extrapolates_at_constant_acceleration() -> None:
    # With the estimate exact (tau = 0, the motion at constant acceleration), predict is exact too.
    ch = _channel(rate=2.0, latency=0.3, between="predict")
    for k in range(400):
        out = ch.step(k, _accelerating(k))
        if k >= 130:  # two deliveries in: the finite difference has the acceleration
            assert np.allclose(out.x, _accelerating(k), atol=1e-12), k
            assert np.allclose(out.accel, (0.2, 0, 0, 0, 0), atol=1e-12)


def test_losses_are_seeded_and_drawn_in_transmission_order() -> None:
    def pattern(seed: int, stream: int) -> list[int]:
        ch = _channel(rate=10.0, latency=0.0, loss=0.3, seed=seed, stream=stream)
        lost = []
        for k in range(10_000):
            before = ch.lost
            ch.step(k, _accelerating(k % 7))
            if ch.lost > before:
                lost.append(k // 10)
        return lost

    a = pattern(3, 0)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([3, 0])))
    assert a == [j for j, u in enumerate(rng.random(1000)) if u < 0.3]
    assert abs(len(a) / 1000 - 0.3) < 0.05
    assert pattern(3, 0) == a and pattern(3, 1) != a and pattern(4, 0) != a
    # The same in another process (no hash seeding, no global RNG state).
    code = ("from test.test_link_core import _channel, _accelerating\n"
            "ch = _channel(rate=10.0, latency=0.0, loss=0.3, seed=3, stream=0)\n"
            "for k in range(10000):\n    ch.step(k, _accelerating(k % 7))\n"
            "print(ch.lost)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert int(out.stdout) == len(a)


def test_reset_starts_the_mission_again() -> None:
    ch = _channel(rate=5.0, latency=0.1, loss=0.5, seed=1)
    first = [ch.step(k, _accelerating(k)) for k in range(300)]
    ch.reset()
    assert [ch.step(k, _accelerating(k)) for k in range(300)] == first


def test_estimate_of_the_master_acceleration_from_its_states_only() -> None:
    """On the paper's master trajectory: the estimate follows eta_ddot_M (computed from the model
    only to check it), the lag of the low-pass shows, and no estimate is made under ``model``."""
    sc = Scenario(duration=60.0)
    traj = simulate(sc)
    xm = np.hstack([traj.eta_m, traj.nu_m])
    true = np.array([np.add(*[earth_terms(x, sc.master)[1], input_gain(x, sc.master, sc.master_input)])
                     for x in xm])  # fmt: skip
    late = traj.t >= 10.0

    def rms_error(tau: float, **link: object) -> float:
        ch = _channel(tau=tau, **link)
        est = np.array([ch.step(k, tuple(x)).accel for k, x in enumerate(xm)])
        return float(np.sqrt(np.mean((est[late] - true[late]) ** 2)))

    scale = float(np.sqrt(np.mean(true[late] ** 2)))
    every = {"rate": 100.0, "latency": 0.0}
    assert rms_error(0.0, **every) < 1e-3 * scale  # differences at 100 Hz: near exact without noise
    assert rms_error(0.0, **every) < rms_error(1.0, **every) < 0.5 * scale  # the low-pass lags
    assert rms_error(0.5, rate=2.0, latency=0.3, loss=0.1) < 0.5 * scale
    assert _channel(measured=False).step(0, tuple(xm[0])).accel is None


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("link.loss=1.5", "link.loss: must be in [0, 1), got 1.5"),
        ("link.loss=1.0", "link.loss: must be in [0, 1), got 1.0"),
        ("link.loss=-0.1", "link.loss: must be in [0, 1), got -0.1"),
        ("link.rate=200", "link.rate: must be <= the controller rate 1/dt = 100 Hz, got 200"),
        ("link.rate=0", "link.rate: must be in (0, 1000], got 0.0"),
        ("link.latency=-0.3", "link.latency: must be in [0, 60], got -0.3"),
        ("link.between=guess", "link.between: must be one of hold, predict"),
        ("master_knowledge=psychic", "master_knowledge: must be one of model, measured"),
        ("master_estimator.tau=-1", "master_estimator.tau: must be in [0, 100], got -1.0"),
    ],
)
def test_bad_link_input_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           setting: str, message: str) -> None:  # fmt: skip
    out = tmp_path / "out"
    rc = main(["simulate", "--set", "link.enabled=true", "--set", setting, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_slower_controller_lowers_the_rate_limit() -> None:
    with pytest.raises(ConfigError, match=r"^link.rate: must be <= the controller rate 1/dt = 20 Hz"):
        load_scenario(None, ["dt=0.05", "duration=10.0", "link.rate=25"])
    assert load_scenario(None, ["dt=0.05", "duration=10.0", "link.rate=20"]).link.rate == 20.0


def test_the_acoustic_scenario_file_loads_and_keeps_the_rest_of_the_paper() -> None:
    sc = load_scenario(ROOT / "config" / "scenarios" / "acoustic.yaml")
    assert sc.link.enabled and sc.master_knowledge == "measured"
    assert (sc.link.rate, sc.link.latency, sc.link.loss) == (2.0, 0.3, 0.1)
    assert sc.osm_adp == Scenario().osm_adp and sc.master == Scenario().master


def test_what_the_controller_saw_is_saved_with_the_trajectory(tmp_path: Path) -> None:
    from auv_sync_ros.core import Trajectory

    sc = load_scenario(ROOT / "config" / "scenarios" / "acoustic.yaml", ["duration=3.0"])
    traj = simulate(sc, "adp")
    assert traj.eta_m_seen is not None and traj.master_age is not None and traj.master_accel_est is not None
    assert traj.eta_m_seen.shape == traj.eta_m.shape and traj.master_age.shape == traj.t.shape
    # The controller saw AUV-M late (aged up to the latency and more) and not at its true pose.
    assert traj.master_age.max() >= 0.3 and not np.allclose(traj.eta_m_seen, traj.eta_m)
    traj.save_npz(tmp_path / "t.npz")
    back = Trajectory.load_npz(tmp_path / "t.npz")
    assert back.master_age is not None and np.array_equal(back.master_age, traj.master_age)
    simulate(Scenario(duration=1.0)).save_npz(tmp_path / "p.npz")  # the paper's: no such fields
    assert Trajectory.load_npz(tmp_path / "p.npz").eta_m_seen is None


@pytest.mark.parametrize("knowledge", ["measured", "model"])
def test_under_the_link_e1_and_e2_are_against_the_true_master(knowledge: str) -> None:
    """The controller's E1 is against the pose it was given (``eta_m_seen``); the Trajectory's, which
    every metric reads, must be against AUV-M's true pose, as the bag's analysis computes it."""
    from auv_sync_ros.core.sim import earth_rates

    sc = load_scenario(ROOT / "config" / "scenarios" / "acoustic.yaml",
                       ["duration=3.0", f"master_knowledge={knowledge}"])  # fmt: skip
    traj = simulate(sc, "osm_adp")
    assert traj.eta_m_seen is not None and not np.allclose(traj.eta_m_seen, traj.eta_m)
    assert np.array_equal(traj.e1, traj.eta_s - traj.eta_m)
    xm, xs = np.hstack([traj.eta_m, traj.nu_m]), np.hstack([traj.eta_s, traj.nu_s])
    assert np.array_equal(traj.e2, earth_rates(xs) - earth_rates(xm))
