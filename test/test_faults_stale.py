"""Fault table row 1: a state older than ``state_timeout`` (50 ms of ROS time) or never received.

Required: the controller publishes an explicit zero wrench (not silence), freezes weight
adaptation, reports ERROR on ``/diagnostics``, and resumes by itself when fresh states return.

* A state stream that stops: the master plant of a realtime graph is frozen with SIGSTOP for a
  second of wall time (its process and DDS threads stop dead, as a hung node would), then
  continued with SIGCONT.
* A state never received: the controller node runs alone; the injector drives ``/clock`` and at
  first publishes no state at all, then fresh pairs of states.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import topics as T
from test.faults.domains import fault_domains
from test.faults.graphs import assert_clean_exit, assert_commands_sane, live_graph
from test.faults.injector import ERROR, FaultInjector, dds_env, odometry_msg, wait_for

SC = Scenario()
DT_NS = 10_000_000
TIMEOUT_NS = 50_000_000  # the default state_timeout
WATCHDOG_NS = 10_000_000  # 1 / watchdog_rate (100 Hz)


@pytest.mark.graph
def test_stopped_state_stream_gives_zero_wrench_error_frozen_weights_then_resumes(tmp_path: Path) -> None:
    pause_s = 1.0
    with live_graph(tmp_path, mode="realtime", rtf=1.0, duration=60.0) as (g, inj):
        assert wait_for(lambda: inj.clock_ns() > 150 * DT_NS, 20.0), "clock did not run"
        master = g.nodes["auv_m_plant"].proc.pid
        os.kill(master, signal.SIGSTOP)
        t_stop = time.monotonic()
        try:
            time.sleep(pause_s)
        finally:
            os.kill(master, signal.SIGCONT)
        t_cont = time.monotonic()
        # Resumes by itself: fresh, non-zero commands and a non-ERROR controller diagnostic.
        assert wait_for(lambda: any(not w.is_zero for w in inj.wrenches(since=t_cont + 0.2)), 10.0), \
            "control did not resume"
        cleared = lambda: any(d.level != ERROR for d in inj.diags(since=t_cont, match="controller: inputs"))  # noqa: E731
        assert wait_for(cleared, 5.0), "the controller's ERROR did not clear"
        time.sleep(0.5)
        g.stop()
        stats = g.stats
    assert_clean_exit(g)

    # Zero wrench, not silence: explicit zero commands at the watchdog rate while the master is frozen.
    paused = [w for w in inj.wrenches() if t_stop <= w.wall <= t_cont]
    zeros = [w for w in paused if w.is_zero]
    assert zeros, "no zero command while the master state was stale"
    first_zero = min(w.stamp_ns for w in zeros)
    # The last master state the controller stepped on before the freeze, from its statuses
    # (stamped with the pair they used), in ROS time: the injector's own receive times lag the
    # graph under load, so "the last master state the injector had by t_stop" read a sample or two
    # early. Statuses received after SIGCONT are the master's backlog, stepped after the outage.
    last_master_ns = max(round(s.fields["t"][0] * 1e9) for s in inj.statuses()
                         if s.wall < t_cont and s.fields["t"][0] * 1e9 < first_zero)  # fmt: skip
    late_ns = first_zero - last_master_ns
    print(f"stale: first zero wrench {late_ns / 1e6:.1f} ms of ROS time after the last master state; "
          f"{len(zeros)} zero commands in {pause_s:.1f} s")  # fmt: skip
    assert late_ns <= TIMEOUT_NS + WATCHDOG_NS + 10_000_000, f"zero wrench only after {late_ns / 1e6:.1f} ms"
    span_ns = max(w.stamp_ns for w in zeros) - first_zero
    assert len(zeros) >= 0.7 * span_ns / WATCHDOG_NS, (len(zeros), span_ns)
    # Nothing but zeros once stale (no command from the stale pair).
    assert all(w.is_zero for w in paused if w.stamp_ns >= first_zero), "non-zero command while stale"
    # ERROR on /diagnostics, naming the stale input.
    errors = [d for d in inj.diags(match="controller: inputs") if t_stop <= d.wall <= t_cont + 0.1]
    assert any(d.level == ERROR and T.ODOM_MASTER in d.message for d in errors), \
        [(d.level, d.message) for d in errors]
    # Frozen adaptation: the first step after the outage does not adapt, so the step after it uses the
    # same weights (the status carries the weights each step used), and adaptation then resumes. In
    # step order, so the injector's own receive latency does not matter.
    steps = sorted(inj.statuses(), key=lambda s: s.fields["t"][0])
    frozen = [i for i, s in enumerate(steps) if s.fields["adapting"] == [0.0] and i > 0
              and s.fields["t"][0] * 1e9 > last_master_ns - 1e6]  # fmt: skip
    assert frozen, "no frozen step after the outage"
    i = frozen[0]
    assert i + 1 < len(steps), "no step after the frozen one"
    assert steps[i + 1].fields["weights"] == steps[i].fields["weights"], "weights moved while frozen"
    assert any(s.fields["adapting"] == [1.0] for s in steps[i + 1 :]), "adaptation never resumed"
    ctrl = stats["controller"]
    assert ctrl is not None and ctrl["stale_events"] >= 1 and ctrl["frozen_steps"] >= 1, ctrl
    assert_commands_sane(inj.wrenches(), SC.wrench_limit)


@pytest.fixture
def lone_controller(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], FaultInjector]]:
    """The controller executable alone on a fault domain, on sim time; an injector owns ``/clock``."""
    with fault_domains(1) as (d,):
        inj = FaultInjector(d, publish=[T.CLOCK, T.ODOM_MASTER, T.ODOM_SLAVE])
        proc = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.nodes.controller", "--ros-args", "-p",
                                 "use_sim_time:=true"], env=dds_env(d),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
        try:
            yield proc, inj
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
            inj.close()


@pytest.mark.graph
def test_state_never_received_gives_zero_wrench_and_error_then_fresh_states_resume(
    lone_controller: tuple[subprocess.Popen[str], FaultInjector],
) -> None:
    proc, inj = lone_controller
    # The controller's state readers and rclpy's /clock reader (best effort: a tick sent before it
    # matched is lost, and ROS time would not have passed for it).
    assert inj.wait_matched(T.ODOM_MASTER) and inj.wait_matched(T.ODOM_SLAVE) and inj.wait_matched(T.CLOCK), \
        "controller not on the graph"
    time.sleep(0.2)  # matching is seen from the writer's side first
    ns = 0

    def tick(n: int, states: bool) -> None:
        nonlocal ns
        for _ in range(n):
            ns += DT_NS
            inj.publish(T.CLOCK, inj.clock_msg(ns))
            if states:
                inj.publish(T.ODOM_MASTER, odometry_msg(SC.x0_master, ns, T.FRAME_WORLD, T.FRAME_MASTER))
                inj.publish(T.ODOM_SLAVE, odometry_msg(SC.x0_slave, ns, T.FRAME_WORLD, T.FRAME_SLAVE))
            time.sleep(0.01)

    t0 = time.monotonic()
    tick(100, states=False)  # 1 s of ROS time with no state at all
    t_fresh = time.monotonic()
    fresh_from = ns + DT_NS
    tick(50, states=True)
    time.sleep(0.3)
    assert proc.poll() is None, "the controller exited"
    silent = inj.wrenches(since=t0)
    zeros = [w for w in silent if w.wall < t_fresh]
    assert zeros and all(w.is_zero for w in zeros), "expected explicit zero commands before any state"
    first = min(w.stamp_ns for w in zeros)
    assert first <= TIMEOUT_NS + 2 * WATCHDOG_NS, f"first zero command at {first / 1e6:.0f} ms of ROS time"
    # At the watchdog rate (ticks that reach the node in one burst fire its ROS-time timer once).
    span = max(w.stamp_ns for w in zeros) - first
    assert span >= 800 * 1_000_000 and len(zeros) >= 0.7 * span / WATCHDOG_NS, (len(zeros), span)
    errs = [d for d in inj.diags(match="controller: inputs") if d.wall < t_fresh]
    seen = [(d.level, d.message) for d in errs]
    assert any(d.level == ERROR and "no state" in d.message for d in errs), seen
    # Fresh states return: the controller steps on every pair, stamped with the states' time.
    stepped = [w for w in inj.wrenches() if w.stamp_ns >= fresh_from and not w.is_zero]
    assert len(stepped) >= 45, len(stepped)
    assert {w.stamp_ns for w in stepped} <= {fresh_from + k * DT_NS for k in range(50)}
    later = [d for d in inj.diags(match="controller: inputs") if d.wall >= t_fresh]
    assert later and later[-1].level != ERROR, [(d.level, d.message) for d in later]
    assert_commands_sane(inj.wrenches(), SC.wrench_limit)
