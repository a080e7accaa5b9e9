"""Namespaces and frame conventions, live in lockstep.

* Two master-slave graphs under ``/team_a`` and ``/team_b`` in ONE domain at once, the second
  with another master input: no cross-talk. Each bag holds only its own pair's topics (and says
  which namespace), each pair's trajectory and metrics equal its own offline run.
* One graph whose plants publish ENU/FLU odometry (REP-103 frames ``odom`` and ``*/base_link``)
  and take FLU wrenches, with the controller and the monitor configured for ENU/FLU: the commands
  equal the NED run's (offline) to <= 1e-9.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.core import Scenario, compute_metrics, simulate
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import (
    FrameCheck,
    YawUnwrapper,
    force_torque_to_wrench,
    pose_twist_to_state,
    swap_force_torque,
    swap_pose_twist,
)

pytestmark = pytest.mark.graph

DURATION = 2.0


def _numbers(m: dict) -> dict[str, float]:
    return {k: float(v) for k, v in m.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def test_two_namespaced_graphs_in_one_domain(domain: int, tmp_path: Path) -> None:
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.launch import Graph
    from test.faults.bags import check_bag

    base = replace(Scenario(), duration=DURATION)
    scenarios = {"team_a": base, "team_b": replace(base, master_input=(1.5, 1.0, 0.5, 1.0, 2.0))}
    graphs = {ns: Graph(sc, mode="lockstep", record_dir=tmp_path / ns / "bag", domain_id=domain, namespace=ns)
              for ns, sc in scenarios.items()}  # fmt: skip
    try:
        for g in graphs.values():
            g.start()
        for g in graphs.values():
            g.wait_ready(120.0)
        for g in graphs.values():
            g.wait(300.0)
    finally:
        for g in graphs.values():
            g.stop()
    n = base.steps + 1
    for ns, g in graphs.items():
        assert all(rc == 0 for rc in g.exit_codes.values()), (ns, g.exit_codes)
        bag = tmp_path / ns / "bag"
        chk = check_bag(bag)
        # Only its own pair, under the names on the wire (the namespace's; its clock remapped into
        # it), each message once (a cross-talking pair would double them).
        wire = {T.in_namespace(t, f"/{ns}") for t in T.TOPICS} - {T.CLOCK} | {f"/{ns}{T.CLOCK}"}
        assert set(chk.counts_rosbags) <= wire, (ns, chk.counts_rosbags)
        for topic in (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS, T.SYNC_E1):
            name = f"/{ns}{topic}"
            assert chk.counts_rosbags[name] == n, (ns, name, chk.counts_rosbags.get(name))
        assert chk.counts_rosbags[f"/{ns}{T.CLOCK}"] > 0
        assert f"namespace: /{ns}" in (bag / "metadata.yaml").read_text()
        traj, info = read_trajectory(bag)  # the pair found under its namespace
        assert info.namespace == f"/{ns}" and info.counts[T.ODOM_MASTER] == n
        ref = simulate(scenarios[ns], "osm_adp")
        diff = max(float(np.abs(traj.eta_s - ref.eta_s).max()), float(np.abs(traj.eta_m - ref.eta_m).max()),
                   float(np.abs(traj.wrench_s - ref.wrench_s).max()))  # fmt: skip
        got, want = _numbers(compute_metrics(traj)), _numbers(compute_metrics(ref))
        worst = max(abs(got[k] - want[k]) / max(1.0, abs(want[k])) for k in want if k in got)
        print(f"/{ns}: {n} samples per topic in its bag; graph vs its offline run: states and "
              f"commands {diff:.3g}, metrics {worst:.3g} (relative)")
        assert diff <= 1e-9 and worst <= 1e-9, (ns, diff, worst)
    # The two runs really differ (equal runs would hide a cross-talk).
    a, b = (simulate(sc, "osm_adp") for sc in scenarios.values())
    assert float(np.abs(a.eta_m - b.eta_m).max()) > 1e-3
    _one_bag_with_two_pairs(tmp_path, {ns: tmp_path / ns / "bag" for ns in graphs}, n)


def _one_bag_with_two_pairs(tmp_path: Path, bags: dict[str, Path], n: int) -> None:
    """A bag holding both pairs (as a wildcard recorder of the domain would): analyze, compare and
    replay name the namespaces found and take ``--namespace``."""
    from auv_sync_ros.analysis.compare import read_bag_runs
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.bag.reader import read_raw
    from auv_sync_ros.bag.writer import Rosbag2Writer
    from auv_sync_ros.cli import main
    from auv_sync_ros.errors import BagError
    from auv_sync_ros.nodes import replay

    both = tmp_path / "both"
    w = Rosbag2Writer(both)
    for bag in bags.values():
        raw = read_raw(bag)
        for topic, msgs in raw.raw.items():
            w.add_topic(topic, raw.reader.topics[topic], raw.reader.offered_qos(topic))
            for data, t in zip(msgs, raw.log_times[topic], strict=True):
                w.write(topic, t, data)
    w.close()
    with pytest.raises(BagError, match=r"pairs under several namespaces \(/team_a, /team_b\): choose one "
                                       "with --namespace"):  # fmt: skip
        read_trajectory(both)
    traj, info = read_trajectory(both, "team_b")
    alone, _ = read_trajectory(bags["team_b"])
    assert info.namespace == "/team_b" and np.array_equal(traj.eta_m, alone.eta_m)
    with pytest.raises(BagError, match=r"no pair under the namespace /team_c \(found: /team_a, /team_b\)"):
        read_trajectory(both, "/team_c")
    runs, _ = read_bag_runs([both, bags["team_a"]], "team_a")
    team_a, _ = read_trajectory(bags["team_a"])
    assert len(runs) == 2 and all(np.array_equal(r.eta_m, team_a.eta_m) for r in runs.values())
    # The command line: one line naming the namespaces, exit 2; --namespace picks one.
    assert main(["analyze", str(both), "--out", str(tmp_path / "an_x"), "--no-figures"]) == 2
    assert main(["analyze", str(both), "--out", str(tmp_path / "an_a"), "--no-figures",
                 "--namespace", "team_a"]) == 0  # fmt: skip
    # Replay: the pair chosen, published under its recorded names, with its own clock.
    with pytest.raises(BagError, match="several namespaces"):
        replay.plan(both)
    plan = replay.plan(both, namespace="team_a")
    assert plan.namespace == "/team_a" and plan.clock_topic == "/team_a/clock" and plan.bag_clock
    assert plan.topics and all(t.startswith("/team_a/") for t in plan.topics)
    assert int((plan.order[:, 0] == plan.topics.index("/team_a/auv_m/odom")).sum()) == n
    single = replay.plan(bags["team_b"])  # one pair: found without --namespace
    assert single.namespace == "/team_b" and single.clock_topic == "/team_b/clock"


ENU = {"odom_convention": "enu_flu", "wrench_convention": "enu_flu", "frame_id": "odom"}
ENU_INPUTS = {"master_convention": "enu_flu", "slave_convention": "enu_flu", "master_frame_id": "odom",
              "slave_frame_id": "odom", "master_child_frame_id": "auv_m/base_link",
              "slave_child_frame_id": "auv_s/base_link"}  # fmt: skip


def test_enu_flu_graph_equals_ned(domain: int, tmp_path: Path) -> None:
    from auv_sync_ros.launch import Graph
    from test.faults.tap import Tap

    sc = replace(Scenario(), duration=DURATION)
    params = {
        "auv_m_plant": {**ENU, "child_frame_id": "auv_m/base_link"},
        "auv_s_plant": {**ENU, "child_frame_id": "auv_s/base_link"},
        "controller": {**ENU_INPUTS, "wrench_convention": "enu_flu", "wrench_frame_id": "auv_s/base_link"},
        "monitor": ENU_INPUTS,
    }
    with Tap(domain, capture=(T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD)) as tap:
        g = Graph(sc, mode="lockstep", domain_id=domain, work_dir=tmp_path / "graph", node_params=params,
                  observers=tap.observers)  # fmt: skip
        g.run(ready_timeout=120.0, timeout=300.0)
        tap.drain()
        captured = {t: list(v) for t, v in tap.captured.items()}
    ref = simulate(sc, "osm_adp")
    n = sc.steps + 1
    # The commands, FLU on the wire, back in FRD: the NED run's.
    w = [cdr.decode_wrench(d) for _, d in captured[T.WRENCH_CMD]]
    assert [ns for ns, _ in w] == [k * 10_000_000 for k in range(n)]
    flu = np.array([force_torque_to_wrench(ft) for _, ft in w])
    frd = np.array([force_torque_to_wrench(swap_force_torque(ft)) for _, ft in w])
    scale = max(1.0, float(np.abs(ref.wrench_s).max()))
    diff_w = float(np.abs(frd - ref.wrench_s).max())
    # The states, ENU/FLU on the wire in the REP-103 frames, back in NED/FRD.
    diffs = []
    for topic, eta, nu, child in ((T.ODOM_MASTER, ref.eta_m, ref.nu_m, "auv_m/base_link"),
                                  (T.ODOM_SLAVE, ref.eta_s, ref.nu_s, "auv_s/base_link")):  # fmt: skip
        unwrap = YawUnwrapper()
        rows = []
        for _, data in captured[topic]:
            assert FrameCheck.frames(data) == ("odom", child)
            _, pose, twist = cdr.decode_odometry(data)
            rows.append(pose_twist_to_state(*swap_pose_twist(pose, twist), unwrap))
        diffs.append(float(np.abs(np.array(rows) - np.hstack([eta, nu])).max()))
    print(f"ENU/FLU graph vs the NED offline run: commands {diff_w:.3g} N (N m), states {max(diffs):.3g}; "
          f"the wire differs from NED by {float(np.abs(flu - ref.wrench_s).max()):.3g}")
    assert diff_w <= 1e-9 * scale and max(diffs) <= 1e-9
    # The conversion is not the identity (the test would pass trivially otherwise).
    assert float(np.abs(flu - ref.wrench_s).max()) > 1e-3
