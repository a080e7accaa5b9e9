"""Process helpers of the graph benchmarks: the timestamp probe and peak memory from /proc."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

from auv_sync_ros.bench.probe import READY
from auv_sync_ros.errors import GraphError


def status_mib(pid: int, field: str) -> float | None:
    """A memory field of ``/proc/<pid>/status`` (``VmRSS``, ``VmHWM``, ...) in MiB; None if gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def peak_rss_mib(pid: int) -> float | None:
    """Peak resident set size (``VmHWM``) of a live process in MiB; None if it is gone."""
    return status_mib(pid, "VmHWM")


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time (s) a live process has used so far; None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        # The command name (field 2) may hold spaces: count fields after its closing parenthesis.
        fields = stat[stat.rindex(")") + 2 :].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def probe_env(env: dict[str, str]) -> dict[str, str]:
    """The graph's environment, plus the profile variable Fast DDS 2.14 actually reads.

    The Jazzy PyPI wheels ship Fast DDS 2.14, which only honours ``FASTRTPS_DEFAULT_PROFILES_FILE``;
    without it the probe's participant would bind every interface (checked with ``ss -uanp``).
    """
    out = dict(env)
    if "FASTDDS_DEFAULT_PROFILES_FILE" in out:
        out.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", out["FASTDDS_DEFAULT_PROFILES_FILE"])
    return out


class Probe:
    """The timestamp probe as a child process; ``with Probe(env) as p: ...; rec = p.stop()``."""

    def __init__(self, env: dict[str, str], topics: list[str] | None = None,
                 ready_timeout: float = 20.0) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="auv_sync_bench_probe_")
        self.out = Path(self._dir.name) / "probe.json"
        cmd = [sys.executable, "-m", "auv_sync_ros.bench.probe", "--out", str(self.out)]
        for t in topics or []:
            cmd += ["--topic", t]
        self.proc = subprocess.Popen(cmd, env=probe_env(env), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        assert self.proc.stdout is not None
        deadline = time.monotonic() + ready_timeout
        line = ""
        while time.monotonic() < deadline and self.proc.poll() is None:
            line = self.proc.stdout.readline()
            if line.strip() == READY:
                return
        err = self._kill()
        raise GraphError(f"bench probe did not start: {err or line.strip() or 'timeout'}")

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _kill(self) -> str:
        if self.proc.poll() is None:
            self.proc.kill()
        _, err = self.proc.communicate()
        return err.strip().splitlines()[-1] if err.strip() else ""

    def stop(self, timeout: float = 20.0) -> dict[str, Any]:
        """SIGINT the probe and return its recording."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise GraphError(f"bench probe did not stop within {timeout:.0f} s: {self._kill()}") from None
        if self.proc.returncode != 0 or not self.out.is_file():
            raise GraphError(f"bench probe failed (exit {self.proc.returncode}): {err.strip()[-300:]}")
        data: dict[str, Any] = json.loads(self.out.read_text())
        return data

    def close(self) -> None:
        if self.proc.poll() is None:
            self._kill()
        self._dir.cleanup()

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
