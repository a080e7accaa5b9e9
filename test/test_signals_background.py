"""``kill -INT`` stops a command started as a script's background job (issue 19 item 4).

A non-interactive shell starts ``cmd &`` with SIGINT ignored, and Python installs no
KeyboardInterrupt handler for a signal ignored at start: the launcher used to run on to its end
(exit 0) and the campaign to finish. Here each command is started exactly that way, from ``bash -c
'... &'``, and ``kill -INT $!`` must give the clean stop of a Ctrl-C: exit 130, the bag closed and
readable, every node's stats line printed, no process left; the campaign keeps its done runs.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from auv_sync_ros.campaign.store import CHUNKS
from auv_sync_ros.ros import protocol
from test.faults.bags import check_bag
from test.faults.domains import fault_domains
from test.faults.injector import dds_env
from test.faults.procs import TAG_VAR, new_tag, tagged_pids

EXE = str(Path(sys.executable).with_name("auv-sync"))
# The job's pid on the first line, its exit code on the last; its own output goes to files.
SCRIPT = '"$@" >"$JOB_OUT" 2>"$JOB_ERR" & echo "$!"; wait "$!"; echo "rc=$?"'


class Job:
    """``bash -c 'cmd &'``: the command as a background job of a script (own session for bash)."""

    def __init__(self, args: list[str], env: dict[str, str], d: Path) -> None:
        self.tag = new_tag()
        self.err = d / "job.err"
        env = {**env, TAG_VAR: self.tag, "JOB_OUT": str(d / "job.out"), "JOB_ERR": str(self.err),
               "MPLBACKEND": "Agg"}  # fmt: skip
        self.bash = subprocess.Popen(["bash", "-c", SCRIPT, "bash", *args], env=env, stdout=subprocess.PIPE,
                                     text=True, start_new_session=True)  # fmt: skip
        assert self.bash.stdout is not None
        self.pid = int(self.bash.stdout.readline())

    def stderr(self) -> str:
        return self.err.read_text(errors="replace") if self.err.exists() else ""

    def wait_for(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.stderr():
            assert self.bash.poll() is None, f"ended before {text!r}: {self.stderr()}"
            assert time.monotonic() < deadline, f"no {text!r} within {timeout} s: {self.stderr()}"
            time.sleep(0.05)

    def interrupt(self, timeout: float) -> tuple[int | None, float]:
        """``kill -INT`` the job; (its exit code as the shell saw it, or None if it did not stop; seconds)."""
        t0 = time.monotonic()
        os.kill(self.pid, signal.SIGINT)
        try:
            out, _ = self.bash.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill_all()
            self.bash.communicate()
            return None, time.monotonic() - t0
        return int(out.strip().splitlines()[-1].removeprefix("rc=")), time.monotonic() - t0

    def kill_all(self) -> None:
        for pid in [self.bash.pid, self.pid, *tagged_pids(self.tag)]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_a_background_job_starts_with_sigint_ignored() -> None:
    """The condition the other tests rely on, as bash sets it (bit SIGINT-1 of SigIgn)."""
    out = subprocess.run(["bash", "-c", "grep SigIgn /proc/self/status & wait"], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    assert int(out.split()[1], 16) & (1 << (signal.SIGINT - 1)), out


def test_the_launcher_hands_no_ignored_stop_signal_to_its_nodes(tmp_path: Path) -> None:
    """A launcher running with SIGINT ignored (a test suite run in the background uses Graph
    directly) starts its nodes with SIGINT and SIGTERM at their defaults, so its stop reaches them."""
    from auv_sync_ros.launch.process import NodeProcess

    node = NodeProcess("probe", "test.faults.sigign", tmp_path / "probe.yaml", tmp_path / "probe.log")
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        node.spawn({**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    finally:
        signal.signal(signal.SIGINT, old)
    assert node.proc is not None and node.proc.wait(60) == 0, node.output()
    ignored = int(node.output().split()[1], 16)
    assert not ignored & ((1 << (signal.SIGINT - 1)) | (1 << (signal.SIGTERM - 1))), node.output()


@pytest.mark.graph
def test_kill_int_stops_a_background_launch_cleanly(tmp_path: Path) -> None:
    with fault_domains(1) as (d,):
        args = [EXE, "launch", "--mode", "realtime", "--duration", "120", "--record", str(tmp_path / "bag"),
                "--work-dir", str(tmp_path / "work"), "--domain-id", str(d)]  # fmt: skip
        job = Job(args, dds_env(d), tmp_path)
        try:
            job.wait_for("graph connected", 90.0)
            time.sleep(3.0)  # a few hundred commands into the bag
            rc, took = job.interrupt(60.0)
        finally:
            job.kill_all()
    err = job.stderr()
    print(f"kill -INT of a background launch: exit {rc} after {took:.2f} s")
    assert rc == 130, (rc, err)
    assert "interrupted" in err and "Traceback" not in err, err
    assert tagged_pids(job.tag) == [], "processes left behind"
    bag = tmp_path / "bag"
    assert (bag / "metadata.yaml").is_file(), "bag not closed"
    chk = check_bag(bag)
    assert chk.counts_rosbags == chk.counts_mcap
    assert chk.counts_rosbags.get("/auv_s/wrench_cmd", 0) >= 100, chk.counts_rosbags
    logs = sorted((tmp_path / "work" / "logs").glob("*.log"))
    assert len(logs) >= 6, logs
    for log in logs:  # every node stopped through its own handler: its stats line is there
        assert protocol.last_stats(log.read_text(errors="replace")) is not None, log.name


@pytest.mark.slow
def test_kill_int_stops_a_background_campaign_cleanly(tmp_path: Path) -> None:
    spec = {"scenario": "nominal", "duration": 20, "controllers": ["osm_adp", "adp"], "seed": 7,
            "samples": 2000, "chunk": 1, "vary": {"slave.eta0[0]": {"uniform": [-1.0, 3.0]}}}  # fmt: skip
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec), encoding="utf-8")
    out = tmp_path / "out"
    job = Job([EXE, "campaign", str(tmp_path / "spec.yaml"), "--out", str(out), "--workers", "1", "--yes"],
              dict(os.environ), tmp_path)  # fmt: skip
    try:
        deadline = time.monotonic() + 120.0
        while len(list((out / CHUNKS).glob("runs-*.parquet"))) < 2:  # runs are coming in
            assert job.bash.poll() is None and time.monotonic() < deadline, job.stderr()
            time.sleep(0.05)
        rc, took = job.interrupt(30.0)
    finally:
        job.kill_all()
    err = job.stderr()
    print(f"kill -INT of a background campaign: exit {rc} after {took:.2f} s")
    assert rc == 130, (rc, err)
    assert "the same command again completes the rest" in err and "Traceback" not in err, err
    assert not (out / "runs.parquet").exists()
    deadline = time.monotonic() + 5.0  # the workers are ended, not left to finish their chunk
    while tagged_pids(job.tag) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert tagged_pids(job.tag) == [], "workers left behind"
