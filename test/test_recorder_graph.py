"""The recorder node on a real (loopback-only) graph: zero loss, clean stop, SIGKILL recovery, bad parameters.

Publisher-side counts come from the synthetic publisher's stats line; the bag is read back with
rosbags and the mcap reader (the libraries, not our code).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from auv_sync_ros.bag.recover import bag_info, recover_bag
from auv_sync_ros.bench.synthetic import DEFAULT_TOPICS, stamp_index
from auv_sync_ros.interface import topics as T
from test import harness as h

pytestmark = pytest.mark.graph


def _bag_counts(bag: Path) -> dict[str, int]:
    with AnyReader([bag]) as r:
        counts = dict.fromkeys((c.topic for c in r.connections), 0)
        for c, _, _ in r.messages():
            counts[c.topic] += 1
    total = 0
    for path in bag.glob("*.mcap"):
        with path.open("rb") as f:
            total += sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    assert total == sum(counts.values())
    return counts


def _indices(bag: Path, topic: str) -> list[int]:
    ts = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic == topic]
        for c, _, raw in r.messages(connections=conns):
            m = ts.deserialize_cdr(raw, c.msgtype)
            out.append(stamp_index(m.header.stamp.sec, m.header.stamp.nanosec))
    return out


def _record(tmp_path: Path, domain: int, count: int, rate: float,
            **kw: object) -> tuple[dict, dict, Path, str]:
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, **kw)  # type: ignore[arg-type]
    try:
        pub = h.run_synthetic(env, count, rate, clock_dt=0.0)
        bad = h.loopback_only(rec.pid)
    finally:
        rc, out, err = h.stop(rec)
    assert rc == 0, err[-2000:]
    stats = h.parse_stats(out)
    assert stats and stats[0]["node"] == "recorder"
    assert bad == [], f"recorder sockets beyond loopback: {bad}"
    return pub, stats[0], bag, err


def test_zero_loss_at_2khz_and_stats_match_the_bag(tmp_path: Path, domain: int) -> None:
    pub, rec, bag, _ = _record(tmp_path, domain, 1500, 2000.0)
    assert pub["acked"]
    counts = _bag_counts(bag)
    for topic, n in pub["published"].items():
        assert rec["received"][topic] == n == counts[topic], topic
    # Every message exactly once, in order.
    assert _indices(bag, T.ODOM_MASTER) == list(range(1500))
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    by_name = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by_name[T.ODOM_MASTER]["message_count"] == 1500
    offered = by_name[T.ODOM_MASTER]["topic_metadata"]["offered_qos_profiles"]
    assert offered and offered[0]["reliability"] == "reliable"
    assert offered[0]["durability"] == "volatile"  # what the graph's publishers offer (ros/qos.py)
    # Topics nobody published are in the bag with 0 messages (the default records the whole table).
    assert by_name[T.DIAGNOSTICS]["message_count"] == 0


def test_zero_loss_unpaced(tmp_path: Path, domain: int) -> None:
    """As fast as the publisher can go (lockstep speed and beyond)."""
    pub, rec, bag, _ = _record(tmp_path, domain, 4000, 0.0)
    counts = _bag_counts(bag)
    assert pub["rate_hz"] > 1000
    for topic, n in pub["published"].items():
        assert counts[topic] == n == rec["received"][topic], topic


def test_sigterm_closes_the_bag(tmp_path: Path, domain: int) -> None:
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, topics=[T.ODOM_MASTER])
    pub = h.run_synthetic(env, 300, 1000.0, topics=[T.ODOM_MASTER])
    rc, out, err = h.stop(rec, signal.SIGTERM)
    assert rc == 0, err
    assert h.parse_stats(out)[0]["received"] == {T.ODOM_MASTER: pub["published"][T.ODOM_MASTER]}
    assert _bag_counts(bag) == {T.ODOM_MASTER: 300}


def test_sigkill_leaves_complete_chunks_that_recover(tmp_path: Path, domain: int) -> None:
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    # Small chunks and a short flush period: a kill loses at most ~0.2 s of messages.
    rec = h.start_recorder(bag, env, topics=[T.ODOM_MASTER, T.ODOM_SLAVE],
                           params={"chunk_size": "8192", "flush_period": "0.2"})
    pub = h.run_synthetic(env, 1000, 1000.0, topics=[T.ODOM_MASTER, T.ODOM_SLAVE])
    time.sleep(0.6)  # past one flush period: everything received is on disk
    rec.kill()
    rec.communicate(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    result = recover_bag(bag)
    assert result["recovered"]
    counts = _bag_counts(bag)
    assert counts == result["messages"] == pub["published"]
    assert _indices(bag, T.ODOM_SLAVE) == list(range(1000))


def test_sigkill_mid_stream_keeps_a_gapless_prefix(tmp_path: Path, domain: int) -> None:
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, topics=[T.ODOM_MASTER], params={"chunk_size": "4096"})
    import subprocess
    import sys

    pub = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.bench.synthetic", "--topic", T.ODOM_MASTER,
                            "--count", "100000", "--rate", "2000"], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert h.wait_for(lambda: any(bag.glob("*.mcap")) and next(bag.glob("*.mcap")).stat().st_size > 40000,
                          timeout=30)
        rec.kill()
        rec.communicate(timeout=10)
    finally:
        pub.kill()
        pub.communicate(timeout=10)
    result = recover_bag(bag)
    n = result["messages"][T.ODOM_MASTER]
    assert n > 0
    assert _indices(bag, T.ODOM_MASTER) == list(range(n))


def test_recorder_keeps_up_with_the_nominal_graph_in_realtime(tmp_path: Path, domain: int) -> None:
    """A short realtime run at the graph's rates: /clock + 4 topics at 100 Hz of sim time."""
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    topics = [T.CLOCK, *DEFAULT_TOPICS]
    rec = h.start_recorder(bag, env, topics=topics, use_sim_time=True)
    pub = h.run_synthetic(env, 500, 400.0, clock_dt=0.01)  # 5 s of sim time at 1x
    rc, _, err = h.stop(rec)
    assert rc == 0, err
    counts = _bag_counts(bag)
    assert counts == pub["published"]
    # Log time = receive time on the ROS (sim) clock: within a few samples of the stamp.
    with AnyReader([bag]) as r:
        ts = get_typestore(Stores.ROS2_JAZZY)
        conns = [c for c in r.connections if c.topic == T.ODOM_MASTER]
        lags = []
        for c, log_time, raw in r.messages(connections=conns):
            m = ts.deserialize_cdr(raw, c.msgtype)
            k = stamp_index(m.header.stamp.sec, m.header.stamp.nanosec)
            lags.append(log_time - round(k * 0.01 * 1e9))
    assert max(abs(x) for x in lags[10:]) <= 250_000_000  # a few samples; more when the machine is loaded


def test_params_file_records_every_graph_topic(tmp_path: Path, domain: int) -> None:
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    params = Path(__file__).resolve().parents[1] / "config" / "recorder.yaml"
    rec = h.start_recorder(bag, env, use_sim_time=True, params_file=params)
    pub = h.run_synthetic(env, 200, 1000.0, clock_dt=0.01)
    rc, out, err = h.stop(rec)
    assert rc == 0, err
    received = h.parse_stats(out)[0]["received"]
    assert set(received) == set(T.TOPIC_TYPES)
    for topic, n in pub["published"].items():
        assert received[topic] == n
    assert _bag_counts(bag) == received


def test_wildcard_records_discovered_topics(tmp_path: Path, domain: int) -> None:
    import subprocess
    import sys

    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, topics=[T.ODOM_MASTER, "*"])
    code = (
        "import time, rclpy\n"
        "from rclpy.qos import QoSProfile, DurabilityPolicy\n"
        "from std_msgs.msg import String\n"
        "rclpy.init(); n = rclpy.create_node('extra')\n"
        "p = n.create_publisher(String, '/extra/chatter', QoSProfile(depth=100, "
        "durability=DurabilityPolicy.TRANSIENT_LOCAL))\n"
        "t = time.time()\n"
        "while p.get_subscription_count() == 0 and time.time() - t < 30: time.sleep(0.05)\n"
        "for i in range(20): p.publish(String(data=f'm{i}'))\n"
        "p.wait_for_all_acked(rclpy.duration.Duration(seconds=10))\n"
    )
    pub = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60,
                         check=False)
    rc, out, err = h.stop(rec)
    assert pub.returncode == 0, pub.stderr[-500:]
    assert rc == 0, err
    received = h.parse_stats(out)[0]["received"]
    assert received["/extra/chatter"] == 20
    assert "/rosout" not in received
    with AnyReader([bag]) as r:
        types = {c.topic: c.msgtype for c in r.connections}
    assert types["/extra/chatter"] == "std_msgs/msg/String"


@pytest.mark.parametrize("split", [{"max_bag_size": "10000"}, {"max_bag_duration": "0.5"}])
def test_split_bag_is_loss_free_and_opens_in_every_reader(tmp_path: Path, split: dict[str, str],
                                                          domain: int) -> None:
    """Splitting like rosbag2: <name>_0.mcap, _1, ...; metadata.yaml lists each; zstd chunks."""
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, topics=[T.ODOM_MASTER, T.ODOM_SLAVE],
                           params={"chunk_size": "4096", **split})
    pub = h.run_synthetic(env, 1500, 1000.0, topics=[T.ODOM_MASTER, T.ODOM_SLAVE])
    rc, out, err = h.stop(rec)
    assert rc == 0, err
    files = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    assert len(files) >= 3, files
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(len(files))]
    per_file = []
    for f in files:
        with f.open("rb") as fh:
            per_file.append(sum(1 for _ in make_reader(fh).iter_messages()))
    assert [f["message_count"] for f in meta["files"]] == per_file
    if "max_bag_duration" in split:
        assert all(f["duration"]["nanoseconds"] < 0.5e9 for f in meta["files"])
    for f in files:
        with f.open("rb") as fh:
            summary = make_reader(fh, validate_crcs=True).get_summary()
        assert summary is not None and {c.compression for c in summary.chunk_indexes} == {"zstd"}
    with Reader(bag) as r:  # rosbags' rosbag2 reader, through metadata.yaml
        assert r.message_count == 3000
    counts = _bag_counts(bag)
    assert counts == pub["published"] == h.parse_stats(out)[0]["received"]
    assert _indices(bag, T.ODOM_SLAVE) == list(range(1500))
    info = bag_info(bag)
    assert info["complete"] and info["message_count"] == 3000 and len(info["files"]) == len(files)
    assert recover_bag(bag)["recovered"] == []


@pytest.mark.slow
def test_zero_loss_realtime_60s_of_sim_time(tmp_path: Path, domain: int) -> None:
    """The nominal graph's traffic paced in realtime at 4x for 60 s of sim time: /clock + 4 topics
    at 100 Hz of sim time (400 Hz of wall time each), 6000 samples per topic in 15 s of wall time.

    At 4x rather than 1x: the same 60 s of sim time and recorder flushes, at four times the
    recorder's load, in a quarter of the suite's time (the 2 kHz test above is the rate limit)."""
    env = h.ros_env(domain)
    bag = tmp_path / "bag"
    rec = h.start_recorder(bag, env, topics=[T.CLOCK, *DEFAULT_TOPICS], use_sim_time=True)
    rtf = 4.0
    pub = h.run_synthetic(env, 6000, rtf * 400.0, clock_dt=0.01, timeout=100.0)
    rc, out, err = h.stop(rec)
    assert rc == 0, err
    assert pub["elapsed_s"] >= 0.98 * 60.0 / rtf  # paced, not unpaced
    # Log time on the sim clock: ~60 s of it, not the 15 s of wall time. The recorder's clock is its
    # own /clock subscription, which on a loaded machine trails the data by some 100 ms of wall time
    # at the end (59.55 s measured once in a fresh clone's suite).
    assert bag_info(bag)["duration_s"] >= 57.0
    assert h.parse_stats(out)[0]["received"] == pub["published"] == _bag_counts(bag)
    assert _indices(bag, T.ODOM_SLAVE) == list(range(6000))


@pytest.mark.parametrize("params, needle", [
    ({"topics": "['/not/a/graph/topic']"}, "topics: /not/a/graph/topic is not a graph topic"),
    ({"chunk_size": "10"}, "chunk_size: must be an integer in"),
    ({"compression": "gzip"}, "compression: must be one of zstd, lz4, none"),
    ({"max_bag_size": "-1"}, "max_bag_size: must be an integer >= 0"),
    ({"max_bag_duration": "-2.0"}, "max_bag_duration: must be a number >= 0 s"),
])
def test_bad_parameters_exit_2_with_one_line(tmp_path: Path, domain: int, params: dict[str, str],
                                             needle: str) -> None:
    env = h.ros_env(domain)
    topics = params.pop("topics", None)
    rec = h.start_recorder(tmp_path / "bag", env, params=params,
                           topics=None if topics is None else [topics.strip("[]'")])
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 2
    lines = [ln for ln in err.splitlines() if "error" in ln]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_existing_bag_path_exits_2(tmp_path: Path, domain: int) -> None:
    (tmp_path / "bag").mkdir()
    rec = h.start_recorder(tmp_path / "bag", h.ros_env(domain))
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 2 and "already exists" in err and "Traceback" not in err


def test_custom_data_entries_must_be_key_value(ros_env: dict[str, str], tmp_path: Path) -> None:
    """A ``custom_data`` entry that is not KEY=VALUE: exit 2 with one line naming the parameter."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "auv_sync_ros.nodes.recorder", "--ros-args",
         "-p", f"bag_path:={tmp_path / 'b'}", "-p", "custom_data:=[controller]"],
        check=False, env=ros_env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "custom_data: entries are KEY=VALUE strings, got 'controller'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "b").exists()
