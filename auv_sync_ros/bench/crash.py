"""Stop time after a crash: ``auv-sync bench --crash-stop N``.

N times: ``auv-sync launch --duration 120`` (lockstep, recorded, loopback-only as always), SIGKILL
of the slave plant once the mission has run for a second of wall time, and the time from the kill
to the launcher's exit (every node down, the bag closed). Prints each time; issue 10's bound is 2 s.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

VICTIM = "auv_s_plant"


def _node_pid(run_dir: Path, node: str) -> int | None:
    """PID of the process running ``node`` with a parameters file under ``run_dir``."""
    want = (f"__node:={node}".encode(), str(run_dir).encode())
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if all(w in cmd for w in want):
            return int(d.name)
    return None


def crash_stop_once(work: Path, victim: str = VICTIM, timeout: float = 120.0) -> dict[str, Any]:
    """One launch, one kill; ``{"stop_s", "exit_code", "error_line", "bag_closed"}``."""
    exe = str(Path(sys.executable).with_name("auv-sync"))
    bag = work / "bag"
    proc = subprocess.Popen([exe, "launch", "--duration", "120", "--record", str(bag)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    assert proc.stderr is not None
    try:
        deadline = time.monotonic() + timeout
        for line in proc.stderr:  # the progress lines start once the clock runs
            if "t =" in line or time.monotonic() > deadline:
                break
        time.sleep(1.0)
        pid = _node_pid(work / "bag.launch", victim)
        if pid is None:
            raise RuntimeError(f"no {victim} process found")
        t_kill = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        rest = proc.stderr.read()
        proc.wait(timeout=timeout)
        stop_s = time.monotonic() - t_kill
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    errors = [ln for ln in rest.splitlines() if "error" in ln]
    return {"stop_s": round(stop_s, 3), "exit_code": proc.returncode,
            "error_line": errors[-1] if errors else "", "bag_closed": (bag / "metadata.yaml").is_file()}


def crash_stop(runs: int, log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """:func:`crash_stop_once` ``runs`` times, each in a fresh temporary directory."""
    out = []
    for i in range(runs):
        with tempfile.TemporaryDirectory(prefix="auv_sync_bench_crash_") as tmp:
            r = crash_stop_once(Path(tmp))
        log(f"crash stop {i + 1}/{runs}: SIGKILL {VICTIM} -> launcher exit {r['exit_code']} after "
            f"{r['stop_s']:.2f} s, bag closed: {r['bag_closed']}")
        out.append(r)
    return out
