"""The graph's OS processes: spawn (own session, death signal, priority), watch, stop.

Every node runs as ``python -m auv_sync_ros.nodes.<module>`` in its own process group with
``PR_SET_PDEATHSIG``: if the launcher itself is killed, the nodes die too, so no process is ever
left behind. Stopping is :func:`terminate`: a normal stop sends SIGINT and gives the nodes time to
have every sample acknowledged (zero loss, :func:`auv_sync_ros.ros.runtime.flush_publishers`);
after a crash it sends :data:`~auv_sync_ros.ros.protocol.ABORT_SIGNAL`, which cuts that wait short,
and escalates to SIGKILL after :data:`ABORT_TIMEOUT_S`.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_sync_ros.ros import protocol

STOP_TIMEOUT_S = 20.0
"""SIGINT-to-SIGTERM wait of the nodes (s): above their acknowledgement budget (runtime.FLUSH_BUDGET_S)."""
RECORDER_STOP_TIMEOUT_S = 30.0
"""SIGINT-to-SIGTERM wait of the nodes stopped last (the recorder drains and closes the bag)."""
ABORT_TIMEOUT_S = 1.5
"""Abort-to-SIGKILL wait (s): above the nodes' abort budget (runtime.ABORT_FLUSH_BUDGET_S) and exit."""
ABORT_EXIT_TIMEOUT_S = 4.0
"""After an abort, how long a node that has printed its stats may take to exit before SIGKILL (s).

A normal stop gives it :data:`STOP_TIMEOUT_S`: under load, tearing down rclpy took over 2 s (twice,
the second in a fresh clone's graph phase: AUV-M's plant killed 2 s after its stats line while its
controller's death was being handled), and a node killed after a clean flush still reports exit
code -9. Above ``runtime.ABORT_TEARDOWN_DUMP_S``, so such a teardown leaves its stacks in the log."""
WAIT_POLL_S = 0.01
"""How often a stop looks at the nodes' state (s)."""

REALTIME_PRIORITY = 20
"""SCHED_RR priority of the realtime nodes and of the lockstep loop (see :func:`node_priority`)."""
LOCKSTEP_RT_NODES = ("auv_m_plant", "auv_s_plant", "controller", "recorder", "link", "allocator",
                     "auv_m_estimator", "auv_s_estimator")  # fmt: skip
"""Nodes at real-time priority in lockstep: the loop (slave state -> controller -> command), the
master it pairs with (and the link node between them, when the graph has one; the estimators
between the plants and the controller, in a ``navigation.mode: estimator`` graph), and the recorder,
the one follower nothing paces (the clock waits for the monitor), which must keep up so a crash
loses little."""
REALTIME_CHAIN = {"clock": 3, "auv_m_plant": 2, "auv_s_plant": 2, "link": 2, "auv_m_estimator": 1,
                  "auv_s_estimator": 1, "controller": 4}  # fmt: skip
"""Realtime: priority above ``rt_priority`` of each node a sample goes through, in its order (clock,
plants, estimators: woken once the plant has sent all of a sample's readings, not at each), and
the controller above them all: its paced command (ros/pacing.py) is the sample's
timing point, and below the plants the slave plant, woken by the command, can preempt it before
it has delivered the command to its other readers (docs/performance.md)."""
FOLLOWER_PRIORITY_DROP = 10
"""Realtime: how far below ``rt_priority`` the followers (monitor, recorder) run."""


def node_priority(name: str, mode: str, rt_priority: int) -> int:
    """SCHED_RR priority of node ``name`` (0: normal scheduling).

    Realtime: graded along a sample's path (clock, plants; the controller, whose paced command is
    the sample's timing point, above them; the followers 10 below), every node under SCHED_RR.
    Lockstep: the loop's nodes and the recorder only (:data:`LOCKSTEP_RT_NODES`); the clock and
    the monitor use the CPU the loop leaves. Why these
    choices, with the measurements: docs/performance.md, "Scheduling".
    """
    if rt_priority <= 0:
        return 0
    if mode == "realtime":
        if name in REALTIME_CHAIN:
            return min(99, rt_priority + REALTIME_CHAIN[name])
        return max(1, rt_priority - FOLLOWER_PRIORITY_DROP)
    return rt_priority if name in LOCKSTEP_RT_NODES else 0


_PR_SET_PDEATHSIG = 1

_SPAWN_BLOCKED = {signal.SIGINT, signal.SIGTERM}
"""Held back while a node is spawned. A Ctrl-C that lands in the interpreter's fork handlers (for
example logging's lock release) raises KeyboardInterrupt where Python only prints "Exception
ignored" and drops it; the launcher then ran the whole mission and exited 0 (seen once in CI).
Blocked, the signal waits and is delivered once the spawn is over."""


def _child_setup(rt_priority: int = 0) -> None:  # runs in the child between fork and exec
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    os.setsid()
    # An ignored signal stays ignored across exec: a launcher started with SIGINT ignored (a script's
    # background job; a test suite run as one) would hand that on, and its own stop of the node
    # (SIGINT, SIGTERM) would be lost while the node starts. So: default. First ignored, which
    # discards one sent to the launcher's group while this child was still in it (held back by the
    # mask; the launcher stops the node itself), then default, then unblocked. libc, not
    # signal.signal: no interpreter state in a fork child.
    libc.signal.argtypes, libc.signal.restype = (ctypes.c_int, ctypes.c_void_p), ctypes.c_void_p
    for sig in _SPAWN_BLOCKED:
        libc.signal(sig, 1)  # SIG_IGN
        libc.signal(sig, 0)  # SIG_DFL
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SPAWN_BLOCKED)  # the mask survives exec
    with contextlib.suppress(Exception):
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if rt_priority:
        # Needs CAP_SYS_NICE (or an rtprio limit); without it the node runs at normal priority.
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(rt_priority))


def _scheduling(pid: int) -> str:
    try:
        if os.sched_getscheduler(pid) == os.SCHED_RR:
            return f"SCHED_RR {os.sched_getparam(pid).sched_priority}"
    except OSError:  # already gone
        return "unknown"
    return "normal"


@dataclass
class NodeProcess:
    """One node of the graph and its process."""

    name: str
    module: str
    params_file: Path
    log_file: Path
    stop_last: bool = False
    ends_run: bool = False
    rt_priority: int = 0
    ros_args: tuple[str, ...] = ()
    """More ``--ros-args`` (the namespace and the clock remap of a namespaced graph)."""
    proc: subprocess.Popen[bytes] | None = None
    scheduling: str = ""
    """What the process got: ``SCHED_RR <priority>`` or ``normal`` (read back after the start)."""
    returncode: int | None = None
    started_at: float = 0.0
    ready_at: float | None = None
    """``time.monotonic()`` when the launcher saw the node's readiness line."""

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def output(self) -> str:
        """Everything the node printed (stdout and stderr, interleaved)."""
        try:
            return self.log_file.read_text(errors="replace")
        except OSError:
            return ""

    def ready(self) -> bool:
        """The node has printed its readiness line (its endpoints matched their peers)."""
        if self.ready_at is None and any(
            ln.startswith(protocol.READY_PREFIX) for ln in self.output().splitlines()
        ):
            self.ready_at = time.monotonic()
        return self.ready_at is not None

    def stats(self) -> dict[str, Any] | None:
        """The node's ``auv_sync_ros.stats`` line, parsed (None if it printed none)."""
        return protocol.last_stats(self.output())

    def last_words(self) -> str:
        """The last line the node printed that is not one of the protocol's ('' if none)."""
        lines = [
            ln.strip()
            for ln in self.output().splitlines()
            if ln.strip() and not ln.startswith((protocol.STATS_PREFIX, protocol.READY_PREFIX))
        ]
        return lines[-1] if lines else ""

    def spawn(self, env: dict[str, str]) -> None:
        """Start the node's process (its output goes to :attr:`log_file`)."""
        module = self.module if "." in self.module else f"auv_sync_ros.nodes.{self.module}"
        cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__node:={self.name}",
               *self.ros_args, "--params-file", str(self.params_file)]  # fmt: skip
        log = open(self.log_file, "wb")
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _SPAWN_BLOCKED)
        # The mask holds a signal back from this thread only: one taken by another thread (the
        # launcher has some) still runs the Python handler here, inside a fork handler, where its
        # KeyboardInterrupt is dropped ("Exception ignored in _releaseLock"; seen with the suite
        # run as a background job). So the handlers only note it until the spawn is over.
        held: list[int] = []
        handlers: dict[signal.Signals, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for blocked in _SPAWN_BLOCKED:
                handlers[blocked] = signal.signal(blocked, lambda signum, frame: held.append(signum))
        try:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                preexec_fn=functools.partial(_child_setup, self.rt_priority),  # noqa: PLW1509 - only setsid and prctl, async-signal-safe
                close_fds=True,
            )
        finally:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
            log.close()
        for signum in dict.fromkeys(held):  # now answered as if it had come a moment later
            signal.raise_signal(signum)
        self.started_at = time.monotonic()
        self.scheduling = _scheduling(self.proc.pid)


def _wait(nodes: list[NodeProcess], done: Callable[[NodeProcess], bool], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not all(done(n) for n in nodes) and time.monotonic() < deadline:
        time.sleep(WAIT_POLL_S)


def terminate(nodes: list[NodeProcess], timeout: float, *, abort: bool = False,
              until: Callable[[NodeProcess], bool] | None = None) -> None:
    """Signal ``nodes`` until each has exited (or, with ``until``, reached that point).

    Normal: SIGINT, SIGTERM after ``timeout``, SIGKILL 2 s later. ``abort``: the abort signal,
    SIGKILL after ``timeout``. A node counts as done once it has exited or ``until(node)`` holds
    (e.g. it printed its stats line: its writers are flushed, only its teardown is left); call
    :func:`reap` for the exit itself.
    """
    steps: tuple[tuple[signal.Signals, float], ...]
    if abort:
        steps = ((protocol.ABORT_SIGNAL, timeout), (signal.SIGKILL, 2.0))
    else:
        steps = ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0))

    def done(n: NodeProcess) -> bool:
        return not n.running or (until is not None and until(n))

    for sig, wait_s in steps:
        pending = [n for n in nodes if not done(n)]
        if not pending:
            break
        for n in pending:
            assert n.proc is not None
            with contextlib.suppress(ProcessLookupError):
                os.killpg(n.proc.pid, sig)
        _wait(pending, done, wait_s)


def reap(nodes: list[NodeProcess], timeout: float = 2.0) -> None:
    """Wait up to ``timeout`` for ``nodes`` to exit, then SIGKILL what is left of their groups."""
    _wait(nodes, lambda n: not n.running, timeout)
    for n in nodes:
        if n.proc is not None:
            # Whatever is left in the group (a node never forks, but be certain).
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(n.proc.pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                n.proc.wait(1.0)
