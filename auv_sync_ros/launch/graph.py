"""The launcher: the whole ROS 2 graph as OS processes, importable as :class:`Graph`.

::

    with Graph(scenario, controller="osm_adp", mode="lockstep", record_dir=out / "bag") as g:
        g.wait_ready()      # every node up, every topic seen with its type, recorder subscribed
        g.wait()            # until the clock has published the last step (or a node died)
    g.exit_codes, g.stats   # per node

Every node runs as its own process (``python -m auv_sync_ros.nodes.<module>``) in its own process
group, with a generated ROS 2 parameters file, in a private DDS domain restricted to loopback
(:mod:`auv_sync_ros.ros.dds`). The children get ``PR_SET_PDEATHSIG``: if the launcher itself is
killed, they die too, so no process is ever left behind.

Order: the recorder first (the launcher waits until it has subscribed to every topic), then the
clock (paused), both plants, the controller and the monitor; once every expected publisher and
subscriber is on the graph the clock is unpaused through its ``paused`` parameter. Stop: SIGINT to
every node but the recorder, escalating to SIGTERM and SIGKILL after a timeout; the recorder last,
so it can drain and close the bag. A node that exits early (or with a non-zero code) is noticed
within 0.1 s: the rest are stopped and :class:`~auv_sync_ros.errors.GraphError` names it.

The launcher process hosts one small rclpy node (``auv_sync_launcher``) for readiness, unpausing
and progress (it listens to ``/diagnostics`` only: 1 Hz of sim time, no load on the loop). Its
environment gets the graph's DDS settings before rclpy starts.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import ConfigError, GraphError
from auv_sync_ros.ros import dds
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros import topics as T

STATS_PREFIX = "auv_sync_ros.stats "
MODES = ("lockstep", "realtime")
STOP_TIMEOUT_S = 20.0
"""SIGINT-to-SIGTERM wait of the nodes (s): above their acknowledgement budget (runtime.FLUSH_BUDGET_S)."""
RECORDER_STOP_TIMEOUT_S = 30.0
POLL_S = 0.1
STALL_TIMEOUT_S = 30.0
REALTIME_PRIORITY = 20
"""SCHED_RR priority of the realtime nodes and of the lockstep loop (see :class:`Graph`'s ``rt_priority``)."""

LOCKSTEP_RT_NODES = ("auv_m_plant", "auv_s_plant", "controller", "recorder")
"""Nodes at real-time priority in lockstep: the loop (slave state -> controller -> command), the
master it pairs with, and the recorder, the one follower nothing paces (the clock waits for the
monitor), which must keep up so a crash loses little."""
REALTIME_CHAIN = {"clock": 3, "auv_m_plant": 2, "auv_s_plant": 2, "controller": 1}
"""Realtime: priority above ``rt_priority`` of each node a sample goes through, in its order."""
FOLLOWER_PRIORITY_DROP = 10
"""Realtime: how far below ``rt_priority`` the followers (monitor, recorder) run."""


def node_priority(name: str, mode: str, rt_priority: int) -> int:
    """SCHED_RR priority of node ``name`` (0: normal scheduling); see :class:`Graph`'s ``rt_priority``."""
    if rt_priority <= 0:
        return 0
    if mode == "realtime":
        if name in REALTIME_CHAIN:
            return min(99, rt_priority + REALTIME_CHAIN[name])
        return max(1, rt_priority - FOLLOWER_PRIORITY_DROP)
    return rt_priority if name in LOCKSTEP_RT_NODES else 0


_PR_SET_PDEATHSIG = 1


def _scheduling(pid: int) -> str:
    try:
        if os.sched_getscheduler(pid) == os.SCHED_RR:
            return f"SCHED_RR {os.sched_getparam(pid).sched_priority}"
    except OSError:  # already gone
        return "unknown"
    return "normal"


_SPAWN_BLOCKED = {signal.SIGINT, signal.SIGTERM}
"""Held back while a node is spawned. A Ctrl-C that lands in the interpreter's fork handlers (for
example logging's lock release) raises KeyboardInterrupt where Python only prints "Exception
ignored" and drops it; the launcher then ran the whole mission and exited 0 (seen once in CI).
Blocked, the signal waits and is delivered once the spawn is over."""


def _child_setup(rt_priority: int = 0) -> None:  # runs in the child between fork and exec
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SPAWN_BLOCKED)  # the mask survives exec
    os.setsid()
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if rt_priority:
        # Needs CAP_SYS_NICE (or an rtprio limit); without it the node runs at normal priority.
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(rt_priority))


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
    proc: subprocess.Popen[bytes] | None = None
    scheduling: str = ""
    """What the process got: ``SCHED_RR <priority>`` or ``normal`` (read back after the start)."""
    returncode: int | None = None
    started_at: float = 0.0

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def output(self) -> str:
        """Everything the node printed (stdout and stderr, interleaved)."""
        try:
            return self.log_file.read_text(errors="replace")
        except OSError:
            return ""

    def stats(self) -> dict[str, Any] | None:
        """The node's ``auv_sync_ros.stats`` line, parsed (None if it printed none)."""
        for line in reversed(self.output().splitlines()):
            if line.startswith(STATS_PREFIX):
                try:
                    value: dict[str, Any] = json.loads(line[len(STATS_PREFIX) :])
                    return value
                except json.JSONDecodeError:
                    return None
        return None


@dataclass
class Progress:
    """What the launcher knows about the running mission (from the monitor's diagnostics)."""

    sim_time: float = 0.0
    e1_norm: float = math.nan
    wall_time: float = 0.0
    diagnostics: dict[str, tuple[int, str]] = field(default_factory=dict)

    @property
    def rtf(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else 0.0


class Graph:
    """The ROS 2 graph of one mission (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, optional
        The scenario (default: the paper's); ``duration`` overrides its length.
    controller : {"osm_adp", "adp"}
    duration : float, optional
        Mission length (s), a whole number of ``dt``.
    mode : {"lockstep", "realtime"}
    rtf : float
        Real-time factor of realtime mode.
    record_dir : path, optional
        rosbag2 directory the recorder creates (None: no recorder).
    domain_id : int, optional
        ROS_DOMAIN_ID (default: a free one, held with a lock file).
    network : bool
        Allow DDS beyond loopback (opt-in).
    work_dir : path, optional
        Where parameter files and node logs go (default: a new temporary directory).
    node_params : dict, optional
        Extra parameters per node name, e.g. ``{"controller": {"state_timeout": 0.1}}``.
    progress : callable, optional
        Called with a :class:`Progress` about once per wall second while :meth:`wait` runs.
    rt_priority : int, optional
        If > 0, nodes run under ``SCHED_RR`` at this priority (1-99; needs CAP_SYS_NICE, else they
        run at normal priority: :attr:`NodeProcess.scheduling` tells which). Default
        :data:`REALTIME_PRIORITY`; 0 turns it off. In realtime every node runs under SCHED_RR: the
        nodes block between samples and take little CPU, but on a loaded machine they must be
        served first when a sample is due (measured under a load average of 4.5 on 2 cores:
        command jitter p99 went from 9.9 ms to 0.74 ms, state-to-command latency p99 from 6.3 ms
        to 0.69 ms). The priorities are graded along a sample's path (:func:`node_priority`:
        clock, then plants, then controller, then the followers 10 below): every node reads
        ``/clock``, and at equal priorities the monitor and the recorder woke with the plants and
        delayed them (60-s runs, recorder on, quiet machine, command jitter p99: 1.33, 1.46,
        1.74 ms at equal priorities; 0.87, 0.97, 1.11, 1.12, 1.39, 1.94 ms graded). In lockstep
        the loop's nodes (both plants and the controller) and the recorder get it
        (:data:`LOCKSTEP_RT_NODES`); the clock and the monitor stay at normal priority and use the
        CPU the loop leaves (the clock waits for the monitor, so it cannot fall behind). A lockstep
        step is a chain of wake-ups, and every other process that wakes at the same moment delays
        it: measured on 2 cores (60-s missions, t_0 to the last controller status), 9.7-10.7x at
        normal priority, 12.4-12.8x with the loop at SCHED_RR. Giving every node the priority, or
        the followers SCHED_IDLE instead, did not help.
    capture : iterable of str, optional
        Topics the launcher's own node records in memory (serialized bytes with the wall receive
        time), for tests: :attr:`captured`. Adds one subscriber per topic to the loop.
    """

    def __init__(
        self,
        scenario: Scenario | None = None,
        controller: str = "osm_adp",
        duration: float | None = None,
        mode: str = "lockstep",
        rtf: float = 1.0,
        record_dir: str | Path | None = None,
        domain_id: int | None = None,
        *,
        network: bool = False,
        work_dir: str | Path | None = None,
        node_params: dict[str, dict[str, Any]] | None = None,
        progress: Callable[[Progress], None] | None = None,
        capture: tuple[str, ...] | list[str] = (),
        rt_priority: int | None = None,
    ) -> None:
        sc = scenario if scenario is not None else Scenario()
        if duration is not None:
            from dataclasses import replace

            try:
                sc = replace(sc, duration=float(duration))
            except ConfigError as exc:
                raise ConfigError("--duration", exc.constraint) from None
        if controller not in ("osm_adp", "adp"):
            raise ConfigError("--controller", f"must be osm_adp or adp, got {controller!r}")
        if mode not in MODES:
            raise ConfigError("--mode", f"must be lockstep or realtime, got {mode!r}")
        if not (math.isfinite(rtf) and 0.01 <= rtf <= 1000.0):
            raise ConfigError("--rtf", f"must be in [0.01, 1000], got {rtf}")
        self.scenario = sc
        self.controller = controller
        self.mode = mode
        self.rtf = float(rtf)
        self.record_dir = Path(record_dir) if record_dir is not None else None
        if self.record_dir is not None and self.record_dir.exists():
            raise ConfigError("--record", f"{self.record_dir} already exists (the recorder creates it)")
        self.network = network
        self._requested_domain = domain_id
        self._lease: dds.DomainLease | None = None
        self.work_dir = (
            Path(work_dir) if work_dir is not None else Path(tempfile.mkdtemp(prefix="auv_sync_graph-"))
        )
        self.node_params = node_params or {}
        self.progress_cb = progress
        if rt_priority is None:
            rt_priority = REALTIME_PRIORITY
        if not 0 <= int(rt_priority) <= 99:
            raise ConfigError("--rt-priority", f"must be in [0, 99], got {rt_priority}")
        self.rt_priority = int(rt_priority)
        self.capture = tuple(capture)
        unknown = [t for t in self.capture if t not in T.TOPIC_TYPES]
        if unknown:
            raise ConfigError("capture", f"not graph topics: {', '.join(unknown)}")
        self.captured: dict[str, list[tuple[int, bytes]]] = {t: [] for t in self.capture}
        self.progress = Progress()
        self.nodes: dict[str, NodeProcess] = {}
        self.env: dict[str, str] = {}
        self._probe: _Probe | None = None
        self._t_start = 0.0
        self._t_run = 0.0
        self.wall_time = 0.0
        self.failed: str | None = None
        self._stopped = False
        self.topic_types: dict[str, list[str]] = {}
        """Topic names and types on the graph when it became ready."""

    # -- properties ----------------------------------------------------------------------------

    @property
    def domain_id(self) -> int:
        if self._lease is None:
            raise GraphError("the graph is not started")
        return self._lease.domain_id

    @property
    def exit_codes(self) -> dict[str, int | None]:
        """Exit code of every node (None while running; negative: killed by that signal)."""
        return {n: p.returncode if p.proc is None else p.proc.poll() for n, p in self.nodes.items()}

    @property
    def stats(self) -> dict[str, dict[str, Any] | None]:
        """Each node's parsed shutdown stats line."""
        return {n: p.stats() for n, p in self.nodes.items()}

    def outputs(self) -> dict[str, str]:
        """Each node's captured output."""
        return {n: p.output() for n, p in self.nodes.items()}

    # -- parameter files -----------------------------------------------------------------------

    def _write_params(self, name: str, values: dict[str, Any], *, sim_time: bool = True) -> Path:
        values = {**values, **self.node_params.get(name, {})}
        path = self.work_dir / "params" / f"{name}.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump(P.params_document(values, use_sim_time=sim_time), sort_keys=False))
        return path

    def _plan(self) -> None:
        sc = self.scenario
        logs = self.work_dir / "logs"
        logs.mkdir(parents=True, exist_ok=True)

        def add(name: str, module: str, values: dict[str, Any], **kw: Any) -> None:
            sim_time = kw.pop("sim_time", True)
            prio = node_priority(name, self.mode, self.rt_priority)
            self.nodes[name] = NodeProcess(
                name, module, self._write_params(name, values, sim_time=sim_time), logs / f"{name}.log",
                rt_priority=prio, **kw,
            )  # fmt: skip

        if self.record_dir is not None:
            add(
                "recorder",
                "recorder",
                {"bag_path": str(self.record_dir), "topics": list(T.TOPIC_TYPES)},
                stop_last=True,
            )
        clock = P.scenario_values(sc, "clock")
        # A hung (not dead) node would stall lockstep forever: the clock gives up after 30 s without
        # a step and names what it waits for, and the launcher reports it like a dead node.
        clock.update(
            mode=self.mode,
            rtf=self.rtf,
            paused=True,
            duration=sc.duration,
            dt=sc.dt,
            stall_timeout=STALL_TIMEOUT_S,
        )
        add("clock", "clock", clock, ends_run=True, sim_time=False)
        for role, name in (("master", "auv_m_plant"), ("slave", "auv_s_plant")):
            v = P.scenario_values(sc, "plant", role=role)
            v["time_mode"] = self.mode
            add(name, "plant", v)
        ctrl = P.scenario_values(sc, "controller")
        ctrl["controller"] = self.controller
        add("controller", "controller", ctrl)
        add("monitor", "monitor", P.scenario_values(sc, "monitor"))

    # -- lifecycle -----------------------------------------------------------------------------

    def start(self) -> Graph:
        """Take a domain, write the parameter files, start the recorder and then every node."""
        self._lease = dds.DomainLease(self._requested_domain)
        self.env = dds.graph_env(self._lease.domain_id, network=self.network)
        self.env["ROS_LOG_DIR"] = str(self.work_dir / "ros_log")
        self._plan()
        self._t_start = time.monotonic()
        self._probe = _Probe(self.env, self._lease.domain_id, self._on_diagnostics, self.captured)
        rec = self.nodes.get("recorder")
        if rec is not None:
            self._spawn(rec)
            self._until(
                lambda: self._probe is not None and self._probe.recorder_subscribed(),
                30.0,
                "the recorder did not subscribe to every topic",
            )
        for n in self.nodes.values():
            if n.proc is None:
                self._spawn(n)
        return self

    def _spawn(self, n: NodeProcess) -> None:
        module = n.module if "." in n.module else f"auv_sync_ros.nodes.{n.module}"
        cmd = [
            sys.executable,
            "-m",
            module,
            "--ros-args",
            "-r",
            f"__node:={n.name}",
            "--params-file",
            str(n.params_file),
        ]
        log = open(n.log_file, "wb")
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _SPAWN_BLOCKED)
        try:
            n.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=self.env,
                preexec_fn=functools.partial(_child_setup, n.rt_priority),  # noqa: PLW1509 - only setsid and prctl, async-signal-safe
                close_fds=True,
            )
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
            log.close()
        n.started_at = time.monotonic()
        n.scheduling = _scheduling(n.proc.pid)

    def _check_alive(self, allow_end: bool = False) -> None:
        for n in self.nodes.values():
            if n.proc is None:
                continue
            rc = n.proc.poll()
            if rc is None:
                continue
            if allow_end and n.ends_run and rc == 0:
                continue
            self.failed = n.name
            last = [ln for ln in n.output().splitlines() if ln.strip() and not ln.startswith(STATS_PREFIX)]
            detail = f": {last[-1].strip()}" if last else ""
            self.stop()
            raise GraphError(f"node {n.name} died (exit code {rc}){detail}; log: {n.log_file}")

    def _until(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            self._check_alive()
            if time.monotonic() > deadline:
                self.stop()
                raise GraphError(f"{what} within {timeout:.0f} s (logs: {self.work_dir / 'logs'})")
            time.sleep(POLL_S)

    def wait_ready(self, timeout: float = 60.0) -> float:
        """Wait until every expected endpoint is on the graph, then unpause the clock.

        Returns the start-up time (s, wall) from :meth:`start`.
        """
        assert self._probe is not None
        probe = self._probe
        self._until(
            lambda: probe.graph_complete(self.record_dir is not None, self.mode == "lockstep"),
            timeout,
            "the graph did not come up",
        )
        self.topic_types = probe.topic_types()
        if not probe.set_paused(False, timeout=max(5.0, timeout / 2)):
            self._check_alive()
            self.stop()
            raise GraphError("could not unpause the clock (its parameter service did not answer)")
        self._t_run = time.monotonic()
        return self._t_run - self._t_start

    def wait(self, timeout: float | None = None) -> float:
        """Block until the clock has finished the mission; returns the mission wall time (s).

        Raises GraphError naming a node that died (the rest are stopped first).
        """
        clock = self.nodes["clock"]
        assert clock.proc is not None
        deadline = None if timeout is None else time.monotonic() + timeout
        next_report = time.monotonic() + 1.0
        while clock.proc.poll() is None:
            self._check_alive(allow_end=True)
            now = time.monotonic()
            if deadline is not None and now > deadline:
                self.stop()
                raise GraphError(f"the mission did not finish within {timeout:.0f} s")
            if self.progress_cb is not None and now >= next_report:
                self.progress.wall_time = now - self._t_run
                self.progress_cb(self.progress)
                next_report = now + 1.0
            time.sleep(POLL_S)
        self.wall_time = time.monotonic() - self._t_run
        self._check_alive(allow_end=True)
        return self.wall_time

    def stop(self) -> dict[str, int | None]:
        """Stop every node (SIGINT, then SIGTERM, then SIGKILL), the recorder last; return the exit codes."""
        if self._stopped:
            return self.exit_codes
        self._stopped = True
        first = [n for n in self.nodes.values() if not n.stop_last]
        last = [n for n in self.nodes.values() if n.stop_last]
        self._terminate(first, STOP_TIMEOUT_S)
        self._terminate(last, RECORDER_STOP_TIMEOUT_S)
        if self._probe is not None:
            self._probe.close()
            self._probe = None
        if self._lease is not None:
            self._lease.release()
        for n in self.nodes.values():
            if n.proc is not None:
                n.returncode = n.proc.returncode
        return self.exit_codes

    @staticmethod
    def _terminate(nodes: list[NodeProcess], timeout: float) -> None:
        for sig, wait_s in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            alive = [n for n in nodes if n.running]
            if not alive:
                break
            for n in alive:
                assert n.proc is not None
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(n.proc.pid, sig)
            deadline = time.monotonic() + wait_s
            for n in alive:
                assert n.proc is not None
                with contextlib.suppress(subprocess.TimeoutExpired):
                    n.proc.wait(max(0.0, deadline - time.monotonic()))
        # Reap whatever else is left in the groups (a node never forks, but be certain).
        for n in nodes:
            if n.proc is not None:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(n.proc.pid, signal.SIGKILL)

    def run(self, ready_timeout: float = 60.0, timeout: float | None = None) -> float:
        """start + wait_ready + wait + stop; returns the mission wall time. Raises GraphError on failure."""
        try:
            if self._lease is None:
                self.start()
            self.wait_ready(ready_timeout)
            wall = self.wait(timeout)
        finally:
            self.stop()
        bad = {n: rc for n, rc in self.exit_codes.items() if rc != 0}
        if bad:
            name, rc = next(iter(bad.items()))
            raise GraphError(f"node {name} exited with code {rc}; log: {self.nodes[name].log_file}")
        return wall

    def __enter__(self) -> Graph:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- interacting with the running graph ------------------------------------------------------

    def set_parameters(
        self, node: str, values: dict[str, Any], timeout: float = 10.0
    ) -> list[tuple[bool, str]]:
        """``set_parameters`` on a running node; one ``(successful, reason)`` per value."""
        if self._probe is None:
            raise GraphError("the graph is not running")
        return self._probe.set_parameters(node, values, timeout)

    def publish(self, topic: str, data: bytes) -> None:
        """Publish serialized ``data`` on a graph topic from the launcher's node (fault injection)."""
        if self._probe is None:
            raise GraphError("the graph is not running")
        self._probe.publish(topic, data)

    # -- progress ------------------------------------------------------------------------------

    def _on_diagnostics(self, statuses: list[tuple[str, int, str, dict[str, str]]]) -> None:
        for name, level, message, values in statuses:
            self.progress.diagnostics[name] = (level, message)
            if name.endswith(": sync"):
                with contextlib.suppress(KeyError, ValueError):
                    self.progress.sim_time = float(values["t"])
                    self.progress.e1_norm = float(values["e1_norm"])


class _Probe:
    """The launcher's own rclpy node, in its own context, spun by a background thread."""

    def __init__(
        self,
        env: dict[str, str],
        domain_id: int,
        on_diag: Callable[[Any], None],
        captured: dict[str, list[tuple[int, bytes]]],
    ) -> None:
        # Fast DDS and rcl read these from the process environment when the context starts.
        for key in (*dds.PROFILE_VARS, "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION"):
            if key in env:
                os.environ[key] = env[key]
            else:
                os.environ.pop(key, None)
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from auv_sync_ros.ros.qos import qos_for

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=_no_signals())
        self.node = Node("auv_sync_launcher", context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._on_diag = on_diag

        def diag_cb(msg: DiagnosticArray) -> None:
            on_diag(
                [
                    (
                        s.name,
                        int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                        s.message,
                        {kv.key: kv.value for kv in s.values},
                    )
                    for s in msg.status
                ]
            )

        self.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, diag_cb, qos_for(T.DIAGNOSTICS))
        for topic, store in captured.items():
            pkg, _, name = T.TOPIC_TYPES[topic].split("/")
            msg_type = getattr(__import__(f"{pkg}.msg", fromlist=[name]), name)

            def on_raw(data: bytes, store: list[tuple[int, bytes]] = store) -> None:
                store.append((time.monotonic_ns(), data))

            self.node.create_subscription(msg_type, topic, on_raw, qos_for(topic), raw=True)
        self._param_client: Any = None
        self._clients: dict[str, Any] = {}
        self._pubs: dict[str, Any] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="auv_sync_launcher", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutting down under us
                return

    # -- graph queries -------------------------------------------------------------------------

    def topic_types(self) -> dict[str, list[str]]:
        """Every topic on the graph with its type names."""
        return {name: list(types) for name, types in self.node.get_topic_names_and_types()}

    _types = topic_types

    def publish(self, topic: str, data: bytes) -> None:
        """Publish raw bytes on ``topic`` (a publisher per topic, made on first use)."""
        from auv_sync_ros.ros.qos import qos_for

        pub = self._pubs.get(topic)
        if pub is None:
            pkg, _, name = T.TOPIC_TYPES[topic].split("/")
            msg_type = getattr(__import__(f"{pkg}.msg", fromlist=[name]), name)
            pub = self._pubs[topic] = self.node.create_publisher(msg_type, topic, qos_for(topic))
            time.sleep(0.5)  # let the readers match before the first sample
        pub.publish(data)

    def set_parameters(self, node: str, values: dict[str, Any], timeout: float) -> list[tuple[bool, str]]:
        """Set parameters of ``node`` through its parameter service."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = self._clients.get(node)
        if client is None:
            client = self._clients[node] = AsyncParameterClient(self.node, node)
        if not client.wait_for_services(timeout_sec=timeout):
            raise GraphError(f"{node}: parameter service not available")
        fut = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                raise GraphError(f"{node}: set_parameters timed out")
            time.sleep(0.01)
        res = fut.result()
        return [(bool(r.successful), str(r.reason)) for r in res.results] if res is not None else []

    def recorder_subscribed(self) -> bool:
        """The recorder has a subscription on every topic of the table."""
        for topic in T.TOPIC_TYPES:
            infos = self.node.get_subscriptions_info_by_topic(topic)
            if not any(i.node_name == "recorder" for i in infos):
                return False
        return True

    def graph_complete(self, with_recorder: bool, lockstep: bool) -> bool:
        """Every topic exists with its type, and every expected publisher and subscriber is there."""
        types = self._types()
        for topic, type_name in T.TOPIC_TYPES.items():
            if type_name not in types.get(topic, []):
                return False
        pubs = {
            T.CLOCK: {"clock"},
            T.ODOM_MASTER: {"auv_m_plant"},
            T.ODOM_SLAVE: {"auv_s_plant"},
            T.WRENCH_CMD: {"controller"},
            T.CONTROLLER_STATUS: {"controller"},
            T.SYNC_E1: {"monitor"},
            T.SYNC_E2: {"monitor"},
            T.SYNC_S: {"monitor"},
            T.SYNC_RHO: {"monitor"},
            T.SYNC_PROGRESS: {"monitor"},
            T.DIAGNOSTICS: {"monitor", "controller"},
        }
        # In lockstep the clock follows the monitor's progress.
        subs = {
            T.CLOCK: {"auv_m_plant", "auv_s_plant", "controller", "monitor"},
            T.ODOM_MASTER: {"controller", "monitor"},
            T.ODOM_SLAVE: {"controller", "monitor"},
            T.WRENCH_CMD: {"auv_s_plant"},
            T.CONTROLLER_STATUS: {"monitor"},
            T.SYNC_PROGRESS: {"clock"} if lockstep else set(),
        }
        for topic, names in pubs.items():
            if not names <= {i.node_name for i in self.node.get_publishers_info_by_topic(topic)}:
                return False
        for topic, names in subs.items():
            have = {i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)}
            want = names | {"recorder"} if with_recorder else names
            if not want <= have:
                return False
        return True

    def set_paused(self, paused: bool, timeout: float) -> bool:
        """Set the clock's ``paused`` parameter; True once the clock accepted it."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        if self._param_client is None:
            self._param_client = AsyncParameterClient(self.node, "clock")
        if not self._param_client.wait_for_services(timeout_sec=timeout):
            return False
        fut = self._param_client.set_parameters([Parameter("paused", Parameter.Type.BOOL, paused)])
        deadline = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.01)
        res = fut.result()
        return bool(res is not None and all(r.successful for r in res.results))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        with contextlib.suppress(Exception):
            self.executor.shutdown(timeout_sec=0.5)
            self.node.destroy_node()
        with contextlib.suppress(Exception):
            self._rclpy.shutdown(context=self.context)


def _no_signals() -> Any:
    from rclpy.signals import SignalHandlerOptions

    return SignalHandlerOptions.NO


@contextlib.contextmanager
def running(graph: Graph, ready_timeout: float = 60.0) -> Iterator[Graph]:
    """``with running(Graph(...)) as g:`` start and wait until ready; stop on exit."""
    try:
        graph.start()
        graph.wait_ready(ready_timeout)
        yield graph
    finally:
        graph.stop()
