"""The launcher: the whole ROS 2 graph as OS processes, importable as :class:`Graph`.

::

    with Graph(scenario, controller="osm_adp", mode="lockstep", record_dir=out / "bag") as g:
        g.wait_ready()      # every node reported its endpoints matched; the clock is unpaused
        g.wait()            # until the clock has published the last step (or a node died)
    g.exit_codes, g.stats   # per node

Every node runs as its own process (:mod:`auv_sync_ros.launch.process`) with a generated ROS 2
parameters file, in a private DDS domain restricted to loopback (:mod:`auv_sync_ros.ros.dds`).
A run's parameter files, node logs and ROS logs go into a directory of its own
(:attr:`Graph.work_dir`: ``<bag>.launch/`` beside the bag, numbered if taken, or a new temporary
directory), so runs side by side never share a file.

Order: every node is started at once, the clock paused. Each node prints its readiness line when
every one of its writers has matched the readers the topic table names, and every reader the
writers (the recorder included: :class:`auv_sync_ros.ros.runtime.Readiness`); once all have, the
clock is unpaused through its ``paused`` parameter, so the bag holds every message from t_0.
Stop: SIGINT to every node but the recorder, escalating to SIGTERM and SIGKILL after a timeout;
the recorder last, so it can drain and close the bag. A node that exits early (or with a non-zero
code) is noticed within 0.1 s: the rest get the abort signal instead (no waiting for the dead
node's acknowledgements), the recorder closes the bag, and :class:`~auv_sync_ros.errors.GraphError`
names the node.
"""

from __future__ import annotations

import contextlib
import math
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from auv_sync_ros.config import layout_file
from auv_sync_ros.core import CONTROLLERS, Scenario
from auv_sync_ros.core.link import needs_channel
from auv_sync_ros.core.metrics import docking_criterion
from auv_sync_ros.errors import ConfigError, GraphError
from auv_sync_ros.interface import topics as T
from auv_sync_ros.launch import probe as readiness
from auv_sync_ros.launch.probe import LauncherNode
from auv_sync_ros.launch.process import (
    ABORT_EXIT_TIMEOUT_S,
    ABORT_TIMEOUT_S,
    REALTIME_PRIORITY,
    RECORDER_STOP_TIMEOUT_S,
    STOP_TIMEOUT_S,
    NodeProcess,
    node_priority,
    reap,
    terminate,
)
from auv_sync_ros.ros import dds, protocol
from auv_sync_ros.ros import params as P
from auv_sync_ros.ros.qos import graph_overrides

MODES = ("lockstep", "realtime")
POLL_S = 0.05
"""How often the launcher looks at its processes (s): a dead node is noticed within this."""
STALL_TIMEOUT_S = 30.0
RUN_DIR_SUFFIX = ".launch"


def navigation_topics(sc: Scenario) -> set[str]:
    """The navigation topics a graph of ``sc`` has: each enabled sensor's, the estimators' outputs."""
    out: set[str] = set()
    for role in ("master", "slave"):
        vs = getattr(sc.sensors, role)
        if vs.on:
            out.add(T.SENSOR_SAMPLE[role])
        for on, topics in ((vs.imu.enabled, (T.IMU,)), (vs.dvl.enabled, (T.DVL,)),
                           (vs.depth.enabled, (T.DEPTH, T.PRESSURE)),
                           (vs.usbl.enabled, (T.USBL,))):  # fmt: skip
            out.update(t[role] for t in topics if on)
        if sc.navigation.on:
            out.add(T.FILTERED[role])
    if sc.sensors.slave.relative.enabled:
        out.add(T.USBL_RELATIVE)
    return out


def graph_topics(sc: Scenario) -> list[str]:
    """The table's topics a graph of ``sc`` has (what its recorder records): every topic but the
    navigation topics of sensors and estimators that are off."""
    nav = navigation_topics(sc)
    return [t for t in T.TOPICS if t not in T.NAV_TOPICS or t in nav]


def estimator_remaps(roles: tuple[str, ...]) -> tuple[str, ...]:
    """``--ros-args`` remaps of a node's odometry inputs of ``roles`` to the estimators' outputs."""
    odom = {"master": T.ODOM_MASTER, "slave": T.ODOM_SLAVE}
    return tuple(a for r in roles for a in ("-r", f"{T.rel(odom[r])}:={T.rel(T.FILTERED[r])}"))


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


def run_dir_for(record_dir: Path) -> Path:
    """Create and return the run directory of a launch recording to ``record_dir``.

    ``<bag>.launch`` beside the bag; if a directory of that name exists (an earlier run's), the
    first free ``<bag>.launch.<n>``. ``mkdir`` is atomic, so two launches never get the same one.
    """
    base = record_dir.with_name(record_dir.name + RUN_DIR_SUFFIX)
    for i in range(1000):
        candidate = base if i == 0 else base.with_name(f"{base.name}.{i}")
        try:
            candidate.mkdir(parents=True)
        except FileExistsError:
            continue
        return candidate
    raise ConfigError("--record", f"no free run directory {base}[.N] beside the bag")


def _claim(work_dir: Path) -> None:
    """Make ``work_dir`` the run's own: refuse one that holds another launch's files."""
    work_dir.mkdir(parents=True, exist_ok=True)
    for sub in ("params", "logs"):
        try:
            (work_dir / sub).mkdir()
        except FileExistsError:
            raise ConfigError(
                "--work-dir", f"{work_dir} already holds a launch's {sub}/ (each run needs its own directory)"
            ) from None


class Graph:
    """The ROS 2 graph of one mission (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, optional
        The scenario (default: the paper's); ``duration`` overrides its length.
    controller : str
        One of ``core.CONTROLLERS``.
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
        The run directory: parameter files (``params/``), node logs (``logs/``), ROS logs. Default:
        ``<record_dir>.launch`` (see :func:`run_dir_for`), or a new temporary directory without a
        recorder. A given one must not hold another launch's ``params/`` or ``logs/``.
    node_params : dict, optional
        Extra parameters per node name, e.g. ``{"controller": {"state_timeout": 0.1}}``.
    progress : callable, optional
        Called with a :class:`Progress` about once per wall second while :meth:`wait` runs.
    rt_priority : int, optional
        If > 0, nodes run under ``SCHED_RR`` at this priority (1-99; needs CAP_SYS_NICE, else they
        run at normal priority: :attr:`NodeProcess.scheduling` tells which). Default
        :data:`~auv_sync_ros.launch.process.REALTIME_PRIORITY`; 0 turns it off. Which nodes get
        which priority: :func:`~auv_sync_ros.launch.process.node_priority`.
    namespace : str
        ROS namespace of the whole graph (``team_a`` or ``/team_a``; default none): every node runs
        with ``-r __ns:=/team_a``, its topics are ``/team_a/...``, and ``/clock`` is remapped to
        ``/team_a/clock`` (:func:`auv_sync_ros.interface.topics.clock_remap`), so several graphs
        share a domain without cross-talk.
    observers : dict, optional
        Readers outside the graph (a test's tap) the writers must have matched before the clock
        starts: ``{topic: count}`` (:data:`~auv_sync_ros.ros.protocol.GRAPH_OBSERVERS_VAR`).
    markers : bool
        Run the markers node (the 3-D view on ``/sync/markers``; a leaf, off the loop).
    foxglove : int, optional
        Run the foxglove node, the live view on this TCP port (127.0.0.1 unless ``network``).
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
        rt_priority: int | None = None,
        namespace: str = "",
        observers: dict[str, int] | None = None,
        markers: bool = True,
        foxglove: int | None = None,
    ) -> None:
        sc = scenario if scenario is not None else Scenario()
        if duration is not None:
            try:
                sc = replace(sc, duration=float(duration))
            except ConfigError as exc:
                raise ConfigError("--duration", exc.constraint) from None
        if controller not in CONTROLLERS:
            raise ConfigError("--controller", f"must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
        if mode not in MODES:
            raise ConfigError("--mode", f"must be lockstep or realtime, got {mode!r}")
        if sc.sensors.slave.relative.enabled and not sc.sensors.master.on:
            # AUV-M's plant publishes its ground truth (what the fix is of) only with a sensor on.
            raise ConfigError("sensors.slave.relative.enabled", "needs a sensor of AUV-M enabled in the "
                              "graph (sensors.master.*): AUV-M's plant then publishes the ground truth the "
                              "fix is of")
        if not (math.isfinite(rtf) and 0.01 <= rtf <= 1000.0):
            raise ConfigError("--rtf", f"must be in [0.01, 1000], got {rtf}")
        if rt_priority is None:
            rt_priority = REALTIME_PRIORITY
        if not 0 <= int(rt_priority) <= 99:
            raise ConfigError("--rt-priority", f"must be in [0, 99], got {rt_priority}")
        try:
            self.namespace = T.check_namespace(namespace)
        except ValueError as exc:
            raise ConfigError("--namespace", str(exc)) from None
        self.observers = dict(observers or {})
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
        self.node_params = node_params or {}
        self.progress_cb = progress
        self.rt_priority = int(rt_priority)
        self.markers = markers
        if foxglove is not None and not 0 <= int(foxglove) <= 65535:
            raise ConfigError("--foxglove", f"must be a TCP port in [0, 65535], got {foxglove}")
        self.foxglove = None if foxglove is None else int(foxglove)
        # Last of the checks: the run directory is created here.
        if work_dir is not None:
            self.work_dir = Path(work_dir)
            _claim(self.work_dir)
        else:
            if self.record_dir is not None:
                self.work_dir = run_dir_for(self.record_dir)
            else:
                self.work_dir = Path(tempfile.mkdtemp(prefix="auv_sync_graph-"))
            _claim(self.work_dir)
        self.progress = Progress()
        self.nodes: dict[str, NodeProcess] = {}
        self.env: dict[str, str] = {}
        self._launcher: LauncherNode | None = None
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
    def unpaused_at(self) -> float:
        """``time.monotonic()`` when the clock was unpaused (0 before)."""
        return self._t_run

    @property
    def log_dir(self) -> Path:
        """Where the node logs go."""
        return self.work_dir / "logs"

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
        # Lockstep: every subscription the table names RELIABLE (zero loss). Realtime: the nodes' own
        # best-effort default, which matches any outside publisher, sensor-data ones too (ros/qos.py).
        qos_overrides = graph_overrides(name, self.namespace or "/", self.mode == "lockstep",
                                        graph=self._members)  # fmt: skip
        values = {**values, **qos_overrides, **self.node_params.get(name, {})}
        path = self.work_dir / "params" / f"{name}.yaml"
        path.write_text(yaml.safe_dump(P.params_document(values, use_sim_time=sim_time), sort_keys=False))
        return path

    def _plan(self) -> None:
        sc = self.scenario
        # Who will be in the graph decides which subscriptions each node has (the link node takes
        # AUV-M's odometry in the controller's place), so the overrides are written for that graph.
        self._members = {"clock", "auv_m_plant", "auv_s_plant", "controller", "monitor",
                         *((T.LINK,) if needs_channel(sc) else ()), *(("markers",) if self.markers else ()),
                         *((T.ALLOCATOR,) if sc.thrusters.on else ()),
                         *((T.RECORDER,) if self.record_dir is not None else ()),
                         *(("foxglove",) if self.foxglove is not None else ()),
                         *(T.ESTIMATORS.values() if sc.navigation.on else ()),
                         *((T.RELATIVE_FIX,) if sc.sensors.slave.relative.enabled else ())}  # fmt: skip

        def add(name: str, module: str, values: dict[str, Any], **kw: Any) -> None:
            sim_time = kw.pop("sim_time", True)
            remap = kw.pop("remap", ())
            prio = node_priority(name, self.mode, self.rt_priority)
            params = self._write_params(name, values, sim_time=sim_time)
            log = self.log_dir / f"{name}.log"
            ns = ("-r", f"__ns:={self.namespace}", *T.clock_remap(self.namespace)) if self.namespace else ()
            self.nodes[name] = NodeProcess(name, module, params, log, rt_priority=prio,
                                           ros_args=(*ns, *remap), **kw)  # fmt: skip

        if self.record_dir is not None:
            topics = graph_topics(sc)
            # The docking criterion too (with a docking pose): the analysis computes `docked` from it.
            docking = docking_criterion(sc)
            custom = [f"controller={self.controller}", *((f"docking={docking}",) if docking else ())]
            add(T.RECORDER, "recorder", {"bag_path": str(self.record_dir), "topics": topics,
                                         "custom_data": custom}, stop_last=True)  # fmt: skip
        clock = P.scenario_values(sc, "clock")
        # A hung (not dead) node would stall lockstep forever: the clock gives up after 30 s without
        # a step and names what it waits for, and the launcher reports it like a dead node.
        clock.update(mode=self.mode, rtf=self.rtf, paused=True, duration=sc.duration, dt=sc.dt,
                     stall_timeout=STALL_TIMEOUT_S)  # fmt: skip
        add("clock", "clock", clock, ends_run=True, sim_time=False)
        # A thruster layout: the nodes read its file (a library name resolved here, config.py).
        layout = {"thrusters.layout": str(layout_file(sc.thrusters.layout).resolve())} if sc.thrusters.on \
            else {}  # fmt: skip
        for role, name in (("master", "auv_m_plant"), ("slave", "auv_s_plant")):
            v = P.scenario_values(sc, "plant", role=role)
            v["time_mode"] = self.mode
            add(name, "plant", {**v, **layout} if role == "slave" else v)
        ctrl = P.scenario_values(sc, "controller")
        ctrl["controller"] = self.controller
        if self.mode == "realtime":  # the command on the samples' phase (ros/pacing.py), within a period
            ctrl.update(rtf=self.rtf, command_hold=min(P.COMMAND_HOLD_S, 0.25 * sc.dt / self.rtf))
        # With the estimators (docs/navigation.md) the controller, and the link, read their odometry.
        nav = sc.navigation.on
        add("controller", "controller", ctrl, remap=estimator_remaps(("master", "slave")) if nav else ())
        if needs_channel(sc):  # AUV-M reaches the controller over the link node (core/link.py)
            add(T.LINK, "link", P.scenario_values(sc, "link"),
                remap=estimator_remaps(("master",)) if nav else ())
        if nav:
            for role, name in T.ESTIMATORS.items():
                est = P.scenario_values(sc, "estimator", role=role)
                est["time_mode"] = self.mode
                add(name, "estimator", est)
        if sc.thrusters.on:  # controller -> allocator -> slave plant (core/actuation)
            add(T.ALLOCATOR, "allocator", {**P.scenario_values(sc, "allocator"), **layout})
        add("monitor", "monitor", P.scenario_values(sc, "monitor"))
        if self.markers:  # the 3-D view: a leaf reader of both odometries
            add("markers", "markers", P.scenario_values(sc, "markers"))
        if self.foxglove is not None:  # the live view: a leaf reader of every topic
            host = "0.0.0.0" if self.network else "127.0.0.1"  # --network: the opt-in beyond loopback
            add("foxglove", "foxglove", {"port": self.foxglove, "host": host})
        nodes = self._members - {T.RELATIVE_FIX}
        assert set(self.nodes) == nodes, (sorted(self.nodes), sorted(nodes))

    # -- lifecycle -----------------------------------------------------------------------------

    def start(self) -> Graph:
        """Take a domain, write the parameter files, start every node (the clock paused)."""
        self._lease = dds.DomainLease(self._requested_domain)
        self.env = dds.graph_env(self._lease.domain_id, network=self.network)
        self.env["ROS_LOG_DIR"] = str(self.work_dir / "ros_log")
        self._plan()
        # What each node's readiness check needs: who else is in the graph, and the mode.
        # (and its features that are not nodes: the relative fix, topics.RELATIVE_FIX)
        self.env[protocol.GRAPH_NODES_VAR] = " ".join(sorted(self._members))
        self.env[protocol.GRAPH_MODE_VAR] = self.mode
        if self.observers:
            self.env[protocol.GRAPH_OBSERVERS_VAR] = protocol.observers_text(self.observers)
        self._t_start = time.monotonic()
        self._launcher = LauncherNode(self.env, self._lease.domain_id, self._on_diagnostics,
                                      namespace=self.namespace or "/")  # fmt: skip
        # The recorder first: it is the slowest to start (it imports the bag writer).
        for n in sorted(self.nodes.values(), key=lambda n: not n.stop_last):
            n.spawn(self.env)
        return self

    def _check_alive(self, allow_end: bool = False) -> None:
        for n in self.nodes.values():
            if n.proc is None:
                continue
            rc = n.proc.poll()
            if rc is None or (allow_end and n.ends_run and rc == 0):
                continue
            self.failed = n.name
            self.stop(abort=True)
            words = n.last_words()
            detail = f": {words}" if words else ""
            raise GraphError(f"node {n.name} died (exit code {rc}){detail}; log: {n.log_file}")

    def _until(self, cond: Callable[[], bool], timeout: float, what: Callable[[], str]) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            self._check_alive()
            if time.monotonic() > deadline:
                self.stop()
                raise GraphError(f"{what()} within {timeout:.0f} s (logs: {self.log_dir})")
            time.sleep(POLL_S)

    def wait_ready(self, timeout: float = 60.0) -> float:
        """Wait until every node has reported its endpoints matched, then unpause the clock.

        Returns the start-up time (s, wall) from :meth:`start`.
        """
        assert self._launcher is not None
        nodes = list(self.nodes.values())
        self._until(lambda: readiness.all_ready(nodes), timeout,
                    lambda: f"the graph did not connect ({', '.join(readiness.not_ready(nodes))} not ready)")
        self.topic_types = self._launcher.topic_types()
        clock = self.nodes["clock"]
        ended = lambda: clock.proc is not None and clock.proc.poll() is not None  # noqa: E731
        if not self._launcher.set_paused(False, timeout=max(5.0, timeout / 2), give_up=ended):
            if clock.proc is not None and clock.proc.poll() == 0:
                # A short mission can run to its end, and the clock exit, before its answer to
                # the unpause reaches us: it was unpaused (measured once: 3 s lockstep, loaded CI).
                self._t_run = time.monotonic()
                return self._t_run - self._t_start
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

    def stop(self, abort: bool = False) -> dict[str, int | None]:
        """Stop every node, the recorder last; return the exit codes.

        ``abort`` (a node died): the survivors get the abort signal, so none waits for the dead
        node's acknowledgements, then the recorder closes the bag as in a normal stop.
        """
        if self._stopped:
            return self.exit_codes
        self._stopped = True
        first = [n for n in self.nodes.values() if not n.stop_last]
        last = [n for n in self.nodes.values() if n.stop_last]
        # The recorder may start its drain once the others have printed their stats line: their
        # writers are flushed by then (every sample acknowledged, or the abort budget spent), and
        # nothing they still do (destroying the node, exiting) reaches the bag.
        terminate(first, ABORT_TIMEOUT_S if abort else STOP_TIMEOUT_S, abort=abort,
                  until=lambda n: n.stats() is not None)  # fmt: skip
        terminate(last, RECORDER_STOP_TIMEOUT_S)
        reap(first + last, ABORT_EXIT_TIMEOUT_S if abort else STOP_TIMEOUT_S)
        if self._launcher is not None:
            self._launcher.close()
            self._launcher = None
        if self._lease is not None:
            self._lease.release()
        for n in self.nodes.values():
            if n.proc is not None:
                n.returncode = n.proc.returncode
        return self.exit_codes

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

    # -- progress ------------------------------------------------------------------------------

    def _on_diagnostics(self, statuses: list[tuple[str, int, str, dict[str, str]]]) -> None:
        for name, level, message, values in statuses:
            self.progress.diagnostics[name] = (level, message)
            if name.endswith(": sync"):
                with contextlib.suppress(KeyError, ValueError):
                    self.progress.sim_time = float(values["t"])
                    self.progress.e1_norm = float(values["e1_norm"])


@contextlib.contextmanager
def running(graph: Graph, ready_timeout: float = 60.0) -> Iterator[Graph]:
    """``with running(Graph(...)) as g:`` start and wait until ready; stop on exit."""
    try:
        graph.start()
        graph.wait_ready(ready_timeout)
        yield graph
    finally:
        graph.stop()
