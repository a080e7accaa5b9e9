"""The launcher's pieces without a graph: the topic table, readiness counts, run directories, the
stop's acknowledgement wait, the nodes' fixed-size timing histograms, the long-mission summary."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.errors import ConfigError
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import protocol
from auv_sync_ros.ros.histogram import DurationHistogram

CLASSIC = tuple(n for n in T.NODES if n not in T.ESTIMATORS.values())
GRAPH = (*CLASSIC, T.RECORDER)


def test_every_view_of_the_topic_table_agrees() -> None:
    from auv_sync_ros.ros import qos

    assert list(T.TOPIC_TYPES) == list(T.TOPICS) == list(qos.QOS_BY_TOPIC) == list(qos.PROFILE_NAMES)
    for name, t in T.TOPICS.items():
        assert qos.qos_for(name) == qos.PROFILES[t.qos] and qos.qos_for(name) is not qos.qos_for(name)
        assert T.message_class(t.type_name).__name__ == t.type_name.rsplit("/", 1)[1]
        assert t.publishers, name
    assert set(T.NODES) == {"clock", "auv_m_plant", "auv_s_plant", "controller", "monitor", "markers", "link",
                            "allocator", "auv_m_estimator", "auv_s_estimator"}


def test_the_docs_topic_table_is_the_code_table() -> None:
    page = (Path(__file__).parents[1] / "docs" / "ros-interface.md").read_text()
    assert T.markdown_table() in page


def test_expected_peers_follow_the_graph_and_the_mode() -> None:
    # The command reaches the slave plant and the recorder; without a recorder only the plant.
    assert T.expected_peers("controller", GRAPH, True)[("pub", T.WRENCH_CMD)] == 2
    assert T.expected_peers("controller", CLASSIC, True)[("pub", T.WRENCH_CMD)] == 1
    # The clock reads the monitor's progress in lockstep only.
    assert T.expected_peers("monitor", GRAPH, True)[("pub", T.SYNC_PROGRESS)] == 2
    assert T.expected_peers("monitor", GRAPH, False)[("pub", T.SYNC_PROGRESS)] == 1
    assert ("sub", T.SYNC_PROGRESS) not in T.expected_peers("clock", GRAPH, False)
    # The recorder waits for every writer of every topic (six nodes report diagnostics, the allocator too).
    rec = T.expected_peers(T.RECORDER, GRAPH, True)
    assert {topic for kind, topic in rec if kind == "sub"} == set(T.TOPICS)
    assert rec[("sub", T.DIAGNOSTICS)] == 6
    assert not any(kind == "pub" for kind, _ in rec)


def test_expected_peers_of_an_estimator_graph() -> None:
    """With the estimators the controller (and the link) read them, not the plants' odometry."""
    nav = (*GRAPH, *T.ESTIMATORS.values())
    ctrl = T.expected_peers("controller", nav, True)
    assert ctrl[("sub", T.FILTERED["slave"])] == ctrl[("sub", T.MASTER_LINK)] == 1  # AUV-M: over the link
    assert ("sub", T.FILTERED["master"]) not in ctrl
    no_link = tuple(n for n in nav if n != T.LINK)
    assert T.expected_peers("controller", no_link, True)[("sub", T.FILTERED["master"])] == 1
    assert ("sub", T.ODOM_MASTER) not in ctrl
    assert ctrl[("pub", T.WRENCH_CMD)] == 3  # plant, estimator, recorder
    # readers: monitor, markers, recorder
    assert T.expected_peers("auv_m_plant", nav, True)[("pub", T.ODOM_MASTER)] == 3
    assert T.expected_peers("auv_s_estimator", nav, True)[("sub", T.IMU["slave"])] == 1
    link = T.expected_peers(T.LINK, nav, True)
    assert link[("sub", T.FILTERED["master"])] == 1 and ("sub", T.ODOM_MASTER) not in link
    est = T.expected_peers("auv_m_estimator", nav, True)
    assert est[("pub", T.FILTERED["master"])] == 2  # link, recorder


def test_ready_and_stats_lines_round_trip(tmp_path: Path) -> None:
    from auv_sync_ros.launch.process import NodeProcess

    log = tmp_path / "n.log"
    n = NodeProcess("controller", "controller", tmp_path / "p.yaml", log)
    log.write_text("starting\n")
    assert not n.ready()
    log.write_text("starting\n" + protocol.ready_line("controller") + "\n[WARN] x\n"
                   + protocol.stats_line({"node": "controller", "published": {}}) + "\n")  # fmt: skip
    assert n.ready() and n.ready_at is not None
    assert n.stats() == {"node": "controller", "published": {}}
    assert n.last_words() == "[WARN] x"


def test_each_launch_gets_its_own_run_directory(tmp_path: Path) -> None:
    from auv_sync_ros.launch.graph import Graph

    a = Graph(duration=1.0, record_dir=tmp_path / "run1")
    b = Graph(duration=1.0, record_dir=tmp_path / "run1")  # the same bag path: its own directory still
    c = Graph(duration=1.0, record_dir=tmp_path / "run2")
    assert [g.work_dir.name for g in (a, b, c)] == ["run1.launch", "run1.launch.1", "run2.launch"]
    assert all((g.work_dir / "params").is_dir() and (g.work_dir / "logs").is_dir() for g in (a, b, c))
    with pytest.raises(ConfigError, match="already holds"):
        Graph(duration=1.0, record_dir=tmp_path / "run3", work_dir=a.work_dir)


class _Pub:
    """A writer whose readers acknowledge after ``ack_after`` s (never: None)."""

    def __init__(self, topic: str, ack_after: float | None) -> None:
        self.topic_name = topic
        self.ack_at = None if ack_after is None else time.monotonic() + ack_after
        self.acked_seen: float | None = None

    def wait_for_all_acked(self, timeout: object) -> bool:
        wait = timeout.nanoseconds * 1e-9  # type: ignore[attr-defined]
        now = time.monotonic()
        if self.ack_at is not None and self.ack_at <= now + wait:
            time.sleep(max(0.0, self.ack_at - now))
            self.acked_seen = time.monotonic()
            return True
        time.sleep(wait)
        return False


class _Node:
    def __init__(self, pubs: list[_Pub]) -> None:
        self.publishers = pubs


def test_a_writer_waiting_for_a_dead_reader_does_not_starve_the_others() -> None:
    """The dead node's writer is polled first and never acks; the one read by a slow recorder
    still gets its acknowledgements inside the budget, and the wait ends at the budget."""
    from auv_sync_ros.ros.runtime import flush_publishers

    dead, slow = _Pub("/auv_s/wrench_cmd", None), _Pub("/sync/e1", 0.15)
    t0 = time.monotonic()
    assert flush_publishers(_Node([dead, slow]), budget_s=0.3) is False  # type: ignore[arg-type]
    took = time.monotonic() - t0
    assert slow.acked_seen is not None and slow.acked_seen - t0 < 0.3
    assert 0.3 <= took < 0.3 + 1.5  # the budget, plus a loaded machine's scheduling slack
    fast = [_Pub("/a", 0.0), _Pub("/b", 0.05)]
    assert flush_publishers(_Node(fast), budget_s=5.0) is True  # type: ignore[arg-type]


@pytest.mark.parametrize("center_ms", [0.3, 10.0, 150.0])
def test_histogram_percentiles_match_the_exact_ones(center_ms: float) -> None:
    rng = np.random.default_rng(7)
    x = rng.normal(center_ms * 1e6, center_ms * 5e4 + 2e4, 20000).clip(0).round()
    h = DurationHistogram()
    for v in x:
        h.add(int(v))
    # Within a bin: 1 us below 65.5 ms, 0.27 % of the value above.
    tol = lambda v: max(1000.0, 0.003 * v)  # noqa: E731
    for q in (0.5, 0.99):
        exact = float(np.percentile(x, q * 100, method="lower"))
        assert abs(h.quantile(q) - exact) <= tol(exact), q
    assert h.n == x.size and h.max == x.max()
    jitter = np.abs(x - h.quantile(0.5))
    j = h.folded(h.quantile(0.5))
    assert j.n == x.size and j.max == pytest.approx(jitter.max())
    for q in (0.5, 0.99):
        exact = float(np.percentile(jitter, q * 100, method="lower"))
        # Folded bin by bin: the jitter's resolution is the bin of the period it comes from.
        assert abs(j.quantile(q) - exact) <= tol(exact) + tol(center_ms * 1e6), q
    s = h.summary_ms()
    assert set(s) == {"n", "p50", "p99", "max"} and s["max"] == x.max() * 1e-6


def test_histogram_memory_does_not_grow() -> None:
    h = DurationHistogram()
    size = len(h.counts)
    for i in range(100000):
        h.add(i * 9973 % 10**12)
    assert len(h.counts) == size
    assert math.isnan(DurationHistogram().quantile(0.5)) and DurationHistogram().summary_ms() == {}


def test_long_mission_summary_per_tenth() -> None:
    from auv_sync_ros.bench.long import render, summarize

    # 100 s of sim time at 10x for the first half and 5x for the second; the monitor grows 1 MiB.
    rows = []
    wall = 0.0
    for k in range(0, 1001):
        sim = k * 0.1
        rows.append((wall, sim, {"monitor": 80.0 + (1.0 if sim > 50 else 0.0)}, {"monitor": sim * 0.01}))
        wall += 0.01 if sim < 50 else 0.02
    out = summarize(rows, 100.0, 0.01)
    rtf = [t["rtf"] for t in out["tenths"]]
    assert rtf[:5] == pytest.approx([10.0] * 5, rel=0.03) and rtf[5:] == pytest.approx([5.0] * 5, rel=0.03)
    assert out["rss_mib_10pct"] == {"monitor": 80.0} and out["rss_mib_100pct"] == {"monitor": 81.0}
    assert out["tenths"][3]["cpu_ms_per_step"]["monitor"] == pytest.approx(0.1, rel=0.02)
    text = render({**out, "mission_s": 100.0, "wall_s": 15.0, "rtf": 6.7, "bag_mib": 1.0, "analyze_s": 2.5,
                   "analyze_peak_rss_mib": 300.0, "read_peak_over_arrays": 2.4, "arrays_mib": 5.0})
    assert "at 100 %" in text and "monitor" in text
    assert "analyze of the bag (figures included): 2.5 s, peak RSS 300 MiB" in text
    assert "2.40x the 5 MiB" in text


def test_the_recorder_is_told_the_controller_and_the_link_graph_has_its_overrides(tmp_path: Path) -> None:
    """The bag names its controller (custom_data; analysis reads it back), and each node gets the
    reliable overrides of exactly the subscriptions it has in the graph that runs."""
    import yaml

    from auv_sync_ros.config import load_scenario
    from auv_sync_ros.launch.graph import Graph

    def overrides(graph: Graph, node: str) -> dict[str, str]:
        p = yaml.safe_load((graph.work_dir / "params" / f"{node}.yaml").read_text())["/**"]["ros__parameters"]
        return {f"{topic}.{end}.{k}": v for topic, ends in p.get("qos_overrides", {}).items()
                for end, kv in ends.items() for k, v in kv.items()}  # fmt: skip

    g = Graph(duration=1.0, record_dir=tmp_path / "bag", controller="pid")
    g._plan()
    rec = yaml.safe_load((g.work_dir / "params" / "recorder.yaml").read_text())
    assert rec["/**"]["ros__parameters"]["custom_data"] == ["controller=pid"]
    ctrl = overrides(g, "controller")
    assert ctrl["/auv_m/odom.subscription.reliability"] == "reliable"
    assert "/auv_s/master_link.subscription.reliability" not in ctrl
    linked = Graph(scenario=load_scenario(None, [], "acoustic"), duration=1.0, record_dir=tmp_path / "bag2")
    linked._plan()
    assert "link" in linked.nodes
    ctrl = overrides(linked, "controller")
    assert ctrl["/auv_s/master_link.subscription.reliability"] == "reliable"
    assert "/auv_m/odom.subscription.reliability" not in ctrl
    assert overrides(linked, "link")["/auv_m/odom.subscription.reliability"] == "reliable"


def test_the_estimators_are_scheduled_as_part_of_the_loop() -> None:
    from auv_sync_ros.launch.process import node_priority

    # Between the plants and the controller in an estimator graph: the loop's priority in lockstep,
    # in realtime below the plants (woken once per sample) and above the followers.
    for name in ("auv_m_estimator", "auv_s_estimator"):
        assert node_priority(name, "lockstep", 20) == node_priority("controller", "lockstep", 20) == 20
        rt = node_priority(name, "realtime", 20)
        assert node_priority("monitor", "realtime", 20) < rt < node_priority("auv_s_plant", "realtime", 20)
        assert node_priority(name, "lockstep", 0) == node_priority(name, "realtime", 0) == 0
