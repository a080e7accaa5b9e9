"""Process bookkeeping for the fault tests: find every process a launch started, and only those.

Each launcher run gets a unique ``AUV_SYNC_FAULT_TAG`` in its environment; every process it starts
inherits it, so after the run ``/proc/*/environ`` tells exactly which of them are still alive
(orphans), whatever process group or parent they ended up with.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

TAG_VAR = "AUV_SYNC_FAULT_TAG"


def new_tag() -> str:
    """A fresh tag value."""
    return uuid.uuid4().hex


def tagged_pids(tag: str) -> list[int]:
    """PIDs of live (non-zombie) processes whose environment holds ``AUV_SYNC_FAULT_TAG=tag``."""
    needle = f"{TAG_VAR}={tag}".encode()
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            env = (d / "environ").read_bytes()
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and needle in env.split(b"\0"):
            out.append(int(d.name))
    return out


def cmdline(pid: int) -> list[str]:
    """argv of ``pid`` ([] if it is gone)."""
    try:
        return [a.decode() for a in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") if a]
    except OSError:
        return []


def find_node_pid(tag: str, node: str) -> int | None:
    """PID of the tagged process running the node named ``node`` (the launcher's ``-r __node:=<node>``)."""
    for pid in tagged_pids(tag):
        if f"__node:={node}" in cmdline(pid):
            return pid
    return None


@dataclass
class Launch:
    """A running ``auv-sync`` CLI process (its own session, so a stray signal never reaches pytest)."""

    proc: subprocess.Popen[str]
    tag: str
    started: float

    def finish(self, timeout: float) -> tuple[int, str, str]:
        """Wait for the exit (SIGKILL the session after ``timeout``); (rc, stdout, stderr)."""
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill_all()
            out, err = self.proc.communicate()
        return self.proc.returncode, out, err

    def kill_all(self) -> None:
        """SIGKILL the launcher and every process carrying its tag (cleanup after a failure)."""
        for pid in [self.proc.pid, *tagged_pids(self.tag)]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def auv_sync(args: list[str], env: dict[str, str], cwd: Path | None = None) -> Launch:
    """Start ``auv-sync ARGS`` (the venv's console script) with ``env`` plus a fresh tag."""
    tag = new_tag()
    env = {**env, TAG_VAR: tag}
    exe = str(Path(sys.executable).with_name("auv-sync"))
    proc = subprocess.Popen(
        [exe, *args], env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )
    return Launch(proc, tag, time.monotonic())
