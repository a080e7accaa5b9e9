"""`auv-sync ctl` against a running realtime graph: the controller as a managed node.

One realtime graph (the paper's scenario, stopped once the checks are done); ``auv-sync ctl`` run
as a user runs it (a process of its own in the graph's domain) for every verb: state, offset (and
a refused one), deactivate (and a transition not allowed), activate, enable false/true, reset, a
namespace where nothing answers. A test tap on the wrench command sees exactly one zero wrench
and no command while the controller is inactive. Every answer ends with the call's round trip;
``auv-sync bench`` measures it (``bench/liveview.py``).
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from auv_sync_ros import cli
from auv_sync_ros.bench.liveview import ctl_rtt_ms
from auv_sync_ros.core import Scenario
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from test.conftest import lease_test_domain
from test.faults.graphs import assert_clean_exit

pytestmark = pytest.mark.graph


def _ctl(domain: int, *words: str, timeout: float = 20.0) -> tuple[int, str, str, float, float]:
    """Run ``auv-sync ctl`` in its own process: rc, stdout, stderr, start and end (monotonic s)."""
    t0 = time.monotonic()
    cmd = [sys.executable, "-m", "auv_sync_ros", "ctl", "--domain-id", str(domain), "--timeout", str(timeout)]
    p = subprocess.run([*cmd, *words], check=False, capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout.strip(), p.stderr.strip(), t0, time.monotonic()


def _rtt_ms(line: str) -> float:
    rtt = ctl_rtt_ms(line)  # ValueError if the line does not end with the round trip
    assert rtt > 0.0, line
    return rtt


@pytest.mark.parametrize(
    ("words", "needle"),
    [(["bogus"], "unknown verb 'bogus'"), (["offset", "1", "2"], "offset takes 4 argument(s), got 2"),
     (["offset", "nan", "0", "0", "0"], "must be finite"), (["enable", "maybe"], "must be true or false"),
     (["--domain-id", "300", "state"], "--domain-id: must be in [0, 232]"),
     (["stuck"], "stuck takes 1 argument(s), got 0 (usage: ctl stuck 'THRUSTER:N, ...')")],
)  # fmt: skip
def test_bad_ctl_input_is_one_line_and_exit_2(
    words: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = cli.main(["ctl", "--domain-id", "77", *words] if words[0] != "--domain-id" else ["ctl", *words])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and "\n" not in err, err


def test_ctl_operates_a_running_realtime_graph() -> None:
    from auv_sync_ros.launch import Graph
    from test.faults.tap import Tap

    lease = lease_test_domain()
    d = lease.domain_id
    tap = Tap(d, capture=(T.WRENCH_CMD,))
    graph = Graph(replace(Scenario(), duration=600.0), mode="realtime", rtf=1.0, record_dir=None, domain_id=d,
                  observers=tap.observers)  # fmt: skip
    rtts: list[float] = []
    try:
        graph.start()
        graph.wait_ready(90.0)
        rc, out, err, _, _ = _ctl(d, "state")
        assert (rc, err) == (0, "") and out.startswith("controller: active ("), (out, err)
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "offset", "-5", "0", "1", "0")
        assert rc == 0 and "offset [-5.0, 0.0, 1.0, 0.0] accepted" in out, (out, err)
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "offset", "0.5", "0", "0", "0")
        assert rc == 2 and out == "" and "\n" not in err and "inside its hull" in err, err
        rc, out, err, t_off0, t_off1 = _ctl(d, "deactivate")
        assert rc == 0 and out.startswith("controller: deactivate -> inactive ("), (out, err)
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "deactivate")
        assert rc == 2 and err.endswith("transition deactivate not allowed from inactive"), err
        rc, out, err, t_on0, _ = _ctl(d, "activate")
        assert rc == 0 and out.startswith("controller: activate -> active ("), (out, err)
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "enable", "false")
        assert rc == 0 and out.startswith("controller: disabled (lifecycle state active)"), (out, err)
        rc, out, err, _, _ = _ctl(d, "enable", "true")
        assert rc == 0 and out.startswith("controller: enabled"), (out, err)
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "reset")
        assert rc == 0 and out.startswith("controller: weights back to W0 [5.0, 5.0, 5.0, 5.0, 5.0]"), out
        rtts.append(_rtt_ms(out))
        rc, out, err, _, _ = _ctl(d, "--namespace", "/nobody", "state", timeout=2.0)
        assert rc == 2 and "no controller answers on /nobody/controller/get_state within 2 s" in err, err
        time.sleep(1.0)
    finally:
        graph.stop()
        tap.close()
        lease.release()
    assert len(rtts) == 6
    assert_clean_exit(graph)
    st = graph.stats["controller"]
    assert st["lifecycle"] == "active" and st["resumes"] == 2, st
    # One zero wrench at the deactivation, then nothing until the activate call; then commands again.
    rx = [(t * 1e-9, cdr.decode_wrench(data)[1]) for t, data in tap.captured[T.WRENCH_CMD]]
    window = [(t, w) for t, w in rx if t_off0 <= t <= t_on0]
    zeros = [t for t, w in window if not any(w)]
    assert len(zeros) == 1, len(zeros)
    assert zeros[0] <= t_off1
    assert [t for t, _ in window if t > zeros[0]] == []
    assert any(t > t_on0 and any(w) for t, w in rx), "commands resumed after activate"


def test_a_controller_without_autostart_waits_unconfigured_and_follows_the_transitions(
    domain: int, tmp_path: Path
) -> None:
    """``autostart:=false``: the standard lifecycle by hand, through ctl; shutdown ends the node (0)."""
    from test.faults.outside import start_node

    run = start_node("controller", domain, tmp_path / "controller.log", "-p", "autostart:=false")
    try:
        rc, out, err, _, _ = _ctl(domain, "state", timeout=60.0)
        assert (rc, err) == (0, "") and out.startswith("controller: unconfigured ("), (out, err)
        rc, out, err, _, _ = _ctl(domain, "activate")
        assert rc == 2 and err.endswith("transition activate not allowed from unconfigured"), err
        rc, out, err, _, _ = _ctl(domain, "reset")
        assert rc == 2 and err.endswith("reset: not configured: nothing to reset"), err
        rc, out, err, _, _ = _ctl(domain, "configure")
        assert rc == 0 and out.startswith("controller: configure -> inactive ("), (out, err)
        rc, out, err, _, _ = _ctl(domain, "activate")
        assert rc == 0 and out.startswith("controller: activate -> active ("), (out, err)
        rc, out, err, _, _ = _ctl(domain, "shutdown")
        assert rc == 0 and out.startswith("controller: shutdown -> finalized ("), (out, err)
        assert run.proc.wait(20.0) == 0
    finally:
        run.stop()
    assert run.stats()["lifecycle"] == "finalized", run.output()[-2000:]
