"""Every controller added in issue 13 runs in the ROS graph exactly as offline: lockstep == simulate().

One short lockstep mission per controller (no recorder), its states and commands captured by the
test tap and compared with :func:`auv_sync_ros.core.simulate` of the same scenario. The PID's
integral (``ControllerState.memory``) goes through the node as the weights do, so the PID run also
checks that the node passes the whole state on.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.errors import GraphError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import YawUnwrapper, force_torque_to_wrench, pose_twist_to_state
from test.conftest import lease_test_domain
from test.faults.graphs import assert_clean_exit

pytestmark = [pytest.mark.graph, pytest.mark.slow]

NEW = ("osm_adp_sampled", "osm_adp_fixed", "osm_adp_noppc", "pid", "smc", "osm_adp_robust")
DURATION = 3.0


def _states(captured, topic: str) -> np.ndarray:
    unwrap = YawUnwrapper()
    rows = []
    for _, data in captured[topic]:
        _, pose, twist = cdr.decode_odometry(data)
        rows.append(pose_twist_to_state(pose, twist, unwrap))
    return np.array(rows)


@pytest.mark.parametrize("name", NEW)
def test_lockstep_graph_equals_offline(name: str) -> None:
    from auv_sync_ros.launch import Graph
    from test.faults.tap import Tap

    sc = replace(Scenario(), duration=DURATION)
    lease = lease_test_domain()
    graph = Graph(sc, controller=name, mode="lockstep", domain_id=lease.domain_id)
    tap = Tap(lease.domain_id, capture=(T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD))
    try:
        graph.start()
        graph.wait_ready(90.0)
        graph.wait(120.0)
    except GraphError as exc:
        pytest.fail(f"{name}: {exc}")
    finally:
        graph.stop()
        tap.close()
        lease.release()
    assert_clean_exit(graph)
    traj = simulate(sc, name)
    for topic, eta, nu in ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s)):
        x = _states(tap.captured, topic)
        ref = np.hstack([eta, nu])
        assert x.shape == ref.shape, (topic, x.shape, ref.shape)
        diff = float(np.abs(x - ref).max())
        assert diff <= 1e-9, f"{name} {topic}: graph differs from simulate() by {diff:.3g}"
    w = np.array([force_torque_to_wrench(cdr.decode_wrench(d)[1]) for _, d in tap.captured[T.WRENCH_CMD]])
    scale = max(1.0, float(np.abs(traj.wrench_s).max()))
    assert w.shape == traj.wrench_s.shape
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * scale
