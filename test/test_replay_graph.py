"""`auv-sync replay` on a real graph: what a recorder records from a replay is the bag it came from."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.bag import harness as h
from auv_sync_ros.bag.reader import read_raw
from auv_sync_ros.bag.synthetic import trajectory_to_bag
from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.ros import topics as T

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


def test_replay_republishes_the_same_bytes_with_the_original_timing(tmp_path: Path, source: Path) -> None:
    out, stats, wall = _record_replay(tmp_path, source, 62, "--rate", "2")
    a, b = read_raw(source), read_raw(out)
    for topic in TOPICS:
        assert stats["published"][topic] == len(a.raw[topic])
        assert b.raw[topic] == a.raw[topic], topic  # raw bytes, in order, none lost or added
    # 3 s of bag time at rate 2 takes ~1.5 s of wall time.
    assert 1.4 < wall < 6.0
    # Log times of the re-recording follow the replayed /clock: within a few samples of the original.
    lag = np.asarray(b.log_times[T.ODOM_MASTER]) - np.asarray(a.log_times[T.ODOM_MASTER])
    assert np.max(np.abs(lag)) <= 50_000_000


def test_topics_filter_start_offset_and_derived_clock(tmp_path: Path, source_noclock: Path) -> None:
    out, stats, _ = _record_replay(tmp_path, source_noclock, 63, "--rate", "4", "--topics", T.ODOM_MASTER,
                                   "--start-offset", "0.5", topics=[T.CLOCK, T.ODOM_MASTER, T.ODOM_SLAVE])
    a, b = read_raw(source_noclock), read_raw(out)
    # Only the master odometry, from 0.5 s on; /clock derived from the log times (one per sample).
    n_keep = sum(1 for t in a.log_times[T.ODOM_MASTER] if t >= 500_000_000)
    assert b.raw[T.ODOM_MASTER] == a.raw[T.ODOM_MASTER][-n_keep:]
    assert b.raw.get(T.ODOM_SLAVE, []) == []
    assert stats["published"][T.CLOCK] == n_keep == len(b.raw[T.CLOCK])


def test_replay_bad_input_exits_2(tmp_path: Path, source: Path) -> None:
    env = h.ros_env(64)
    for args, needle in ((["--topics", "/nope"], "--topics: /nope not in"),
                         (["--rate", "0"], "--rate: must be a positive number"),
                         (["--start-offset", "99"], "is past the end")):
        p, _ = _replay(source, env, *args)
        assert p.returncode == 2, p.stderr
        assert needle in p.stderr and "Traceback" not in p.stderr
    p, _ = _replay(tmp_path / "missing", env)
    assert p.returncode == 2 and "no such file" in p.stderr
