"""The graph in lockstep, launch-testing style: readiness, active checks, post-shutdown, offline equality.

One run of the launcher (``lockstep_run`` in conftest: the paper's scenario for 20 s, recorded) is
shared by every test here; what a test tap captured is compared with the offline
``simulate()`` of the same scenario.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_sync_ros.core import simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros.conversions import YawUnwrapper, force_torque_to_wrench, pose_twist_to_state
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph

DT_NS = 10_000_000


def _states(run, topic: str) -> tuple[np.ndarray, np.ndarray]:
    unwrap = YawUnwrapper()
    stamps, rows = [], []
    for _, data in run.captured[topic]:
        ns, pose, twist = cdr.decode_odometry(data)
        stamps.append(ns)
        rows.append(pose_twist_to_state(pose, twist, unwrap))
    return np.array(stamps), np.array(rows)


def _wrenches(run) -> tuple[np.ndarray, np.ndarray]:
    stamps, rows = [], []
    for _, data in run.captured[T.WRENCH_CMD]:
        ns, ft = cdr.decode_wrench(data)
        stamps.append(ns)
        rows.append(force_torque_to_wrench(ft))
    return np.array(stamps), np.array(rows)


def test_graph_ran(lockstep_run) -> None:
    assert lockstep_run.error is None, lockstep_run.error
    assert lockstep_run.wall > 0


def test_ready_every_topic_with_its_type(lockstep_run) -> None:
    from auv_sync_ros.launch.graph import graph_topics

    seen = lockstep_run.graph.topic_types
    for topic in graph_topics(lockstep_run.scenario):
        type_name = T.TOPIC_TYPES[topic]
        assert type_name in seen.get(topic, []), f"{topic}: expected {type_name}, saw {seen.get(topic)}"


def test_bag_holds_every_message_from_t0(lockstep_run) -> None:
    """The clock starts only once every node has matched its peers, the recorder included: the bag
    holds the first sample of every topic and every one after it (read with rosbags and mcap)."""
    from test.faults.bags import check_bag

    chk = check_bag(lockstep_run.bag)
    assert chk.counts_rosbags == chk.counts_mcap
    n = lockstep_run.scenario.steps + 1
    assert chk.wrench_stamps_ns == [k * DT_NS for k in range(n)]
    for topic in (T.ODOM_MASTER, T.ODOM_SLAVE, T.CONTROLLER_STATUS,
                  T.SYNC_E1, T.SYNC_E2, T.SYNC_S, T.SYNC_RHO):  # fmt: skip
        assert chk.counts_rosbags.get(topic) == n, (topic, chk.counts_rosbags.get(topic), n)
    # Every node said it was ready before the clock was unpaused, the recorder first among equals.
    nodes = lockstep_run.graph.nodes.values()
    assert all(p.ready_at is not None for p in nodes)
    assert max(p.ready_at for p in nodes) <= lockstep_run.graph.unpaused_at


def test_every_wrench_finite_and_within_bounds(lockstep_run) -> None:
    _, w = _wrenches(lockstep_run)
    assert w.shape[0] > 0
    assert np.isfinite(w).all()
    limit = np.array(lockstep_run.scenario.wrench_limit)
    assert (np.abs(w) <= limit * (1 + 1e-12)).all()


def test_controller_at_100hz_of_ros_time(lockstep_run) -> None:
    stamps, _ = _wrenches(lockstep_run)
    n = lockstep_run.scenario.steps
    # One command per sample, stamped k * 10 ms, none missing, none repeated, in order.
    assert stamps.tolist() == [k * DT_NS for k in range(n + 1)]


def test_sync_errors_below_005_after_15s(lockstep_run) -> None:
    tm, xm = _states(lockstep_run, T.ODOM_MASTER)
    ts, xs = _states(lockstep_run, T.ODOM_SLAVE)
    assert tm.tolist() == ts.tolist()
    late = tm >= 15 * 1_000_000_000
    assert late.any()
    e1 = xs[late, :5] - xm[late, :5]
    assert np.abs(e1).max() < 0.05, f"max |E1| after 15 s = {np.abs(e1).max():.4f}"
    # And the errors did start large (the test would pass trivially otherwise).
    assert np.abs(xs[0, :5] - xm[0, :5]).max() > 1.0


def test_lockstep_equals_offline(lockstep_run) -> None:
    traj = simulate(lockstep_run.scenario, "osm_adp")
    for topic, eta, nu in ((T.ODOM_MASTER, traj.eta_m, traj.nu_m), (T.ODOM_SLAVE, traj.eta_s, traj.nu_s)):
        _, x = _states(lockstep_run, topic)
        ref = np.hstack([eta, nu])
        assert x.shape == ref.shape
        diff = float(np.abs(x - ref).max())
        assert diff <= 1e-9, f"{topic}: graph differs from simulate() by {diff:.3g}"
    _, w = _wrenches(lockstep_run)
    scale = max(1.0, float(np.abs(traj.wrench_s).max()))
    assert float(np.abs(w - traj.wrench_s).max()) <= 1e-9 * scale


def test_status_matches_offline_weights(lockstep_run) -> None:
    traj = simulate(lockstep_run.scenario, "osm_adp")
    dims = None
    rows = []
    for _, data in lockstep_run.captured[T.CONTROLLER_STATUS]:
        dims, values = cdr.decode_float64_array(data)
        rows.append(values)
    assert dims is not None
    index = {label: (off, size) for label, size, off in dims}
    off, size = index["s"]
    s = np.array([r[off : off + size] for r in rows])
    assert np.abs(s - traj.s).max() <= 1e-9
    # The status carries the weights each sample used, as Trajectory.weights[k].
    off, size = index["weights"]
    w = np.array([r[off : off + size] for r in rows])
    assert np.abs(w - traj.weights).max() <= 1e-9


def test_post_shutdown_exit_codes_zero(lockstep_run) -> None:
    codes = lockstep_run.graph.exit_codes
    assert set(codes) == {"recorder", "clock", "auv_m_plant", "auv_s_plant", "controller", "monitor",
                          "markers"}
    assert_clean_exit(lockstep_run.graph)


def test_post_shutdown_no_traceback(lockstep_run) -> None:
    for name, text in lockstep_run.graph.outputs().items():
        assert "Traceback" not in text, f"{name}:\n{text[-3000:]}"
        assert "[FATAL]" not in text, f"{name}:\n{text[-3000:]}"


def test_every_qos_override_the_launcher_writes_is_applied(lockstep_run) -> None:
    # An override for an endpoint a node does not have (rclpy's /clock time source, the plant's
    # thrust reader without a layout) is ignored with a WARN: the launcher must write none.
    for name, text in lockstep_run.graph.outputs().items():
        assert "no such overridable endpoint" not in text, f"{name}:\n{text[-3000:]}"


def test_stats_zero_loss(lockstep_run) -> None:
    stats = lockstep_run.graph.stats
    assert all(s is not None for s in stats.values()), stats
    n = lockstep_run.scenario.steps + 1
    published: dict[str, int] = {}
    for s in stats.values():
        for topic, count in s["published"].items():
            published[topic] = published.get(topic, 0) + count
    # The lockstep clock publishes every lockstep_publish_every-th sample and the last.
    every = P.LOCKSTEP_PUBLISH_EVERY
    n_clock = len([k for k in range(n) if k % every == 0 or k == n - 1])
    # ... and t_0 again while nothing answers it (nodes/clock.py, RESEND_T0_S; 0 on an idle machine).
    resent = stats["clock"].get("t0_resent", 0)
    assert published[T.CLOCK] == n_clock + resent, (published[T.CLOCK], n_clock, resent)
    for topic in (
        T.ODOM_MASTER,
        T.ODOM_SLAVE,
        T.WRENCH_CMD,
        T.CONTROLLER_STATUS,
        T.SYNC_E1,
        T.SYNC_E2,
        T.SYNC_S,
        T.SYNC_RHO,
    ):
        assert published[topic] == n, (topic, published[topic])
    # Every reader of the loop received everything its publishers sent.
    assert stats["controller"]["received"] == {T.ODOM_MASTER: n, T.ODOM_SLAVE: n}
    assert "paced" not in stats["controller"], "lockstep publishes each command as soon as it is computed"
    assert stats["monitor"]["received"][T.CONTROLLER_STATUS] == n
    # The clock follows the monitor's progress (a message every few ms, not every sample).
    assert stats["clock"]["received"] == {T.SYNC_PROGRESS: published[T.SYNC_PROGRESS]}
    assert 0 < published[T.SYNC_PROGRESS] < n
    # The slave steps on the command; the master (fixed input) only on the clock's window.
    for plant in ("auv_s_plant", "auv_m_plant"):
        got = dict(stats[plant]["received"])
        assert n_clock <= got.pop(T.CLOCK) <= n_clock + resent
        assert got == ({T.WRENCH_CMD: n} if plant == "auv_s_plant" else {})
    recorded = stats["recorder"]["received"]
    for topic, count in published.items():
        if topic in T.TOPIC_TYPES:
            assert recorded.get(topic) == count, (topic, recorded.get(topic), count)


def test_monitor_agrees_with_controller(lockstep_run) -> None:
    mon = lockstep_run.graph.stats["monitor"]
    assert mon["s_disagreement"] < 1e-9
    assert not math.isnan(mon["s_disagreement"])
