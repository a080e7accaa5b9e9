"""Sensors and estimators in the lockstep graph: graph == offline to 1e-9 (issue 20).

Two launcher runs, each against ``simulate()`` of the same scenario: both plants' true states,
every wrench, both estimators' odometry (state and covariance), sample by sample; the sensor
messages counted end to end.

* ``nav_run``: 5 s of ``navigation`` (every sensor on both vehicles, AUV-M's USBL fixes 0.5 s late,
  AUV-S's relative fix) with AUV-M over the acoustic link, which carries its estimate: what the
  link gave the controller, AUV-S's estimator took as its frame.
* ``rel_run``: 3 s of ``navigation`` as it is: AUV-S's relative fix (its plant reading AUV-M's
  ground truth, its estimator AUV-M's estimate, the fix 0.1 s late).
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import force_torque_to_wrench
from test.conftest import GraphRun, run_lockstep, tapped_states
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph


@pytest.fixture(scope="module")
def nav_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    link = ["link.enabled=true", "link.rate=2.0", "link.latency=0.3", "link.loss=0.2",
            "master_knowledge=measured"]
    sc = load_scenario(scenario="navigation", overrides=["duration=5.0", *link])
    capture = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.FILTERED["master"], T.FILTERED["slave"],
               T.MASTER_LINK)  # fmt: skip
    return run_lockstep(sc, capture, tmp_path_factory.mktemp("nav") / "bag")


def test_the_estimator_graph_ran_with_zero_loss(nav_run: GraphRun) -> None:
    assert nav_run.error is None, nav_run.error
    assert set(T.ESTIMATORS.values()) <= set(nav_run.graph.nodes)
    assert_clean_exit(nav_run.graph)
    n = nav_run.scenario.steps + 1
    st = nav_run.graph.stats
    for role, plant in (("master", "auv_m_plant"), ("slave", "auv_s_plant")):
        est = st[T.ESTIMATORS[role]]
        assert est["published"][T.FILTERED[role]] == n
        fix = T.USBL[role] if role == "master" else T.USBL_RELATIVE
        for topic in (T.IMU[role], T.DVL[role], T.DEPTH[role], fix, T.SENSOR_SAMPLE[role]):
            assert st[plant]["published"][topic] == est["received"][topic] > 0, topic
        assert st[plant]["published"][T.SENSOR_SAMPLE[role]] == n
        # Fixes of 0..4 s, delivered at 0.5..4.5 s (AUV-M's USBL) and 0.1..4.1 s (AUV-S's relative fix).
        assert st[plant]["published"][fix] == 5
    # The controller reads AUV-S's estimate (counted under its input's name, remapped) and AUV-M
    # over the link, whose input is AUV-M's estimate.
    assert st["controller"]["received"][T.ODOM_SLAVE] == st["controller"]["received"][T.MASTER_LINK] == n
    assert st["link"]["received"][T.ODOM_MASTER] == n
    assert st["auv_s_estimator"]["received"][T.WRENCH_CMD] == n
    # AUV-S's frame: the link's AUV-M of every sample, with AUV-M's estimate's covariance.
    s = st["auv_s_estimator"]["received"]
    assert s[T.MASTER_LINK] == s[T.FILTERED["master"]] == n
    assert nav_run.graph.stats["link"]["link_lost"] > 0  # the frame was made up across a lost packet too


def test_estimator_graph_equals_offline(nav_run: GraphRun) -> None:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    traj = simulate(nav_run.scenario, "osm_adp")
    checks = ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s),
              (T.FILTERED["master"], traj.eta_m_meas, traj.nu_m_meas),
              (T.FILTERED["slave"], traj.eta_s_meas, traj.nu_s_meas))  # fmt: skip
    for topic, eta, nu in checks:
        assert eta is not None and nu is not None
        x = tapped_states(nav_run, topic)
        ref = np.hstack([eta, nu])
        assert x.shape == ref.shape
        diff = float(np.abs(x - ref).max())
        print(f"{topic}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9, f"{topic}: graph differs from simulate() by {diff:.3g}"
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in nav_run.captured[T.WRENCH_CMD]])

    scale = max(1.0, float(np.abs(traj.wrench_s).max()))
    diff = float(np.abs(w - traj.wrench_s).max())
    print(f"wrench: max |graph - offline| = {diff:.3g} N")
    assert diff <= 1e-9 * scale
    # The link carried AUV-M's estimate: what the controller was given of AUV-M is offline's.
    from auv_sync_ros.interface.link import LinkDecoder

    dec = LinkDecoder()
    seen = np.array([dec.decode(d).x[:5] for _, d in nav_run.captured[T.MASTER_LINK]])
    assert traj.eta_m_seen is not None
    diff = float(np.abs(seen - traj.eta_m_seen).max())
    print(f"master over the link: max |graph - offline| = {diff:.3g}")
    assert diff <= 1e-9
    # The covariance is filled and is the filter's: x variance = the offline std squared.
    for role, std in (("master", traj.nav_std_m), ("slave", traj.nav_std_s)):
        assert std is not None
        msgs = [deserialize_message(d, Odometry) for _, d in nav_run.captured[T.FILTERED[role]]]
        var_x = np.array([m.pose.covariance[0] for m in msgs])
        assert np.all(var_x > 0) and float(np.abs(var_x - std[:, 0] ** 2).max()) <= 1e-12


@pytest.fixture(scope="module")
def rel_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    sc = load_scenario(scenario="navigation", overrides=["duration=3.0"])
    capture = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.FILTERED["master"], T.FILTERED["slave"])
    return run_lockstep(sc, capture, tmp_path_factory.mktemp("rel") / "bag")


def test_the_relative_fix_graph_equals_offline(rel_run: GraphRun) -> None:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    assert rel_run.error is None, rel_run.error
    assert_clean_exit(rel_run.graph)
    st, n = rel_run.graph.stats, rel_run.scenario.steps + 1
    # Fixes of 0, 1, 2 s, delivered 0.1 s later; AUV-S's plant read AUV-M's truth of every sample,
    # its estimator AUV-M's estimate of every sample (it keeps its position in AUV-M's frame).
    fixes = st["auv_s_plant"]["published"][T.USBL_RELATIVE]
    assert fixes == st["auv_s_estimator"]["received"][T.USBL_RELATIVE] == 3
    assert st["auv_s_plant"]["received"][T.ODOM_MASTER_TRUTH] == n
    assert st["auv_s_estimator"]["received"][T.FILTERED["master"]] == n
    assert T.USBL["slave"] not in st["auv_s_plant"]["published"]
    traj = simulate(rel_run.scenario, "osm_adp")
    for topic, eta, nu in ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s),
                           (T.FILTERED["master"], traj.eta_m_meas, traj.nu_m_meas),
                           (T.FILTERED["slave"], traj.eta_s_meas, traj.nu_s_meas)):  # fmt: skip
        assert eta is not None and nu is not None
        diff = float(np.abs(tapped_states(rel_run, topic) - np.hstack([eta, nu])).max())
        print(f"{topic}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9, f"{topic}: graph differs from simulate() by {diff:.3g}"
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in rel_run.captured[T.WRENCH_CMD]])
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * max(1.0, float(np.abs(traj.wrench_s).max()))
    # AUV-S's covariance carries AUV-M's frame once the first fix is in (x: the offline std squared,
    # above the filter's own after 0.1 s).
    assert traj.nav_std_s is not None
    msgs = [deserialize_message(d, Odometry) for _, d in rel_run.captured[T.FILTERED["slave"]]]
    var_x = np.array([m.pose.covariance[0] for m in msgs])
    assert float(np.abs(var_x - traj.nav_std_s[:, 0] ** 2).max()) <= 1e-12
