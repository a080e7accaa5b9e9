"""`auv-sync bench`: report schema, the timing arithmetic, bad input, and the quick suite end to end.

Nothing here asserts a speed: the suite measures, the tests check that what it reports is
well-formed (every figure a finite number or an explicit "not available" with its reason).
"""

from __future__ import annotations

import fcntl
import json
import math
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np
import pytest

from auv_sync_ros.bench import NOT_AVAILABLE, SCHEMA, render, validate_report
from auv_sync_ros.bench.machine import machine_info
from auv_sync_ros.bench.results import figure, not_available, spread
from auv_sync_ros.bench.timing import (
    command_period_jitter_ms,
    responses,
    state_to_command_latency_ms,
)
from auv_sync_ros.cli import main
from auv_sync_ros.interface import topics

BENCH_DOMAINS = range(100, 120)


@pytest.fixture
def bench_domain() -> Iterator[int]:
    """A free ROS_DOMAIN_ID of 100-119, locked where the launcher's DomainLease looks."""
    lock_dir = Path(tempfile.gettempdir()) / "auv_sync_ros-domains"
    lock_dir.mkdir(exist_ok=True)
    for d in BENCH_DOMAINS:
        f: IO[str] = open(lock_dir / f"domain-{d}.lock", "a")  # held while the test runs
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        try:
            yield d
        finally:
            f.close()
        return
    pytest.fail("no free ROS domain in 100..119")


def _report(figs: list[dict]) -> dict:
    return {"schema": SCHEMA, "quick": True, "date": "2026-01-01T00:00:00+00:00", "machine": machine_info(),
            "load_average": {"start": [0.0, 0.0, 0.0], "end": [0.0, 0.0, 0.0]}, "noise_note": "n",
            "figures": figs, "wall_time_s": 1.0}


# --- schema -----------------------------------------------------------------------------------------

def test_spread_orders_its_statistics():
    rng = np.random.default_rng(1)
    x = rng.exponential(size=501)
    sp = spread(x, percentiles=(99,))
    assert sp["n"] == 501
    assert sp["min"] <= sp["p25"] <= sp["median"] <= sp["p75"] <= sp["p99"] <= sp["max"]
    assert sp["median"] == pytest.approx(float(np.median(x)))


@pytest.mark.parametrize("bad", [[], [1.0, math.nan], [math.inf]])
def test_spread_refuses_empty_or_non_finite(bad):
    with pytest.raises(ValueError):
        spread(bad)


def test_figure_refuses_non_finite_value():
    with pytest.raises(ValueError, match="non-finite"):
        figure("x", "g", "l", "s", math.nan)


def test_target_comparison_both_directions():
    assert figure("a", "g", "l", "µs", 10.0, target=("<=", 20.0))["meets_target"] is True
    assert figure("b", "g", "l", "µs", 30.0, target=("<=", 20.0))["meets_target"] is False
    assert figure("c", "g", "l", "x", 250.0, target=(">=", 200.0))["meets_target"] is True
    assert not_available("d", "g", "l", "x", "why", target=(">=", 2.0))["meets_target"] is None


def test_validate_accepts_numbers_and_not_available():
    r = _report([figure("a", "g", "l", "s", 1.5, spread_=spread([1.0, 2.0])),
                 not_available("b", "g", "l", "s", "launcher missing")])
    assert validate_report(r) == []
    assert "not available: launcher missing" in render(r)


def test_page_marks_lower_bounds_and_misses():
    from auv_sync_ros.bench.bagfigs import LOWER_BOUND

    bound = figure("r", "recorder", "rate ratio", "x", 5.0, target=(">=", 10.0),
                   conditions={"bound": LOWER_BOUND})
    bound["meets_target"] = None  # as recorder_figures sets it: the publisher set the limit
    miss = figure("s", "step", "osm_adp step", "µs", 30.0, target=("<=", 20.0))
    page = render(_report([bound, miss]))
    assert "≥ 5 x" in page and "undetermined (lower bound)" in page
    assert "| 30 µs |" in page and "**no**" in page


@pytest.mark.parametrize(
    ("mutate", "problem"),
    [
        (lambda f: f.update(value=math.nan), "neither a finite number"),
        (lambda f: f.update(value="fast"), "neither a finite number"),
        (lambda f: f.update(value=NOT_AVAILABLE, reason=""), "without a reason"),
        (lambda f: f["spread"].update(max=math.inf), "spread[max]"),
        (lambda f: f.pop("unit"), "keys must be"),
    ],
)
def test_validate_names_each_problem(mutate, problem):
    f = figure("a", "g", "l", "s", 1.0, spread_=spread([1.0]))
    mutate(f)
    problems = validate_report(_report([f]))
    assert any(problem in p for p in problems), problems


def test_validate_refuses_nan_in_free_form_conditions():
    r = _report([figure("a", "g", "l", "s", 1.0, conditions={"hop_ms": math.nan})])
    assert any("strict JSON" in p for p in validate_report(r))


def test_validate_refuses_duplicate_ids_and_wrong_schema():
    r = _report([figure("a", "g", "l", "s", 1.0), figure("a", "g", "l", "s", 2.0)])
    r["schema"] = "other"
    problems = validate_report(r)
    assert any("duplicate" in p for p in problems) and any("schema" in p for p in problems)


# --- timing arithmetic on synthetic recordings ------------------------------------------------------

def _recording(n: int, dt: float, period_ns, lat_ns, lost: set[int] = frozenset()) -> dict:
    """States written at k*period + offset, the command lat_ns after the later state."""
    stamps = [round(k * dt * 1e9) for k in range(n)]
    t_state = np.cumsum([0, *period_ns[: n - 1]]) + 10_000_000_000
    om = t_state - 5_000
    os_ = t_state
    cmd = os_ + np.asarray(lat_ns[:n])
    keep = [k for k in range(n) if k not in lost]
    def rec(src):
        return {"stamp_ns": [stamps[k] for k in keep], "source_ns": [int(src[k]) for k in keep],
                "received_ns": [int(src[k]) + 50_000 for k in keep]}
    return {topics.ODOM_MASTER: rec(om), topics.ODOM_SLAVE: rec(os_), topics.WRENCH_CMD: rec(cmd)}


def test_jitter_and_latency_recover_the_injected_values():
    rng = np.random.default_rng(7)
    n, dt = 400, 0.01
    dev = rng.integers(-300_000, 300_000, size=n)  # ±0.3 ms period deviations
    lat = rng.integers(200_000, 900_000, size=n)  # 0.2-0.9 ms controller latency
    period = 10_000_000 + dev
    rec = _recording(n, dt, period, np.zeros(n, dtype=int))
    jit = command_period_jitter_ms(rec, dt)
    np.testing.assert_allclose(jit, np.abs(dev[: n - 1]) / 1e6, atol=1e-9)
    rec = _recording(n, dt, np.full(n, 10_000_000), lat)
    np.testing.assert_allclose(state_to_command_latency_ms(rec), lat / 1e6, atol=1e-9)


def test_lost_command_does_not_count_as_a_long_period():
    n, dt = 50, 0.01
    rec = _recording(n, dt, np.full(n, 10_000_000), np.full(n, 100_000), lost={20})
    jit = command_period_jitter_ms(rec, dt)
    assert len(jit) == n - 3 and float(jit.max()) == pytest.approx(0.0, abs=1e-9)


def test_duplicate_samples_keep_the_first():
    n, dt = 10, 0.01
    rec = _recording(n, dt, np.full(n, 10_000_000), np.full(n, 100_000))
    w = rec[topics.WRENCH_CMD]
    for key in w:  # a transient-local re-delivery of every sample, written "later"
        w[key] = w[key] + [v + (10**9 if key != "stamp_ns" else 0) for v in w[key]]
    assert float(state_to_command_latency_ms(rec).max()) == pytest.approx(0.1)


def test_watchdog_commands_are_counted_not_timed():
    n, dt = 30, 0.01
    rec = _recording(n, dt, np.full(n, 10_000_000), np.full(n, 200_000))
    w, om = rec[topics.WRENCH_CMD], rec[topics.ODOM_SLAVE]
    # A stale-input zero wrench stamped t_10, written before the (late) states of t_10.
    w["stamp_ns"].insert(10, om["stamp_ns"][10])
    w["source_ns"].insert(10, om["source_ns"][10] - 50_000_000)
    w["received_ns"].insert(10, om["source_ns"][10] - 49_000_000)
    answers, others = responses(rec)
    assert others == 1 and len(answers) == n
    lat = state_to_command_latency_ms(rec)
    assert float(lat.min()) == pytest.approx(0.2) and float(lat.max()) == pytest.approx(0.2)
    assert float(command_period_jitter_ms(rec, dt).max()) == pytest.approx(0.0, abs=1e-9)


def test_lockstep_times_come_from_the_clock_stats():
    from auv_sync_ros.bench.graph import _clock_wall_s

    stats = {"started_monotonic_s": 100.0, "ended_monotonic_s": 110.0}
    assert _clock_wall_s(stats) == 10.0
    assert _clock_wall_s({"started_monotonic_s": 1.0}) is None  # a clock that never finished
    assert _clock_wall_s(None) is None


@pytest.mark.parametrize("kind", ["clock", "odom", "wrench"])
def test_probe_reads_the_stamp_from_cdr(kind):
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from auv_sync_ros.bench.probe import stamp_ns

    t = Time(sec=123_456, nanosec=789_000_001)
    if kind == "clock":
        m = Clock(clock=t)
    else:
        m = Odometry() if kind == "odom" else WrenchStamped()
        m.header.stamp = t
        m.header.frame_id = "world_ned"
    assert stamp_ns(serialize_message(m)) == 123_456 * 10**9 + 789_000_001


# --- command line -----------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out", "/nonexistent-dir/x.json"], "--out: directory /nonexistent-dir does not exist"),
        (["--markdown", "/tmp"], "--markdown: /tmp is a directory"),
        (["--domain-id", "300"], "--domain-id: must be in [0, 232], got 300"),
        (["--set", "dt=-1"], "dt"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(["bench", "--quick", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def _capable(cap: int) -> bool:
    """This process holds capability number ``cap`` (``CapEff`` of /proc/self/status)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("CapEff:"):
            return bool(int(line.split()[1], 16) >> cap & 1)
    return False


CAP_SETPCAP, CAP_SYS_NICE = 8, 23
UNPRIVILEGED = (["setpriv", "--bounding-set", "-sys_nice"]
                if _capable(CAP_SYS_NICE) and _capable(CAP_SETPCAP) and shutil.which("setpriv")
                else [])  # fmt: skip
"""The bench's command without CAP_SYS_NICE (when this process has it to drop): its nodes, probe and
timer fall back to normal scheduling."""


@pytest.mark.graph
@pytest.mark.slow  # a minute alone; the scheduler starts it first (conftest.pytest_xdist_make_scheduler)
@pytest.mark.background  # no SCHED_RR: tools/test.sh runs it at nice 10 beside the serial tests
def test_quick_suite_writes_a_valid_report(tmp_path, bench_domain, compiled_core):
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    # Without the privilege to raise its processes (the path of a machine without CAP_SYS_NICE), so
    # nothing it starts outranks the wall-time-bound tests that run beside it.
    p = subprocess.run(
        [*UNPRIVILEGED, sys.executable, "-m", "auv_sync_ros", "bench", "--quick", "--out", str(out),
         "--markdown", str(md), "--domain-id", str(bench_domain)],
        # Validity, not speed, is asserted here: a loaded worker may take several minutes.
        capture_output=True, text=True, timeout=900, check=False,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    report = json.loads(out.read_text())
    assert validate_report(report) == []
    assert report["quick"] is True
    ids = {f["id"] for f in report["figures"]}
    # Every row of the table is present, measured or explained.
    for prefix in ("step.osm_adp", "step.adp", "offline.osm_adp", "lockstep.", "realtime.jitter_p99",
                   "realtime.latency_p99", "realtime.jitter_p99_timer_ratio", "recorder.", "analyze.", "rss.",
                   "fast.", "campaign.", "fast.harsh_over_nominal.", "thrusters.alloc_p99_ratio",
                   "navigation.step_ratio", "navigation.rtf_ratio"):
        assert any(i.startswith(prefix) for i in ids), prefix
    # The live view and ctl figures: named, measured by the full bench only (their graphs take > 30 s).
    from auv_sync_ros.bench.liveview import IDS

    view = {f["id"]: f for f in report["figures"] if f["id"] in IDS}
    # One nominal lockstep run, read by the link and estimator comparisons (Budget.shared_nominal).
    by_id = {f["id"]: f for f in report["figures"]}
    if UNPRIVILEGED and by_id["lockstep.rtf"]["value"] != NOT_AVAILABLE:
        sched = by_id["lockstep.rtf"]["conditions"]["scheduling"]
        assert sched and set(sched.values()) == {"normal"}, sched
    for fid in ("link.speed_ratio", "navigation.rtf_ratio"):
        if by_id[fid]["value"] != NOT_AVAILABLE:  # a graph that failed says why instead
            assert "the lockstep section's run" in by_id[fid]["conditions"]["order"], by_id[fid]
    assert set(view) == set(IDS) and all("full bench only" in f["reason"] for f in view.values()), view
    # The core figures need no ROS graph: they are always measured.
    core = [f for f in report["figures"] if f["id"].startswith(("step.", "offline."))]
    assert core and all(isinstance(f["value"], float) for f in core)
    text = md.read_text()
    assert report["machine"]["cpu_model"] in text and "| group | figure |" in text
    assert p.stdout == text


def test_the_nominal_lockstep_run_is_shared_only_where_the_budget_says(monkeypatch):
    """``LockstepRuns``: a section asking to reuse gets the earlier run of the same scenario under
    ``shared_nominal`` (the quick budget), a fresh run otherwise; a graph with parameters of its own
    (the old QoS) is never handed out as the nominal one."""
    import dataclasses

    from auv_sync_ros.bench import graph
    from auv_sync_ros.bench.budget import FULL, QUICK
    from auv_sync_ros.core import Scenario

    started: list[tuple[float, object]] = []

    class FakeRun:
        def __init__(self, sc, mode, duration, domain_id, record_dir, node_params=None):
            assert mode == "lockstep" and sc.duration == duration
            started.append((duration, node_params))

        def run(self, timeout, ready_timeout, probe=True):
            assert probe is False
            return {}, 1.5

    monkeypatch.setattr(graph, "_Run", FakeRun)
    sc = Scenario()
    runs = graph.LockstepRuns(QUICK, None)
    old, _, shared = runs.run(sc, 20.0, 60.0, node_params={"controller": {}})
    assert not shared and len(started) == 1
    nominal, startup, shared = runs.run(sc, 20.0, 60.0, reuse=True)  # the old-QoS run is no nominal
    assert not shared and nominal is not old and startup == 1.5 and len(started) == 2
    again, _, shared = runs.run(dataclasses.replace(sc, duration=123.0), 20.0, 60.0, reuse=True)
    assert shared and again is nominal and len(started) == 2  # the same 20-s graph
    other, _, shared = runs.run(dataclasses.replace(sc, seed=sc.seed + 1), 20.0, 60.0, reuse=True)
    assert not shared and other is not nominal and len(started) == 3
    assert runs.run(sc, 10.0, 60.0, reuse=True)[2] is False  # another mission length
    full = graph.LockstepRuns(FULL, None)
    first = full.run(sc, 20.0, 60.0)[0]
    assert full.run(sc, 20.0, 60.0, reuse=True)[0] is not first  # the full bench alternates its runs


def test_period_jitter_uses_first_copies_of_consecutive_stamps_only():
    from auv_sync_ros.bench.jitter import period_jitter_ms

    ms = 1_000_000
    rec = {"stamp_ns": [0, 10 * ms, 10 * ms, 20 * ms, 40 * ms, 50 * ms],
           "received_ns": [5 * ms, 15 * ms + ms, 99 * ms, 25 * ms, 45 * ms, 55 * ms + 3 * ms]}  # fmt: skip
    # periods 11, 9 (a duplicate ignored), the 20 -> 40 gap skipped, then 13
    assert period_jitter_ms(rec, 0.01).tolist() == pytest.approx([1.0, 1.0, 3.0])


def test_timer_ratio_figure_is_the_median_ratio_or_says_why_not():
    from auv_sync_ros.bench.graph import timer_ratio_figure

    rows = [{"ratio": r, "graph_p99_ms": r, "timer_p99_ms": 1.0, "graph_src_p99_ms": r,
             "timer_src_p99_ms": 1.0, "timer_scheduling": "SCHED_RR 21"}
            for r in (0.8, 2.0, 1.2)]  # fmt: skip
    f = timer_ratio_figure(rows, 20.0)
    assert f["value"] == pytest.approx(1.2) and f["conditions"]["repetitions"] == 3
    na = timer_ratio_figure([{**rows[0], "ratio": math.nan}], 20.0)
    assert na["value"] == NOT_AVAILABLE and "too few" in na["reason"]


def test_live_view_latency_is_the_client_receive_time_minus_the_publication_stamp():
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message

    from auv_sync_ros.bench.liveview import STAMPED, Client, ctl_rtt_ms, stamped_latencies_ms

    def frame(stamp_ns: int) -> bytes:
        m = WrenchStamped()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        return serialize_message(m)

    c = Client(0, None, 0.0)
    t0 = 1_700_000_000_123_456_789
    c.frames = [(t0 + 400_000, STAMPED, 0, frame(t0)), (t0 + 10**9, topics.ODOM_SLAVE, 0, b""),
                (t0 + 2_500_000, STAMPED, 0, frame(t0 + 1_000_000))]  # fmt: skip
    assert stamped_latencies_ms(c) == pytest.approx([0.4, 1.5])
    assert ctl_rtt_ms("controller: active (6.2 ms)") == 6.2
    with pytest.raises(ValueError, match="no round trip"):
        ctl_rtt_ms("controller: active")
