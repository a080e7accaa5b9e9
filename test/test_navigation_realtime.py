"""Sensors and estimators in the realtime graph (issue 20): each vehicle's EKF publishes one estimate
per controller sample, keeping pace with its plant on the wall clock (each within a few ms of its
truth), tracks its vehicle's ground truth, AUV-S fuses its relative fixes, and every node exits 0.
Wall-time bound: in ``conftest.SERIAL``."""

from __future__ import annotations

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.launch import Graph
from auv_sync_ros.ros.conversions import YawUnwrapper, pose_twist_to_state
from test.faults.graphs import assert_clean_exit
from test.faults.tap import Tap

pytestmark = pytest.mark.graph

TRUTH = {"master": T.ODOM_MASTER_TRUTH, "slave": T.ODOM_SLAVE_TRUTH}


def _by_stamp(rows: list[tuple[int, bytes]]) -> dict[int, tuple[float, np.ndarray]]:
    """``{stamp ns: (arrival s, state)}`` of captured Odometry messages."""
    unwrap = YawUnwrapper()
    out = {}
    for t, d in rows:
        out[cdr.stamp_ns(d)] = (t * 1e-9, np.array(pose_twist_to_state(*cdr.decode_odometry(d)[1:], unwrap)))
    return out


def test_the_estimator_graph_runs_in_realtime(domain: int, tmp_path) -> None:
    sc = load_scenario(scenario="navigation", overrides=["duration=4.0"])
    capture = (*T.FILTERED.values(), *TRUTH.values(), T.WRENCH_CMD)
    with Tap(domain, capture=capture) as tap:
        g = Graph(sc, mode="realtime", domain_id=domain, work_dir=tmp_path, observers=tap.observers)
        wall = g.run(ready_timeout=120.0)
    assert_clean_exit(g)
    assert sc.duration * 0.95 <= wall <= sc.duration + 6.0
    n = sc.steps + 1
    grid = [k * 10_000_000 for k in range(n)]
    for role in ("master", "slave"):
        est, truth = _by_stamp(tap.captured[T.FILTERED[role]]), _by_stamp(tap.captured[TRUTH[role]])
        assert sorted(est) == grid, f"{role}: one estimate per 10 ms of ROS time"
        both = [s for s in grid if s in truth]
        assert len(both) >= n - 2
        # The filter keeps pace with its plant on the wall clock (the graph's own pace against the
        # wall is test_graph_realtime's): each estimate soon after its truth.
        t, tt = np.array([est[s][0] for s in both]), np.array([truth[s][0] for s in both])
        rate = (len(t) - 1) / (t[-1] - t[0])
        # (The plant publishes the sensor readings of t_k before the ground truth of t_k, so an
        # estimate can arrive first.)
        lag = float(np.median(t - tt))
        print(f"{role}: estimates at {rate:.1f} Hz, median arrival after the truth {lag * 1e3:.2f} ms")
        # ~0.1 ms here; 10 samples is the bound (a CPU-starved estimator node, load average 14 on 2
        # cores, once ran 32 samples behind: docs/navigation.md)
        assert abs(lag) < 0.1, f"{role}: estimate of t_k arrives {lag * 1e3:.1f} ms after the truth of t_k"
        err = np.array([est[s][1][:3] - truth[s][1][:3] for s in both])
        rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
        assert 1e-4 < rms < 0.3, f"{role}: RMS position error {rms:.3g} m"  # P0: 0.1 m per axis
        stats = g.stats[T.ESTIMATORS[role]]
        assert stats["published"][T.FILTERED[role]] == n
    # AUV-S's relative fixes (of 0, 1, 2, 3 s) reach its filter on the wall clock too: a fix whose
    # AUV-M truth is late would not be delivered (the plant's relative_missed), here none is.
    rel = g.stats["auv_s_plant"]["published"][T.USBL_RELATIVE]
    assert rel == g.stats["auv_s_estimator"]["received"][T.USBL_RELATIVE] == 4, rel
    assert g.stats["auv_s_estimator"]["received"][T.FILTERED["master"]] >= n - 2
    # One command per 10 ms of ROS time (as test_graph_realtime counts them: the stamps on the grid).
    cmd = sorted(
        {ns for ns in (cdr.stamp_ns(d) for _, d in tap.captured[T.WRENCH_CMD]) if ns % 10_000_000 == 0}
    )
    assert cmd == grid
