"""`auv-sync replay` on a real graph: what a recorder records from a replay is the bag it came from."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.bag.reader import read_raw
from auv_sync_ros.bench.synthetic import trajectory_to_bag
from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.interface import topics as T
from test import harness as h
from test.conftest import lease_test_domain
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph

TOPICS = [T.CLOCK, T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS]


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    traj = simulate(dataclasses.replace(Scenario(), duration=3.0))
    bag = tmp_path_factory.mktemp("src") / "run"
    trajectory_to_bag(traj, bag, chunk_size=1 << 15)
    return bag


@pytest.fixture(scope="module")
def source_noclock(tmp_path_factory: pytest.TempPathFactory) -> Path:
    traj = simulate(dataclasses.replace(Scenario(), duration=1.0))
    bag = tmp_path_factory.mktemp("src") / "noclock"
    trajectory_to_bag(traj, bag, clock=False)
    return bag


def _replay(bag: Path, env: dict[str, str], *args: str) -> tuple[subprocess.CompletedProcess[str], float]:
    cmd = [str(Path(sys.executable).with_name("auv-sync")), "replay", str(bag), *args]
    t0 = time.monotonic()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, check=False)
    return p, time.monotonic() - t0


def _record_replay(tmp_path: Path, bag: Path, domain: int, *args: str,
                   topics: list[str] = TOPICS) -> tuple[Path, dict, float]:
    env = h.ros_env(domain)
    out = tmp_path / "rerecorded"
    rec = h.start_recorder(out, env, topics=topics, use_sim_time=True)
    try:
        time.sleep(1.0)
        p, wall = _replay(bag, env, "--wait-subscribers", "15", *args)
    finally:
        rc, _, err = h.stop(rec)
    assert p.returncode == 0, p.stderr
    assert rc == 0, err
    stats = h.parse_stats(p.stdout)[0]
    return out, stats, wall


def test_replay_republishes_the_same_bytes_with_the_original_timing(
    tmp_path: Path, domain: int, source: Path
) -> None:
    out, stats, wall = _record_replay(tmp_path, source, domain, "--rate", "2")
    a, b = read_raw(source), read_raw(out)
    for topic in TOPICS:
        assert stats["published"][topic] == len(a.raw[topic])
        assert b.raw[topic] == a.raw[topic], topic  # raw bytes, in order, none lost or added
    # 3 s of bag time at rate 2: ~1.5 s between the first and last odometry, by the publish time
    # (the replay's source timestamp, wall clock) the re-recording stored.
    from mcap.reader import make_reader

    with next(out.glob("*.mcap")).open("rb") as f:
        stamps = [m.publish_time for _, _, m in make_reader(f).iter_messages(topics=[T.ODOM_MASTER])]
    span = (max(stamps) - min(stamps)) / 1e9
    bag_span = (a.log_times[T.ODOM_MASTER][-1] - a.log_times[T.ODOM_MASTER][0]) / 1e9
    assert bag_span / 2 - 0.05 < span < bag_span / 2 + 0.5, (span, bag_span)
    assert wall > span
    # Log times of the re-recording follow the replayed /clock: within a few samples of the original.
    lag = np.asarray(b.log_times[T.ODOM_MASTER]) - np.asarray(a.log_times[T.ODOM_MASTER])
    # A recorder stamping with its wall clock would be off by the epoch, and one that ignored the
    # rate by up to half the bag (1.5 s); a loaded machine delays the replayed clock by 0.27 s.
    assert np.max(np.abs(lag)) <= 750_000_000


def test_topics_filter_start_offset_and_derived_clock(
    tmp_path: Path, domain: int, source_noclock: Path
) -> None:
    out, stats, _ = _record_replay(tmp_path, source_noclock, domain, "--rate", "4", "--topics", T.ODOM_MASTER,
                                   "--start-offset", "0.5", topics=[T.CLOCK, T.ODOM_MASTER, T.ODOM_SLAVE])
    a, b = read_raw(source_noclock), read_raw(out)
    # Only the master odometry, from 0.5 s on; /clock derived from the log times (one per sample).
    n_keep = sum(1 for t in a.log_times[T.ODOM_MASTER] if t >= 500_000_000)
    assert b.raw[T.ODOM_MASTER] == a.raw[T.ODOM_MASTER][-n_keep:]
    assert b.raw.get(T.ODOM_SLAVE, []) == []
    assert stats["published"][T.CLOCK] == n_keep == len(b.raw[T.CLOCK])


def test_replay_of_a_split_lz4_bag_without_metadata(tmp_path: Path, domain: int) -> None:
    """A bare directory of 12 MCAP files written by the mcap library (lz4): replayed in order, whole."""
    from test.bagfiles import write_library_bag

    traj = simulate(dataclasses.replace(Scenario(), duration=1.0))
    bag = write_library_bag(traj, tmp_path / "split", "lz4", files=12, metadata=False)[0].parent
    out, stats, _ = _record_replay(tmp_path, bag, domain, "--rate", "4")
    a, b = read_raw(bag), read_raw(out)
    for topic in TOPICS:
        assert stats["published"][topic] == len(a.raw[topic]) == len(traj.t)
        assert b.raw[topic] == a.raw[topic], topic


def test_replay_bad_input_exits_2(tmp_path: Path, domain: int, source: Path) -> None:
    env = h.ros_env(domain)
    for args, needle in ((["--topics", "/nope"], "--topics: /nope not in"),
                         (["--rate", "0"], "--rate: must be a positive number"),
                         (["--start-offset", "99"], "is past the end")):
        p, _ = _replay(source, env, *args)
        assert p.returncode == 2, p.stderr
        assert needle in p.stderr and "Traceback" not in p.stderr
    p, _ = _replay(tmp_path / "missing", env)
    assert p.returncode == 2 and "no such file" in p.stderr


def _stamp_of(ts: object, topic: str, raw: bytes) -> tuple[int, int]:
    m = ts.deserialize_cdr(raw, T.TOPIC_TYPES[topic])  # type: ignore[attr-defined]
    return int(m.header.stamp.sec), int(m.header.stamp.nanosec)


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """A short lockstep run of the real graph, recorded (the launcher's recorder)."""
    from auv_sync_ros.launch.graph import Graph

    bag = tmp_path_factory.mktemp("live") / "bag"
    lease = lease_test_domain()
    try:
        with Graph(Scenario(), controller="osm_adp", duration=4.0, mode="lockstep", record_dir=bag,
                   domain_id=lease.domain_id) as g:
            g.wait_ready()
            g.wait()
    finally:
        lease.release()
    assert_clean_exit(g)
    return bag, g.stats


def test_lockstep_graph_bag_has_every_published_message(live: tuple[Path, dict]) -> None:
    bag, stats = live
    published: dict[str, int] = {}
    for node, s in stats.items():
        if s and node != "recorder":
            for topic, n in s["published"].items():
                published[topic] = published.get(topic, 0) + n
    received = stats["recorder"]["received"]
    counts = {t: len(v) for t, v in read_raw(bag).raw.items()}
    for topic, n in published.items():
        if topic == T.DIAGNOSTICS:
            # Volatile: samples a node publishes before its writer has matched the recorder are not
            # delivered (see the report: the first 1-3 s of diagnostics are sometimes missing).
            assert 0 < received[topic] == counts[topic] <= n
            continue
        assert received[topic] == n == counts[topic], topic


def test_lockstep_bag_metrics_equal_the_offline_simulator(live: tuple[Path, dict]) -> None:
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.core import compute_metrics

    bag, _ = live
    got, contents = read_trajectory(bag)
    assert contents.warnings == []
    offline = simulate(dataclasses.replace(Scenario(), duration=4.0))
    assert len(got.t) == len(offline.t)
    for f in ("eta_m", "eta_s", "e1", "e2", "tau", "wrench_s", "s", "rho", "S", "weights", "cost"):
        np.testing.assert_allclose(getattr(got, f), getattr(offline, f), rtol=1e-9, atol=1e-9, err_msg=f)
    m_bag, m_off = compute_metrics(got), compute_metrics(offline)
    for k, v in m_off.items():
        if isinstance(v, (list, float)):
            np.testing.assert_allclose(np.asarray(m_bag[k], float), np.asarray(v, float), rtol=1e-9,
                                       atol=1e-12, err_msg=k)
        else:
            assert m_bag[k] == v, k


@pytest.mark.slow
def test_replay_into_the_monitor_gives_the_live_diagnostics(
    tmp_path: Path, domain: int, live: tuple[Path, dict]
) -> None:
    import yaml
    from rosbags.typesys import Stores, get_typestore

    from auv_sync_ros.ros import params as P

    bag, _ = live
    env = h.ros_env(domain)
    sc = dataclasses.replace(Scenario(), duration=4.0)
    params = tmp_path / "monitor.yaml"
    params.write_text(yaml.safe_dump(P.params_document(P.scenario_values(sc, "monitor"), use_sim_time=True)))
    outputs = [T.SYNC_E1, T.SYNC_E2, T.SYNC_S, T.SYNC_RHO, T.DIAGNOSTICS]
    rec = h.start_recorder(tmp_path / "replayed", env, topics=outputs, use_sim_time=True)
    mon = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.nodes.monitor", "--ros-args", "--params-file",
                            str(params)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(1.5)
        # A long settle: a writer may count the monitor's reader seconds before that reader has
        # matched the writer (a lost SPDP announcement waits for the next period), and the
        # monitor cannot pair a topic that reaches it seconds late.
        p, _ = _replay(bag, env, "--settle", "5", "--topics", T.CLOCK, T.ODOM_MASTER, T.ODOM_SLAVE,
                       T.WRENCH_CMD, T.CONTROLLER_STATUS)
        assert p.returncode == 0, p.stderr
        time.sleep(0.5)
    finally:
        mrc, _, merr = h.stop(mon)
        rc, rout, err = h.stop(rec)
    assert rc == 0, err
    assert mrc == 0, merr[-1000:]
    a, b = read_raw(bag), read_raw(tmp_path / "replayed")
    # The monitor's per-step outputs are a function of the replayed inputs: byte-identical.
    # The monitor's per-step outputs are a function of the replayed inputs: every one it publishes
    # is byte-identical to the live one of the same step, in step order. Under CPU contention the
    # monitor drops the pairs of a stretch whose two odometries reached it far apart (it buffers 64
    # samples per topic) - live as well as in a replay (reported to the graph's owner) - so only a
    # floor of 20 steps is asked here; what it publishes must be right.
    for topic in (T.SYNC_E1, T.SYNC_E2, T.SYNC_S, T.SYNC_RHO):
        where = {raw: i for i, raw in enumerate(a.raw[topic])}
        mapping = [where.get(raw) for raw in b.raw[topic]]
        assert None not in mapping, topic
        assert mapping == sorted(set(mapping)), topic
        assert len(mapping) >= 20, (topic, len(mapping), rout[-300:])
    ts = get_typestore(Stores.ROS2_JAZZY)

    def monitor_statuses(bc: object) -> list[tuple[str, int, dict[str, str]]]:
        out = []
        for raw in bc.raw[T.DIAGNOSTICS]:  # type: ignore[attr-defined]
            m = ts.deserialize_cdr(raw, "diagnostic_msgs/msg/DiagnosticArray")
            out += [(st.name, int(st.level), {kv.key: kv.value for kv in st.values})
                    for st in m.status if st.name.startswith("monitor")]
        return out

    live_d, replay_d = monitor_statuses(a), monitor_statuses(b)
    assert live_d and replay_d

    def worst(rows: list[tuple[str, int, dict[str, str]]]) -> dict[str, int]:
        w: dict[str, int] = {}
        for name, level, _ in rows:
            w[name] = max(w.get(name, 0), level)
        return w

    # The diagnostics timer runs on ROS time, so its periods fall on other samples in a replay than
    # live; what must agree is each data check's verdict over the run. `inputs` judges delivery
    # timing (input age on the ROS clock), a property of the run's processes, not of the data.
    live_w, replay_w = worst(live_d), worst(replay_d)
    assert set(live_w) == set(replay_w)
    for name in live_w:
        if not name.endswith("inputs"):
            assert replay_w[name] == live_w[name], name
