"""Issue 20's open defect: ``harsh_nav`` loses AUV-S (pitched to the model's 85 deg limit) at
t = 112.7 s. These tests pin its measured cause (docs/navigation.md, "Why AUV-S is lost at
t = 112.7 s"): not the estimator but the acoustic link's extrapolation of AUV-M over two lost
packets (``core/link.py``, ``between: predict``), which the exact-odometry run of the same
scenario survives by 1.5 deg.

They run ``harsh_nav`` with ``navigation.mode: odometry`` (the same sea, the same link draws and
AUV-M's same truth: AUV-M's motion does not depend on AUV-S; ~1 s per mission) instead of the
estimator mission (~30 s to the loss). When the link's predict rule is fixed,
``test_two_lost_packets_make_the_link_give_a_phantom_master_pitch`` fails by design: replace it
by the harsh_nav mission with the estimator completing (docs/navigation.md says what a fix needs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import link, simulate
from auv_sync_ros.core.sim import Trajectory

LOST = (222, 223)
"""The link's transmissions of t = 111.0 s and 111.5 s (2 Hz), both lost (draws 0.074, 0.070 < 0.1)."""
DEG = math.pi / 180.0


def _mission(monkeypatch: pytest.MonkeyPatch, deliver: tuple[int, ...] = ()) -> Trajectory:
    """``harsh_nav`` on exact odometry to t = 113 s; the transmissions ``deliver`` delivered, not lost."""
    draws = link.loss_draws

    def patched(lp: link.LinkParams, n: int) -> np.ndarray:
        u = draws(lp, n).copy()
        u[list(deliver)] = 0.999
        return u

    monkeypatch.setattr(link, "loss_draws", patched)
    sc = load_scenario(scenario="harsh_nav", overrides=["navigation.mode=odometry", "duration=113"])
    return simulate(sc, "osm_adp")


def test_two_lost_packets_make_the_link_give_a_phantom_master_pitch(monkeypatch: pytest.MonkeyPatch) -> None:
    assert all(link.loss_draws(link.LinkParams(enabled=True), 0)[j] < 0.1 for j in LOST)
    tr = _mission(monkeypatch)
    assert tr.eta_m_seen is not None and tr.master_age is not None
    k = round(112.2 / tr.dt)  # the last sample before the next delivery (t = 112.0 s's, at 112.3 s)
    assert tr.master_age[k] == pytest.approx(1.7)
    # AUV-M's pitch, truly -4.3 deg, is given as its constant-acceleration extrapolation over 1.7 s
    # (measured -59.6 deg): AUV-S follows the phantom and overshoots to 83.5 deg at t = 112.76 s.
    assert abs(tr.eta_m_seen[k, 3] - tr.eta_m[k, 3]) > 45.0 * DEG
    late = tr.t >= 112.5
    assert np.max(np.abs(tr.eta_s[late, 3])) > 80.0 * DEG


def test_with_those_packets_delivered_auv_s_stays_far_from_the_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    tr = _mission(monkeypatch, LOST)
    assert tr.eta_m_seen is not None and tr.master_age is not None
    w = tr.t >= 110.0
    assert np.max(tr.master_age[w]) < 0.8
    assert np.max(np.abs(tr.eta_m_seen[w, 3] - tr.eta_m[w, 3])) < 15.0 * DEG  # measured 8.4 deg
    assert np.max(np.abs(tr.eta_s[w, 3])) < 50.0 * DEG  # measured 36.7 deg


def test_the_consistency_bench_reports_a_lost_mission_in_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from auv_sync_ros.bench import navigation as bench
    from auv_sync_ros.errors import EXIT_USAGE, ModelError

    def lost(*_: object) -> Trajectory:  # the harsh_nav mission's end, without its 30 s
        raise ModelError("slave state at t = 112.72 s: |theta| = 85.0 deg >= 85 deg")

    monkeypatch.setattr(bench, "simulate", lost)
    assert bench.main(["--consistency", "harsh_nav"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: slave state at t = 112.72 s" in err and "Traceback" not in err
