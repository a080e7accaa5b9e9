"""The lockstep graph under sea conditions equals ``simulate()`` of the same seed (<= 1e-9).

One graph run (10 s of sim time, recorded) with a current (constant + Gauss-Markov), waves on
both vehicles (periodic + random), odometry noise and bias on both, the slave's thruster lag and
a model mismatch: the plants' ground-truth topics equal the offline true states, their odometry
the offline measured states, the commands the offline wrenches; the bag reads back to the true
states (analysis uses the ground truth).
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.core import Scenario, Trajectory, simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import force_torque_to_wrench
from test.conftest import GraphRun, run_lockstep, tapped_states

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SEA = [
    "duration=10.0", "seed=7",
    "current.speed=0.4", "current.direction=0.6", "current.vertical=0.02", "current.variation=0.1",
    "current.time_constant=20.0",
    "waves.slave.amplitude=[60, 40, 40, 5, 5]", "waves.slave.random_std=[30, 30, 30, 3, 3]",
    "waves.master.amplitude=[5, 5, 5, 0.5, 0.5]", "waves.master.random_std=[3, 3, 3, 0.3, 0.3]",
    "noise.master.pose_std=[0.05, 0.05, 0.02, 0.005, 0.005]", "noise.master.twist_std=0.01",
    "noise.slave.pose_std=[0.05, 0.05, 0.02, 0.005, 0.005]", "noise.slave.twist_std=0.01",
    "noise.slave.pose_bias=[0.02, 0, 0, 0, 0]",
    "thruster_lag.time_constant=[0.2, 0.2, 0.2, 0.1, 0.1]",
    "mismatch.slave.inertia=1.2", "mismatch.slave.damping=0.8",
]  # fmt: skip


@pytest.fixture(scope="module")
def sea_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    topics = (T.ODOM_MASTER, T.ODOM_SLAVE, T.ODOM_MASTER_TRUTH, T.ODOM_SLAVE_TRUTH, T.WRENCH_CMD)
    return run_lockstep(load_scenario(None, SEA), topics, tmp_path_factory.mktemp("sea") / "bag")


def test_sea_lockstep_equals_offline(sea_run: GraphRun) -> None:
    assert sea_run.error is None, sea_run.error
    traj = simulate(sea_run.scenario, "osm_adp")
    assert traj.eta_m_meas is not None and traj.eta_s_meas is not None
    assert traj.nu_m_meas is not None and traj.nu_s_meas is not None
    for topic, ref in (
        (T.ODOM_MASTER_TRUTH, np.hstack([traj.eta_m, traj.nu_m])),
        (T.ODOM_SLAVE_TRUTH, np.hstack([traj.eta_s, traj.nu_s])),
        (T.ODOM_MASTER, np.hstack([traj.eta_m_meas, traj.nu_m_meas])),
        (T.ODOM_SLAVE, np.hstack([traj.eta_s_meas, traj.nu_s_meas])),
    ):
        x = tapped_states(sea_run, topic)
        assert x.shape == ref.shape, topic
        diff = float(np.abs(x - ref).max())
        print(f"{topic}: max |graph - offline| = {diff:.3g}")
        assert diff <= 1e-9, f"{topic}: graph differs from simulate() by {diff:.3g}"
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in sea_run.captured[T.WRENCH_CMD]])
    scale = max(1.0, float(np.abs(traj.wrench_s).max()))
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * scale
    # The conditions did act: noisy odometry differs from the truth, and the current moved AUV-M.
    assert np.abs(traj.eta_s_meas - traj.eta_s).max() > 0.05
    calm = simulate(Scenario(duration=10.0), "osm_adp")
    assert np.abs(traj.eta_m - calm.eta_m).max() > 1.0


def test_sea_noisy_odometry_carries_covariance(sea_run: GraphRun) -> None:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(sea_run.captured[T.ODOM_SLAVE][0][1], Odometry)
    pose = np.array(msg.pose.covariance).reshape(6, 6)
    twist = np.array(msg.twist.covariance).reshape(6, 6)
    np.testing.assert_allclose(np.diag(pose), [0.05**2, 0.05**2, 0.02**2, 0.0, 0.005**2, 0.005**2])
    np.testing.assert_allclose(np.diag(twist), [0.01**2, 0.01**2, 0.01**2, 0.0, 0.01**2, 0.01**2])
    assert np.count_nonzero(pose - np.diag(np.diag(pose))) == 0


def test_sea_bag_reads_the_ground_truth(sea_run: GraphRun) -> None:
    from auv_sync_ros.analysis.read import read_trajectory

    assert sea_run.error is None, sea_run.error
    traj: Trajectory = simulate(sea_run.scenario, "osm_adp")
    got, _ = read_trajectory(sea_run.bag)
    assert got.eta_s_meas is not None
    assert np.abs(got.eta_s - traj.eta_s).max() <= 1e-9
    assert np.abs(got.e1 - traj.e1).max() <= 1e-9
    assert np.abs(got.eta_s_meas - traj.eta_s_meas).max() <= 1e-9
