"""Fail-safe behaviour of the running graph (issue 5's node rows) and of the launcher.

* a node that dies is noticed within about a second, the rest are stopped, the error names it and
  no process is left behind;
* a frozen plant makes the controller's watchdog publish a zero wrench, freeze adaptation and
  report ERROR, and control resumes by itself when the plant comes back;
* NaN / oversized commands are refused by the plant, NaN / absurd states by the controller;
* set_parameters: gains validated as a whole (rho_inf < rho0), read-only plant constants refused.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import time

import pytest

from auv_sync_ros.errors import GraphError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.launch import Graph
from auv_sync_ros.ros.conversions import state_to_pose_twist, wrench_to_force_torque
from test.faults.graphs import assert_clean_exit
from test.faults.tap import Tap

pytestmark = pytest.mark.graph


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie would still answer kill(0): look at its state.
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_dead_node_is_named_and_everything_stops(domain: int, tmp_path) -> None:
    g = Graph(duration=60.0, mode="realtime", domain_id=domain, work_dir=tmp_path)
    with g:
        g.wait_ready(90.0)
        pids = {n: p.proc.pid for n, p in g.nodes.items() if p.proc is not None}
        time.sleep(0.5)
        os.kill(pids["controller"], signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(GraphError, match="controller") as err:
            g.wait(30.0)
        noticed = time.monotonic() - t0
    assert "died" in str(err.value)
    # Noticed within 1 s; stopping the rest takes its own (bounded) time.
    assert noticed < 1.0 + 5.0 + 20.0
    assert g.failed == "controller"
    assert not any(_alive(pid) for pid in pids.values()), "a node outlived the launcher's stop"
    codes = g.exit_codes
    assert codes["controller"] == -signal.SIGKILL
    assert all(rc == 0 for n, rc in codes.items() if n != "controller"), codes


def test_dead_node_noticed_within_one_second(domain: int, tmp_path) -> None:
    g = Graph(duration=60.0, mode="realtime", domain_id=domain, work_dir=tmp_path)
    g.start()
    try:
        g.wait_ready(90.0)
        g.nodes["monitor"].proc.kill()  # type: ignore[union-attr]
        t0 = time.monotonic()
        # _check_alive is what wait() polls every 0.1 s; it raises before stopping the rest.
        original_stop = g.stop
        seen: list[float] = []

        def timed_stop(abort: bool = False) -> dict:
            seen.append(time.monotonic() - t0)
            return original_stop(abort=abort)

        g.stop = timed_stop  # type: ignore[method-assign]
        with pytest.raises(GraphError, match="monitor"):
            g.wait(30.0)
        assert seen and seen[0] < 1.0, f"noticed after {seen}"
    finally:
        g.stop()


def test_watchdog_zero_wrench_then_resume(domain: int, tmp_path) -> None:
    g = Graph(duration=8.0, mode="realtime", domain_id=domain, work_dir=tmp_path)
    with Tap(domain, capture=(T.WRENCH_CMD, T.DIAGNOSTICS)) as tap, g:
        g.wait_ready(90.0)
        time.sleep(2.0)
        master = g.nodes["auv_m_plant"].proc
        assert master is not None
        os.kill(master.pid, signal.SIGSTOP)
        time.sleep(0.5)
        os.kill(master.pid, signal.SIGCONT)
        g.wait(60.0)
    wrenches = [cdr.decode_wrench(d) for _, d in tap.captured[T.WRENCH_CMD]]
    zero = [ns for ns, ft in wrenches if ns % 10_000_000 != 0 or not any(ft)]
    assert zero, "the watchdog published no zero wrench while the master was frozen"
    assert all(not any(ft) for ns, ft in wrenches if ns % 10_000_000 != 0)
    # Control resumed: non-zero commands after the watchdog's first zero. Not after its last: on a
    # loaded machine a realtime graph can let the watchdog fire again later (seen once in a CI run
    # beside a campaign), which says nothing about the resumption after the freeze.
    assert any(any(ft) for ns, ft in wrenches if ns > min(zero))
    ctrl = g.stats["controller"]
    assert ctrl["stale_events"] >= 1
    assert ctrl["frozen_steps"] >= 1
    assert all(math.isfinite(w) for w in ctrl["weights"])
    assert_clean_exit(g)


def test_bad_command_refused_by_plant_and_bad_state_by_controller(domain: int, tmp_path) -> None:
    g = Graph(duration=6.0, mode="realtime", domain_id=domain, work_dir=tmp_path)
    with Tap(domain, publish=(T.WRENCH_CMD, T.ODOM_MASTER)) as tap, g:
        g.wait_ready(90.0)
        time.sleep(1.0)
        wrench = cdr.WrenchEncoder(T.FRAME_SLAVE)
        tap.publish(T.WRENCH_CMD, wrench.encode(1, wrench_to_force_torque((math.nan, 0.0, 0.0, 0.0, 0.0))))
        tap.publish(T.WRENCH_CMD, wrench.encode(2, wrench_to_force_torque((1e9, 0.0, 0.0, 0.0, 0.0))))
        odom = cdr.OdometryEncoder(T.FRAME_WORLD, T.FRAME_MASTER)
        bad_state = (math.inf, 0, 0, 0, 0, 0, 0, 0, 0, 0)
        tap.publish(T.ODOM_MASTER, odom.encode(3, *state_to_pose_twist(bad_state)))
        pitched = (0, 0, 0, math.radians(89.0), 0, 0, 0, 0, 0, 0)
        tap.publish(T.ODOM_MASTER, odom.encode(4, *state_to_pose_twist(pitched)))
        g.wait(60.0)
    plant = g.stats["auv_s_plant"]
    assert plant["rejected"][T.WRENCH_CMD] == 2
    ctrl = g.stats["controller"]
    assert ctrl["rejected"][T.ODOM_MASTER] == 2
    assert all(math.isfinite(w) for w in ctrl["weights"])
    assert_clean_exit(g)


def test_runtime_parameters(domain: int, tmp_path) -> None:
    g = Graph(duration=30.0, mode="realtime", domain_id=domain, work_dir=tmp_path)
    with Tap(domain) as tap, g:
        g.wait_ready(90.0)
        ok, reason = tap.set_parameters("controller", {"osm_adp.rho_inf": [5.0] * 5})[0]
        assert not ok and "rho_inf" in reason and "rho0" in reason
        ok, reason = tap.set_parameters("controller", {"osm_adp.k1": -1.0})[0]
        assert not ok
        ok, reason = tap.set_parameters("controller", {"osm_adp.k1": 0.25})[0]
        assert ok, reason
        ok, reason = tap.set_parameters("controller", {"master.mass": 10.0})[0]
        assert not ok and "read-only" in reason.lower()
        ok, reason = tap.set_parameters("auv_s_plant", {"vehicle.mass": 10.0})[0]
        assert not ok and "read-only" in reason.lower()
        g.stop()
    assert_clean_exit(g)


def test_lockstep_stall_is_reported(domain: int, tmp_path) -> None:
    g = Graph(duration=60.0, mode="lockstep", domain_id=domain, work_dir=tmp_path,
              node_params={"clock": {"stall_timeout": 2.0}})  # fmt: skip
    with g:
        g.wait_ready(90.0)
        ctrl = g.nodes["controller"].proc
        assert ctrl is not None
        os.kill(ctrl.pid, signal.SIGSTOP)  # hung, not dead
        try:
            with pytest.raises(GraphError, match="clock") as err:
                g.wait(60.0)
        finally:
            with contextlib.suppress(ProcessLookupError):  # stop() may have killed it already
                os.kill(ctrl.pid, signal.SIGCONT)
    assert "stalled" in str(err.value) and T.WRENCH_CMD in str(err.value)
