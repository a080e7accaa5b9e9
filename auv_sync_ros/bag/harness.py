"""Process harness shared by the recorder tests and benchmarks: start/stop a recorder and the
synthetic publisher on a private loopback-only domain, and read their stats lines."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_sync_ros.ros.dds import graph_env

STATS_PREFIX = "auv_sync_ros.stats "


def ros_env(domain_id: int) -> dict[str, str]:
    """Environment of a loopback-only graph on ``domain_id`` (:func:`auv_sync_ros.ros.dds.graph_env`)."""
    return graph_env(domain_id)


def parse_stats(text: str) -> list[dict[str, Any]]:
    """Every ``auv_sync_ros.stats {json}`` line in ``text``."""
    out = []
    for line in text.splitlines():
        if line.startswith(STATS_PREFIX):
            out.append(json.loads(line[len(STATS_PREFIX):]))
    return out


def _bin(name: str) -> str:
    return str(Path(sys.executable).with_name(name))


def start_recorder(bag: Path, env: dict[str, str], topics: Sequence[str] | None = None,
                   params: dict[str, str] | None = None, use_sim_time: bool = False,
                   params_file: Path | None = None) -> subprocess.Popen[str]:
    """Start the ``recorder`` console script (stdout/stderr captured); ``-p`` overrides ``params_file``."""
    cmd = [_bin("recorder"), "--ros-args"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    cmd += ["-p", f"bag_path:={bag}", "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    if topics is not None:
        cmd += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in topics) + "]"]
    for k, v in (params or {}).items():
        cmd += ["-p", f"{k}:={v}"]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT,
         timeout: float = 30.0) -> tuple[int, str, str]:
    """Send ``sig``, wait, return (exit code, stdout, stderr); kills the process if it hangs."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def run_synthetic(env: dict[str, str], count: int, rate: float, topics: Sequence[str] = (),
                  clock_dt: float = 0.0, timeout: float = 300.0) -> dict[str, Any]:
    """Run the synthetic publisher to completion; returns its stats mapping."""
    cmd = [sys.executable, "-m", "auv_sync_ros.bag.synthetic", "--count", str(count), "--rate", str(rate)]
    for t in topics:
        cmd += ["--topic", t]
    if clock_dt > 0:
        cmd += ["--clock-dt", str(clock_dt)]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    stats = parse_stats(p.stdout)
    if p.returncode != 0 or not stats:
        raise RuntimeError(f"synthetic publisher failed (rc {p.returncode}): {p.stderr.strip()[-500:]}")
    return stats[0]


def wait_for(pred: Any, timeout: float, period: float = 0.02) -> bool:
    """Poll ``pred()`` until it is truthy or ``timeout`` wall seconds pass; the last value's truth."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period)
    return bool(pred())


def loopback_only(pid: int) -> list[str]:
    """UDP sockets of ``pid`` bound to anything but 127.0.0.1 (``ss -uanp``); [] if clean."""
    try:
        text = subprocess.run(["ss", "-uanp"], capture_output=True, text=True, check=False).stdout
    except OSError:
        return []
    bad = []
    for line in text.splitlines():
        if f"pid={pid}," in line:
            local = line.split()[3]
            if not local.startswith("127.0.0.1:"):
                bad.append(local)
    return bad

