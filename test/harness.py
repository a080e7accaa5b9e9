"""Process helpers of the recorder and replay tests.

The recorder/publisher helpers are the benchmark's (:mod:`auv_sync_ros.bench.recorder`), so the
tests and the benchmark start processes the same way; the rest is test-only.
"""

from __future__ import annotations

import subprocess
import time
from typing import Any

from auv_sync_ros.bench.recorder import parse_stats, run_synthetic, start_recorder, stop
from auv_sync_ros.ros.dds import graph_env as ros_env

__all__ = ["loopback_only", "parse_stats", "ros_env", "run_synthetic", "start_recorder", "stop", "wait_for"]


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

