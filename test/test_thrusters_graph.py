"""The allocator in the lockstep graph: controller -> allocator -> slave plant, graph == offline.

One launcher run (8 s of the paper's scenario on the paper_six layout, thruster 4 stuck at 10 N
from t = 5 s) is compared with the offline ``simulate()`` of the same scenario: the slave's
states, every thrust command and the allocated wrench, sample by sample; plus the hop's zero
loss, the allocator's and the monitor's envelope diagnostics, and the recorded bag read back with
each thruster's command history.
"""

from __future__ import annotations

from pathlib import Path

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

LAYOUT = ["duration=8.0", "thrusters.layout=paper_six", "thrusters.failures=4@5:stuck=10"]


@pytest.fixture(scope="module")
def thr_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    capture = (T.ODOM_SLAVE, T.WRENCH_CMD, T.THRUSTERS_CMD, T.WRENCH_ALLOCATED)
    return run_lockstep(load_scenario(None, LAYOUT), capture, tmp_path_factory.mktemp("thr") / "bag")


def test_the_graph_has_the_allocator_and_ran(thr_run: GraphRun) -> None:
    assert thr_run.error is None, thr_run.error
    assert "allocator" in thr_run.graph.nodes
    assert_clean_exit(thr_run.graph)


def test_one_thrust_message_per_sample_and_zero_loss(thr_run: GraphRun) -> None:
    n = thr_run.scenario.steps + 1
    stats = thr_run.graph.stats
    assert stats["allocator"]["received"][T.WRENCH_CMD] == n
    assert stats["allocator"]["published"][T.THRUSTERS_CMD] == n
    assert stats["allocator"]["published"][T.thruster_topic("lat_stern")] == n  # the Gazebo-style topics too
    # The last command (t_N) is published but never needed: the plant integrates up to t_N.
    assert stats["auv_s_plant"]["received"][T.THRUSTERS_CMD] >= n - 1
    assert T.WRENCH_CMD not in stats["auv_s_plant"]["received"]  # the allocator stands in between
    stamps = [cdr.decode_float64_array(d)[1][0] for _, d in thr_run.captured[T.THRUSTERS_CMD]]
    np.testing.assert_allclose(stamps, np.arange(n) * 0.01, atol=1e-12)
    dims = cdr.decode_float64_array(thr_run.captured[T.THRUSTERS_CMD][0][1])[0]
    assert dims[0][0] == "t,stern_port,stern_stbd,vert_bow,vert_stern,lat_bow,lat_stern"


def test_thrusters_graph_equals_offline(thr_run: GraphRun) -> None:
    traj = simulate(thr_run.scenario, "osm_adp")
    assert traj.thrust_cmd is not None
    x = tapped_states(thr_run, T.ODOM_SLAVE)
    ref = np.hstack([traj.eta_s, traj.nu_s])
    assert x.shape == ref.shape
    d_state = float(np.abs(x - ref).max())
    f = np.array([cdr.decode_float64_array(d)[1][1:] for _, d in thr_run.captured[T.THRUSTERS_CMD]])
    d_thrust = float(np.abs(f - traj.thrust_cmd).max())
    w = np.array(
        [force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in thr_run.captured[T.WRENCH_ALLOCATED]]
    )
    layout = thr_run.scenario.thrusters.resolved()
    d_wrench = float(np.abs(w - traj.thrust_cmd @ layout.B.T).max())
    print(
        f"max |graph - offline|: state {d_state:.3g}, thrust {d_thrust:.3g}, allocated wrench {d_wrench:.3g}"
    )
    assert d_state <= 1e-9 and d_thrust <= 1e-9 and d_wrench <= 1e-9
    assert np.all(f[501:, 4] == 10.0)  # re-planned around the stuck thruster from the next sample
    assert not np.all(f[499:501, 4] == 10.0)


def test_allocator_reports_the_envelope(thr_run: GraphRun) -> None:
    diag = thr_run.graph.progress.diagnostics
    level, message = diag["allocator: allocation"]
    # The paper's wrench_limit (5000 N) is far beyond six T200-class thrusters: WARN, naming it.
    assert level == 1 and "wrench_limit exceeds what the thrusters give" in message and "failed: 4" in message


def test_the_monitor_reports_the_envelope_left(thr_run: GraphRun) -> None:
    level, message = thr_run.graph.progress.diagnostics["monitor: actuation"]
    # After the stuck thruster the default wrench_limit (5 kN, 1 kN m) exceeds every axis.
    assert level == 1, message
    assert message.startswith("wrench_limit exceeds the attainable envelope (X 5000 > "), message
    assert message.endswith("failed thrusters: lat_bow at 10 N"), message


def test_the_bag_gives_every_thrusters_command_history(thr_run: GraphRun) -> None:
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.core import compute_metrics

    assert thr_run.bag is not None
    traj, info = read_trajectory(thr_run.bag)
    assert info.counts[T.THRUSTERS_ENVELOPE] >= 2  # recorded: the start and the re-plan at least
    offline = simulate(thr_run.scenario, "osm_adp")
    assert traj.thrust_cmd is not None and offline.thrust_cmd is not None
    assert traj.thrust_cmd.shape == offline.thrust_cmd.shape == (thr_run.scenario.steps + 1, 6)
    assert float(np.abs(traj.thrust_cmd - offline.thrust_cmd).max()) <= 1e-9
    m, ref = compute_metrics(traj), compute_metrics(offline)
    used = float(np.sum(np.abs(offline.thrust_cmd[:-1])) * offline.dt)
    assert m["thrust_cmd_used_Ns"] == pytest.approx(used, rel=1e-12)
    assert m["peak_thrust_cmd_N"] <= 51.0 and "thrust_used_Ns" not in m  # the output is the plant's
    print(f"thrust used: commanded (bag) {m['thrust_cmd_used_Ns']:.2f} N s, produced (offline) "
          f"{ref['thrust_used_Ns']:.2f} N s")  # fmt: skip


def test_realtime_graph_with_the_allocator(domain: int, tmp_path: Path) -> None:
    from auv_sync_ros.launch import Graph

    sc = load_scenario(None, ["duration=3.0", "thrusters.layout=paper_six", "thrusters.allocation=pinv"])
    g = Graph(sc, mode="realtime", rtf=1.0, domain_id=domain, work_dir=tmp_path)
    g.run()
    assert_clean_exit(g)
    n = sc.steps + 1
    stats = g.stats
    assert (
        stats["allocator"]["published"][T.THRUSTERS_CMD]
        == stats["allocator"]["received"][T.WRENCH_CMD]
        >= n - 2
    )
    assert stats["auv_s_plant"]["received"][T.THRUSTERS_CMD] >= n - 2
