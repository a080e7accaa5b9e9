"""The link node in the lockstep graph: one master state per sample, graph == offline to 1e-9.

One launcher run (10 s of the paper's scenario with the acoustic link on: 2 Hz, 0.3 s latency,
20 % loss, predict between updates, ``master_knowledge: measured``) is compared with the offline
``simulate()`` of the same scenario: both plants' states, every wrench, and what the link gave
the controller (pose, age, packet counts) sample by sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.interface.link import LinkDecoder
from auv_sync_ros.ros.conversions import force_torque_to_wrench
from test.conftest import GraphRun, run_lockstep, tapped_states
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph

LINK_ON = ["duration=10.0", "link.enabled=true", "link.rate=2.0", "link.latency=0.3", "link.loss=0.2",
           "link.seed=7", "link.between=predict", "master_knowledge=measured"]  # fmt: skip


@pytest.fixture(scope="module")
def link_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    capture = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.MASTER_LINK)
    return run_lockstep(load_scenario(None, LINK_ON), capture, tmp_path_factory.mktemp("link") / "bag")


def test_the_graph_has_the_link_node_and_ran(link_run: GraphRun) -> None:
    assert link_run.error is None, link_run.error
    assert "link" in link_run.graph.nodes
    assert_clean_exit(link_run.graph)


def test_one_link_message_per_sample_and_zero_loss(link_run: GraphRun) -> None:
    n = link_run.scenario.steps + 1
    dec = LinkDecoder()
    stamps = [dec.decode(d).ns for _, d in link_run.captured[T.MASTER_LINK]]
    assert stamps == [k * 10_000_000 for k in range(n)]
    stats = link_run.graph.stats
    assert stats["link"]["published"][T.MASTER_LINK] == n
    assert stats["controller"]["received"][T.MASTER_LINK] == n
    assert T.ODOM_MASTER not in stats["controller"]["received"]  # the link stands in between
    assert stats["controller"]["published"][T.WRENCH_CMD] == n


def test_link_graph_equals_offline(link_run: GraphRun) -> None:
    traj = simulate(link_run.scenario, "osm_adp")
    for topic, eta, nu in ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s)):
        x = tapped_states(link_run, topic)
        ref = np.hstack([eta, nu])
        assert x.shape == ref.shape
        diff = float(np.abs(x - ref).max())
        print(f"{topic}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9, f"{topic}: graph differs from simulate() by {diff:.3g}"
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1])
                  for _, d in link_run.captured[T.WRENCH_CMD]])  # fmt: skip
    scale = max(1.0, float(np.abs(traj.wrench_s).max()))
    print(f"wrench: max |graph - offline| = {float(np.abs(w - traj.wrench_s).max()):.3g} N")
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * scale
    # What the controller was given of AUV-M: the same pose, age and estimate as offline.
    dec = LinkDecoder()
    msgs = [dec.decode(d) for _, d in link_run.captured[T.MASTER_LINK]]
    assert traj.eta_m_seen is not None and traj.master_age is not None and traj.master_accel_est is not None
    seen = np.array([m.x[:5] for m in msgs])
    print(f"pose seen: {float(np.abs(seen - traj.eta_m_seen).max()):.3g}")
    assert float(np.abs(seen - traj.eta_m_seen).max()) <= 1e-9
    assert np.abs(np.array([m.age for m in msgs]) - traj.master_age).max() <= 1e-12
    acc = np.array([m.accel for m in msgs])
    assert float(np.abs(acc - traj.master_accel_est).max()) <= 1e-9
    # The link did its job: updates at 2 Hz, some lost, the state aged up to a period + latency.
    last = msgs[-1]
    assert last.received + last.lost == 20 and last.lost > 0  # 21 sent: the last one still in flight
    fresh_ages = [m.age for m in msgs if m.fresh and m.ns > 0]
    assert len(fresh_ages) == last.received and np.allclose(fresh_ages, 0.3, atol=1e-12)
    assert 0.5 + 0.3 < traj.master_age.max() <= 0.3 + 0.5 * (1 + last.lost) + 1e-9
    assert link_run.graph.stats["link"]["link_lost"] == last.lost


def test_the_bag_reads_back_what_the_controller_was_given(link_run: GraphRun) -> None:
    """analysis.read: a bag with ``auv_s/master_link`` gives eta_m_seen, age and estimate as offline."""
    from auv_sync_ros.analysis.read import read_trajectory

    assert link_run.error is None and link_run.bag is not None, link_run.error
    traj = simulate(link_run.scenario, "osm_adp")
    got, _ = read_trajectory(link_run.bag)
    assert got.eta_m_seen is not None and got.master_age is not None and got.master_accel_est is not None
    assert traj.eta_m_seen is not None and traj.master_age is not None and traj.master_accel_est is not None
    assert got.eta_m_seen.shape == traj.eta_m_seen.shape
    assert float(np.abs(got.eta_m_seen - traj.eta_m_seen).max()) <= 1e-9
    assert float(np.abs(got.master_age - traj.master_age).max()) <= 1e-12
    assert float(np.abs(got.master_accel_est - traj.master_accel_est).max()) <= 1e-9
    assert float(np.abs(got.master_accel_est).max()) > 0.0  # the estimate is there, not zeros


def test_offline_metrics_equal_the_bag_metrics(link_run: GraphRun) -> None:
    """Under the link both sides judge the pair by AUV-M's true pose (issue 19.1): every metric of
    ``simulate()`` is the bag's (the controller's own E1, against the pose it was given, is not)."""
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.core import compute_metrics

    assert link_run.error is None and link_run.bag is not None, link_run.error
    traj = simulate(link_run.scenario, "osm_adp")
    got, _ = read_trajectory(link_run.bag)
    assert float(np.abs(got.e1 - traj.e1).max()) <= 1e-9
    assert float(np.abs(got.e2 - traj.e2).max()) <= 1e-9
    off, bag = compute_metrics(traj), compute_metrics(got)
    for key in ("steady_state_abs_error", "settling_time_s", "settling_time_fine_s"):
        np.testing.assert_allclose(bag[key], off[key], rtol=1e-9, atol=1e-12, err_msg=key)
