"""The recovery mission in the lockstep graph: graph == offline, and the monitor's live docking report.

One launcher run of a compressed recovery (AUV-S 14 m away, standoff, closing at 15 s, docked
within a 2-s dwell) against ``simulate()`` of the same scenario: both plants' states and every
wrench to 1e-9, the monitor's standoff-relative s agreeing with the controller's, and the monitor's
docking time (its stats line, ``/sync/docking``, ``/diagnostics``) equal to the metrics' one. The
same run is recorded: the bag's analysis (the shaped standoff the controller tracked, the docking
criterion in its custom data) gives the offline metrics, ``docked`` included.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import compute_metrics, simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import force_torque_to_wrench
from test.conftest import GraphRun, run_lockstep, tapped_states

pytestmark = pytest.mark.graph

COMPRESSED = ["duration=40", "slave.eta0=[-12, -8, 4, 0, 0]", "standoff.dock_time=15",
              "standoff.dock_max_rate=[0.4, 0.4, 0.4, 0.1]", "standoff.max_rate=[1, 1, 1, 0.1]",
              "standoff.max_accel=[0.3, 0.3, 0.3, 0.05]", "standoff.bandwidth=0.5",
              "docking.dwell=2"]  # fmt: skip


@pytest.fixture(scope="module")
def recovery_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    sc = load_scenario(scenario="recovery", overrides=COMPRESSED)
    bag = tmp_path_factory.mktemp("recovery") / "bag"
    return run_lockstep(sc, (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.SYNC_DOCKING, T.DIAGNOSTICS), bag)


def _assert_metrics_equal(got: object, want: object, key: str = "") -> None:
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), (key, got, want)
        for k in want:
            _assert_metrics_equal(got[k], want[k], f"{key}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), (key, got, want)
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _assert_metrics_equal(g, w, f"{key}[{i}]")
    elif isinstance(want, float) and not isinstance(want, bool):
        assert isinstance(got, float), (key, got, want)
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9), (key, got, want)
    else:
        assert got == want, (key, got, want)


def test_recovery_graph_equals_offline_and_docks_live(recovery_run: GraphRun) -> None:
    run = recovery_run
    assert run.error is None, run.error
    sc = run.scenario
    traj = simulate(sc, "osm_adp")
    for topic, eta, nu in ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s)):
        x = tapped_states(run, topic)
        assert x.shape == (sc.steps + 1, 10)
        diff = float(np.abs(x - np.hstack([eta, nu])).max())
        print(f"{topic}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in run.captured[T.WRENCH_CMD]])
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * max(1.0, float(np.abs(traj.wrench_s).max()))
    # AUV-S started 14 m away, on the standoff reference from its own relative pose
    assert np.linalg.norm(traj.eta_s[0, :3] - traj.eta_m[0, :3]) > 14.0
    assert np.all(traj.e1[0, [0, 1, 2, 4]] == 0.0)
    m = compute_metrics(traj, scenario=sc)
    assert m["docked"] is True and m["envelope_violations"] == 0
    mon = run.graph.stats["monitor"]
    # the monitor's s, relative to its own copy of the standoff, is the controller's
    assert mon["s_disagreement"] <= 1e-6, mon["s_disagreement"]
    assert mon["docked"] is True
    assert mon["docking_time"] == pytest.approx(m["docking_time"], abs=1e-6)
    reports = [cdr.Float64ArrayReader().read(d)[1] for _, d in run.captured[T.SYNC_DOCKING]]
    assert reports and reports[-1][0] == 1.0 and reports[-1][1] == pytest.approx(m["docking_time"], abs=1e-6)
    assert all(r[0] == 0.0 for r in reports if r[1] < 0)
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    arrays = [deserialize_message(d, DiagnosticArray) for _, d in run.captured[T.DIAGNOSTICS]]
    docking = [s.message for a in arrays for s in a.status if s.name.endswith("docking")]
    assert docking and any(msg.startswith("docked at t = ") for msg in docking), docking[-3:]


def test_the_recorded_recovery_analyses_to_the_offline_metrics(recovery_run: GraphRun,
                                                                tmp_path: Path) -> None:
    """analyze_bag of the graph's bag == compute_metrics of simulate(): E1/E2 relative to the shaped
    standoff the controller tracked (auv_s/controller/standoff), docked from the recorded criterion."""
    from auv_sync_ros.analysis.compare import analyze_bag
    from auv_sync_ros.analysis.read import read_trajectory

    run = recovery_run
    assert run.error is None and run.bag is not None, run.error
    sc = run.scenario
    traj = simulate(sc, "osm_adp")
    want = compute_metrics(traj, scenario=sc)
    rec, info = read_trajectory(run.bag)
    assert info.counts[T.STANDOFF_REF] == sc.steps + 1 and not info.warnings, info
    assert rec.standoff_ref is not None and traj.standoff_ref is not None
    for name in ("standoff_ref", "e1", "e2"):
        diff = float(np.abs(getattr(rec, name) - getattr(traj, name)).max())
        print(f"bag {name}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9, name
    got = analyze_bag(run.bag, tmp_path / "analysis", figures=False)
    assert got["metrics"]["docked"] is True
    want["wall_time_s"] = got["metrics"]["wall_time_s"]
    _assert_metrics_equal(got["metrics"], want)
