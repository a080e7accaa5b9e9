"""Fault table rows 9-11, with the real ``auv-sync launch`` executable:

* row 9: any node SIGKILLed mid-run -> the launcher notices within 1 s, stops the rest, exits
  non-zero naming the node; within :data:`STOP_BOUND_S` of the kill the graph is down and the bag
  closed, readable (rosbags, mcap) and analysable;
* row 10: Ctrl-C at any moment, startup included -> no process left, bag closed, exit code reported;
* row 11: two graphs at once -> both succeed, no cross-talk, and two launches recording side by
  side in one folder keep their logs and parameter files apart (each in ``<bag>.launch/``).

Every process a launch starts inherits a unique environment tag, so "no orphans" is checked on
``/proc`` for exactly the processes of that launch (see ``faults.procs``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from test.faults.bags import check_bag
from test.faults.domains import fault_domains
from test.faults.injector import FaultInjector, dds_env, prepare_process_env, wait_for
from test.faults.procs import TAG_VAR, Launch, auv_sync, find_node_pid, new_tag, tagged_pids

NODES = ("recorder", "clock", "auv_m_plant", "auv_s_plant", "controller", "monitor", "markers")
# One node of each kind: the bag writer, the time source, a state publisher that also consumes the
# command, the command publisher. The master plant and the monitor die through the same launcher path.
VICTIMS = ("recorder", "clock", "auv_s_plant", "controller")
DT_NS = 10_000_000
STOP_BOUND_S = 8.0
"""Kill of a node to the graph down and the bag closed: the survivors are told not to wait for the
dead node's acknowledgements. 8 s is well under the 16-20 s of a stop that waits out its
acknowledgement budget (before issue 10's abort signal), which these tests tell apart on any
machine; issue 10's 2-s target is a timing, and lives in ``auv-sync bench --crash-stop``
(docs/performance.md, "Stop after a crash"): this test's 2.0-s bound failed once at 2.10 s on a
slow day (a fresh clone's suite at 1.6x its usual CPU time)."""


def _launch(tmp_path: Path, domain: int, *extra: str, duration: float = 120.0) -> Launch:
    args = ["launch", "--duration", str(duration), "--record", str(tmp_path / "bag"),
            "--work-dir", str(tmp_path / "work"), "--domain-id", str(domain), *extra]  # fmt: skip
    return auv_sync(args, dds_env(domain))


def _mapped(pid: int, name: str) -> bool:
    """``name`` appears among the files mapped by ``pid`` (a shared library it has just loaded)."""
    try:
        return name in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _auv_sync_cli(*args: str) -> subprocess.CompletedProcess[str]:
    exe = str(Path(sys.executable).with_name("auv-sync"))
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120, check=False)


def _analyze(bag: Path, out: Path) -> dict[str, Any]:
    """``auv-sync analyze BAG --out OUT --no-figures``; the metrics of its one run."""
    ana = _auv_sync_cli("analyze", str(bag), "--out", str(out), "--no-figures")
    assert ana.returncode == 0, ana.stderr
    runs: dict[str, Any] = json.loads((out / "metrics.json").read_text())
    assert len(runs) == 1, list(runs)
    return runs


def _check_bag_after_crash(bag: Path, victim: str, min_commands: int) -> int:
    """The bag up to the crash: closed (or repaired, if the recorder itself died), readable, analysable,
    holding at least ``min_commands`` wrench commands."""
    if victim == "recorder":  # killed before it could close the bag: repair it first
        rec = _auv_sync_cli("bag", "recover", str(bag), "--json")
        assert rec.returncode == 0, rec.stderr
    assert (bag / "metadata.yaml").is_file(), "the bag was not closed"
    chk = check_bag(bag)
    assert chk.counts_rosbags == chk.counts_mcap
    n = chk.counts_rosbags.get("/auv_s/wrench_cmd", 0)
    assert n >= min_commands, chk.counts_rosbags
    assert chk.wrench_nonfinite == 0
    (metrics,) = _analyze(bag, bag.parent / "analysis").values()
    assert metrics["samples"] >= min_commands, metrics.get("samples")
    return n


@pytest.mark.graph
@pytest.mark.parametrize("victim", VICTIMS)
def test_sigkill_of_any_node_is_noticed_named_and_the_bag_survives(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, victim: str
) -> None:
    """Through the launcher API, so the moment it reacts can be timed: the call of ``Graph.stop``."""
    prepare_process_env()
    from auv_sync_ros.errors import GraphError
    from auv_sync_ros.launch.graph import Graph

    tag = new_tag()
    monkeypatch.setenv(TAG_VAR, tag)  # the graph's processes inherit it
    reacted: list[float] = []
    real_stop = Graph.stop

    def timed_stop(self: Graph, abort: bool = False) -> Any:
        reacted.append(time.monotonic())
        return real_stop(self, abort=abort)

    monkeypatch.setattr(Graph, "stop", timed_stop)
    with fault_domains(1) as (d,), FaultInjector(d) as inj:
        g = Graph(duration=120.0, mode="lockstep", record_dir=tmp_path / "bag", domain_id=d,
                  work_dir=tmp_path / "work")  # fmt: skip
        try:
            g.start()
            g.wait_ready()
            assert wait_for(lambda: inj.clock_ns() >= 100 * DT_NS, 60.0), "the graph never ran"
            time.sleep(1.5)  # past the recorder's flush period (1 s of wall time) into the run
            pid = g.nodes[victim].proc.pid
            t_kill = time.monotonic()
            os.kill(pid, signal.SIGKILL)
            with pytest.raises(GraphError) as err:
                g.wait(timeout=60)
            t_done = time.monotonic()
        finally:
            real_stop(g)
        # Commands on the graph before the crash, as a second reliable subscriber (the injector) got
        # them. A SIGKILLed controller takes with it every sample a reader has not acknowledged yet
        # (one lost on the way to the recorder can no longer be resent; seen: 1 of 704 under load),
        # so for it only what it published up to 1 s before the kill must be in the bag.
        cut = t_kill - 1.0 if victim == "controller" else reacted[0]
        before_stop = len([w for w in inj.wrenches() if w.wall < cut])
        flush = 1.0  # the recorder's flush_period (wall s): what a SIGKILL of the recorder may lose
        before_flush = len([w for w in inj.wrenches() if w.wall < t_kill - flush - 0.2])
    noticed = reacted[0] - t_kill
    down = t_done - t_kill
    print(f"SIGKILL {victim}: stop began after {noticed * 1000:.0f} ms, graph down and bag closed "
          f"after {down:.2f} s")
    assert noticed <= 1.0, f"the launcher reacted after {noticed:.2f} s"
    assert down <= STOP_BOUND_S, f"the graph took {down:.2f} s to stop"
    assert f"node {victim} died" in str(err.value), str(err.value)
    codes = g.exit_codes
    assert codes[victim] == -signal.SIGKILL, codes
    assert all(rc is not None for rc in codes.values()), codes
    assert tagged_pids(tag) == [], "processes left behind"
    # The recorder drains and closes the bag when stopped: nothing is lost, unless it is the victim,
    # when at most its last flush period may be.
    want = before_flush if victim == "recorder" else before_stop
    n = _check_bag_after_crash(tmp_path / "bag", victim, max(want, 1))
    print(f"  bag: {n} commands; {before_stop} seen before the stop, {before_flush} by kill - 1.2 s")


@pytest.mark.graph
def test_sigkill_through_the_cli_exits_non_zero_naming_the_node(tmp_path: Path) -> None:
    """The same fault end to end: ``auv-sync launch`` exits non-zero with one line naming the node,
    within :data:`STOP_BOUND_S` of the kill of the slave plant (the case the issue timed)."""
    with fault_domains(1) as (d,), FaultInjector(d) as inj:
        run = _launch(tmp_path, d)
        try:
            assert wait_for(lambda: inj.clock_ns() >= 200 * DT_NS, 90.0), "the graph never ran"
            pid = find_node_pid(run.tag, "auv_s_plant")
            assert pid is not None
            t_kill = time.monotonic()
            os.kill(pid, signal.SIGKILL)
            rc, _out, err = run.finish(timeout=60)
            took = time.monotonic() - t_kill
        finally:
            run.kill_all()
    print(f"SIGKILL auv_s_plant via the CLI: launcher exit {rc} after {took:.2f} s")
    assert rc not in (0, None), err
    died = [ln for ln in err.splitlines() if "died" in ln]
    assert len(died) == 1 and "auv_s_plant" in died[0] and "-9" in died[0], err
    assert tagged_pids(run.tag) == [], "processes left behind"
    assert took <= STOP_BOUND_S, f"the launcher exited {took:.2f} s after the kill"
    _check_bag_after_crash(tmp_path / "bag", "auv_s_plant", 150)


SIGINT_MOMENTS = (
    "cli_starting",  # the CLI is importing its subcommands (numpy just mapped), before parsing args
    "recorder_starting",  # the recorder process exists, no other node yet
    "nodes_up",  # every node process exists, the clock not yet unpaused (or only just)
    "mid_run",  # 1 s of wall time after the clock passed 1 s of sim time
)


@pytest.mark.graph
@pytest.mark.parametrize("when", SIGINT_MOMENTS)
def test_ctrl_c_at_any_moment_leaves_nothing_and_closes_the_bag(tmp_path: Path, when: str) -> None:
    with fault_domains(1) as (d,), FaultInjector(d) as inj:
        run = _launch(tmp_path, d)
        try:
            if when == "cli_starting":
                assert wait_for(lambda: _mapped(run.proc.pid, "numpy"), 30.0, period=0.001)
            elif when == "recorder_starting":
                assert wait_for(lambda: find_node_pid(run.tag, "recorder") is not None, 60.0, period=0.005)
            elif when == "nodes_up":
                up = lambda: all(find_node_pid(run.tag, n) is not None for n in NODES)  # noqa: E731
                assert wait_for(up, 60.0, period=0.005)
            else:
                assert wait_for(lambda: inj.clock_ns() >= 100 * DT_NS, 90.0), "the graph never ran"
                time.sleep(1.0)
            seen = tagged_pids(run.tag)
            t_int = time.monotonic()
            # Ctrl-C in a terminal signals the foreground process group: the launcher's.
            os.killpg(run.proc.pid, signal.SIGINT)
            rc, _out, err = run.finish(timeout=60)
            took = time.monotonic() - t_int
        finally:
            run.kill_all()
    print(f"SIGINT {when}: {len(seen)} processes at the time, launcher exit {rc} after {took:.2f} s")
    assert tagged_pids(run.tag) == [], "orphans left behind"
    assert rc == 130, (rc, err)
    assert "interrupted" in err, err
    assert "Traceback" not in err, err
    bag = tmp_path / "bag"
    if bag.exists():  # the recorder had started: its bag must be closed, not left for recovery
        assert (bag / "metadata.yaml").is_file(), "bag not closed"
        chk = check_bag(bag)
        assert chk.counts_rosbags == chk.counts_mcap
        if when == "mid_run":
            assert chk.counts_rosbags.get("/auv_s/wrench_cmd", 0) >= 100


@pytest.mark.graph  # takes the launcher's domain leases, which graph runs on this machine hold
def test_launchers_picking_domains_at_once_get_different_ones() -> None:
    """Without ``--domain-id`` each launcher takes the first domain no other holds (a lock file);
    the graph test below pins its domains to the fault-test range instead, so as not to land on
    another engineer's hand-picked domain."""
    from auv_sync_ros.ros.dds import DomainLease

    with DomainLease() as a, DomainLease() as b:
        assert a.domain_id != b.domain_id
        with DomainLease(a.domain_id) as c:  # an explicit ID is honoured even if taken
            assert c.domain_id == a.domain_id


@pytest.mark.graph
def test_two_graphs_at_once_do_not_cross_talk(tmp_path: Path) -> None:
    """Two launches side by side in two domains, different controllers and lengths; each bag holds
    exactly its own graph's messages."""
    plans = {"a": ("osm_adp", 3.0), "b": ("adp", 2.0)}
    runs: dict[str, Launch] = {}
    with fault_domains(2) as domains:
        try:
            for (name, (ctrl, dur)), d in zip(plans.items(), domains, strict=True):
                runs[name] = _launch(tmp_path / name, d, "--controller", ctrl, duration=dur)
            results = {name: r.finish(timeout=120) for name, r in runs.items()}
        finally:
            for r in runs.values():
                r.kill_all()
    for name, (ctrl, dur) in plans.items():
        rc, _out, err = results[name]
        assert rc == 0, (name, err)
        assert tagged_pids(runs[name].tag) == []
        bag = tmp_path / name / "bag"
        chk = check_bag(bag)
        n = round(dur / 0.01) + 1
        # Exactly one command per step of this graph: a second graph's commands would add to it.
        assert chk.counts_rosbags["/auv_s/wrench_cmd"] == n, (name, chk.counts_rosbags)
        assert sorted(chk.wrench_stamps_ns) == [k * DT_NS for k in range(n)]
        assert chk.clock_last_ns == round(dur * 1e9)
        assert list(_analyze(bag, tmp_path / name / "analysis")) == [ctrl]


@pytest.mark.graph
def test_two_launches_recording_in_one_folder_keep_their_files_apart(tmp_path: Path) -> None:
    """``--record DIR/run1`` and ``--record DIR/run2`` at once, no ``--work-dir``: each launch has its
    own run directory (``run1.launch``, ``run2.launch``, named in its first line), both bags are
    complete, and neither run's files mention the other's bag."""
    plans = {"run1": 3.0, "run2": 2.0}
    runs: dict[str, Launch] = {}
    with fault_domains(2) as domains:
        try:
            for (name, dur), d in zip(plans.items(), domains, strict=True):
                args = ["launch", "--duration", str(dur), "--record", str(tmp_path / name),
                        "--domain-id", str(d)]  # fmt: skip
                runs[name] = auv_sync(args, dds_env(d))
            results = {name: r.finish(timeout=120) for name, r in runs.items()}
        finally:
            for r in runs.values():
                r.kill_all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run1", "run1.launch", "run2", "run2.launch"]
    for name, dur in plans.items():
        rc, _out, err = results[name]
        assert rc == 0, (name, err)
        run_dir = tmp_path / f"{name}.launch"
        assert str(run_dir) in err.splitlines()[0], err
        other = "run2" if name == "run1" else "run1"
        params = sorted((run_dir / "params").iterdir())
        assert [p.stem for p in params] == sorted(NODES)
        assert f"bag_path: {tmp_path / name}\n" in (run_dir / "params" / "recorder.yaml").read_text()
        for f in [*params, *(run_dir / "logs").iterdir()]:
            assert str(tmp_path / other) not in f.read_text(errors="replace"), f
        chk = check_bag(tmp_path / name)
        n = round(dur / 0.01) + 1
        assert sorted(chk.wrench_stamps_ns) == [k * DT_NS for k in range(n)], name
        assert chk.clock_last_ns == round(dur * 1e9)
