"""Shared fixtures of the test set: private DDS domains, one recorded lockstep graph, the compiled
core; and what keeps a parallel run (pytest-xdist, ``tools/test.sh``) honest (docs/testing.md).

Graph tests take their ROS_DOMAIN_ID from 10-39 (the range of this test set) through
:class:`auv_sync_ros.ros.dds.DomainLease`, so concurrent tests and test runs never share a domain.
The ``lockstep_run`` fixture runs the launcher once per session (20 s of sim time with the recorder
and a test tap capturing the states and commands, :class:`test.faults.tap.Tap`) and every lockstep
test reads its results.

Under xdist every worker has its own session, so a session- or module-scoped fixture would run once
per worker that happens to get one of its tests: :func:`pytest_collection_modifyitems` puts the tests
sharing such a fixture of this directory into one ``xdist_group`` (``--dist loadgroup`` keeps a group
on one worker), so the graph behind it runs once. A test that starts a graph without the ``graph``
marker fails (:func:`_graph_marker_guard`), so ``-m "not graph"`` never starts one.
"""

from __future__ import annotations

import inspect
import itertools
import json
import os
import tempfile
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import GraphError
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros import dds

TEST_DOMAINS = range(10, 40)
LOCKSTEP_DURATION = 20.0
TEST_DIR = Path(__file__).resolve().parent

PER_WORKER = frozenset({"compiled_core"})
"""Shared fixtures cheap enough to set up once per xdist worker (loading compiled code from the cache):
their tests are not grouped."""


# --- parallel runs (pytest-xdist) -------------------------------------------------------------------


def _shared_fixtures(item: pytest.Item) -> list[str]:
    """Keys of the session/package/module/class-scoped fixtures of this test directory ``item`` uses."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return []
    keys = []
    for name in item.fixturenames:
        defs = info.name2fixturedefs.get(name)
        if not defs or name in PER_WORKER:
            continue
        fd = defs[-1]
        if fd.scope == "function":
            continue
        src = inspect.getsourcefile(fd.func)
        if src is None or not Path(src).resolve().is_relative_to(TEST_DIR):
            continue  # a plugin's (tmp_path_factory, ...): cheap
        if fd.scope in ("session", "package"):
            keys.append(f"{fd.scope}:{name}")
        else:  # module or class: one instance per module at most
            keys.append(f"module:{item.nodeid.split('::')[0]}:{name}")
    return keys


def _groups_file(config: pytest.Config) -> Path:
    worker = getattr(config, "workerinput", None)
    uid = worker["testrunuid"] if worker is not None else config.getoption("testrunuid")
    return Path(tempfile.gettempdir()) / f"auv_sync_ros-xdist-groups-{uid}.json"


def pytest_configure(config: pytest.Config) -> None:
    """In the xdist controller: a run id known before the workers start, so that the controller and
    the workers name the same group file (:func:`pytest_xdist_make_scheduler`)."""
    if config.pluginmanager.hasplugin("xdist") and not hasattr(config, "workerinput"):
        if config.getoption("testrunuid", None) is None:
            config.option.testrunuid = uuid.uuid4().hex


def pytest_unconfigure(config: pytest.Config) -> None:
    if config.pluginmanager.hasplugin("xdist") and not hasattr(config, "workerinput"):
        _groups_file(config).unlink(missing_ok=True)


SERIAL = (
    "test_graph_realtime.py", "test_faults_stale.py", "test_faults_process.py", "test_faults_inputs.py",
    "test_signals_background.py", "test_recorder_graph.py", "test_ctl_graph.py", "test_thrusters_nodes.py",
    "test_navigation_faults.py", "test_replay_graph.py", "test_interop_standalone.py",
    "test_interop_namespaces.py",
    "test_thrusters_graph.py::test_realtime_graph_with_the_allocator",
    "test_navigation_realtime.py",
    # Its kick is 0.3 s of wall time racing the controller's own 100 Hz commands on the same topic:
    # beside the other graph worker it once pushed |s|/rho only to 0.91 (fresh clone, 2026-12-24).
    "test_faults_envelope.py::test_disturbance_kick_beyond_the_envelope_stays_bounded_and_is_diagnosed",
    "test_campaign.py::test_ctrl_c_stops_cleanly_and_the_same_command_completes",
    "test_campaign.py::test_a_killed_worker_has_its_chunk_rerun",
    "test_cli_engine.py::test_warm_up_marks_the_cache_warm",
    # Best-effort frames to a WebSocket client: the mission's last ones must reach it before the
    # graph stops, which a loaded machine delays (its share of them is a bench figure).
    "test_foxglove_graph.py::test_a_lockstep_mission_with_the_live_view_runs_to_the_end",
)
"""Tests bound to wall time (realtime graphs, stop and watchdog deadlines, a bench run in a timeout,
a campaign's Ctrl-C): marked ``serial``, so ``tools/test.sh`` runs them alone after the graph
phase. Each of them failed in a 4-worker run of the whole suite on 2 cores and passes alone
(docs/testing.md); prefixes of node ids below ``test/``."""

NOT_SERIAL = (
    # A lockstep graph checked by exact values after the run, and two domain leases: neither is
    # bound to wall time. (The two-graph tests of test_faults_process and ctl walking a lone
    # controller's lifecycle are not either, but they start 6-14 processes: beside the other
    # worker they took 2.2-4.3x their time alone, more than the serial phase saves; they stay.)
    "test_faults_process.py::test_launchers_picking_domains_at_once_get_different_ones",
    "test_interop_namespaces.py::test_enu_flu_graph_equals_ned",
    # Bad input at startup: the node or command exits 2 before it publishes or waits for anything.
    "test_ctl_graph.py::test_bad_ctl_input_is_one_line_and_exit_2",
    "test_thrusters_nodes.py::test_bad_layout_or_failure_exits_2_with_one_line",
    "test_replay_graph.py::test_replay_bad_input_exits_2",
    "test_recorder_graph.py::test_bad_parameters_exit_2_with_one_line",
    "test_recorder_graph.py::test_existing_bag_path_exits_2",
    "test_recorder_graph.py::test_custom_data_entries_must_be_key_value",
)
"""Tests of a :data:`SERIAL` file that are not bound to wall time: they run in the graph phase
(prefixes of node ids below ``test/``, as in :data:`SERIAL`). A new test of a SERIAL file is serial
until it is listed here."""


def _mark_serial(items: list[pytest.Item]) -> None:
    for item in items:
        nodeid = item.nodeid.split("/", 1)[-1]
        if nodeid.startswith(SERIAL) and not nodeid.startswith(NOT_SERIAL):
            item.add_marker(pytest.mark.serial)


@pytest.hookimpl(tryfirst=True)  # before ``-m`` selects: it must see the ``serial`` marks
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the :data:`SERIAL` tests ``serial``; put the tests that share an expensive fixture into
    one ``xdist_group`` (connected components: two fixtures used by one test land in the same
    group); explicit ``xdist_group`` markers stay.

    xdist 3.8 passes a group to its scheduler as a ``@group`` suffix of ``item._nodeid``, which
    pytest 9 no longer reads: the first worker writes ``{nodeid: group}`` to a file instead, and
    :func:`pytest_xdist_make_scheduler` schedules by it, with the nodeids of the ``slow`` tests."""
    _mark_serial(items)
    # The serial tests that load the compiled core last: on a cold cache the tests without a graph,
    # run beside them (tools/test.sh), compile it meanwhile under the cache's lock.
    items.sort(key=lambda it: it.get_closest_marker("serial") is not None
               and "compiled_core" in getattr(it, "fixturenames", ()))  # fmt: skip
    parent: dict[str, str] = {}

    def find(k: str) -> str:
        while parent.setdefault(k, k) != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    per_item = []
    for item in items:
        keys = _shared_fixtures(item)
        per_item.append(keys)
        for a, b in itertools.pairwise(keys):
            parent[find(a)] = find(b)
    groups: dict[str, str] = {}
    slow = [item.nodeid for item in items if item.get_closest_marker("slow") is not None]
    for item, keys in zip(items, per_item, strict=True):
        if keys and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(find(keys[0]).replace(":", "-")))
        mark = item.get_closest_marker("xdist_group")
        if mark is not None:
            name = mark.args[0] if mark.args else mark.kwargs.get("name", "default")
            groups[item.nodeid] = f"group:{name}"
    worker = getattr(config, "workerinput", None)
    if worker is not None and worker.get("workerid") == "gw0" and config.getvalue("loadgroup"):
        path = _groups_file(config)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"groups": groups, "slow": slow}))
        os.replace(tmp, path)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """``--dist loadgroup``: xdist's scope scheduling over the groups the workers wrote (a test of no
    group is a unit of its own, as under ``--dist load``), the units holding a ``slow`` test first.

    xdist hands out the largest groups first, then single tests in collection order, so a long
    test of its own (the quick bench: a third of the graph phase) could start last and leave the
    other worker idle at the end; started first, the short units fill in around it."""
    if config.getvalue("dist") != "loadgroup":
        return None
    from xdist.scheduler import LoadScopeScheduling

    path = _groups_file(config)

    class _FixtureGroups(LoadScopeScheduling):  # type: ignore[misc]
        _groups: dict[str, str] | None = None
        _slow: frozenset[str] = frozenset()
        _ordered = False

        def _split_scope(self, nodeid: str) -> str:
            if self._groups is None:
                try:
                    data = json.loads(path.read_text())
                    self._groups, self._slow = data["groups"], frozenset(data["slow"])
                except (OSError, ValueError, KeyError, TypeError):
                    self._groups = {}
            return self._groups.get(nodeid, nodeid)

        def _assign_work_unit(self, node: Any) -> None:
            if not self._ordered:  # the queue is complete at the first assignment
                self._ordered = True
                units = sorted(self.workqueue.items(), key=lambda u: not self._slow.intersection(u[1]))
                self.workqueue.clear()
                self.workqueue.update(units)
            super()._assign_work_unit(node)

    return _FixtureGroups(config, log)


@pytest.fixture(autouse=True)
def _graph_marker_guard(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail a test that leases a ROS domain (every graph the launcher or a test starts does) without
    the ``graph`` marker: the fast tier ``-m "not graph and not slow"`` must never start a graph."""
    if request.node.get_closest_marker("graph") is not None:
        return
    nodeid = request.node.nodeid

    def refuse(*_: object, **__: object) -> None:
        pytest.fail(f"{nodeid} leases a ROS domain (starts a graph) but is not marked @pytest.mark.graph",
                    pytrace=False)

    monkeypatch.setattr(dds.DomainLease, "_try_lock", staticmethod(refuse))


@pytest.fixture(scope="session")
def compiled_core() -> float:
    """The compiled mission core loaded in this process; the wall seconds it took.

    :func:`auv_sync_ros.core.fast.warm_up` compiles under the cache's lock, so parallel workers (and
    other runs on this machine) compile once per source version: the others wait, then load (~2 s).
    """
    from auv_sync_ros.core import fast

    return fast.warm_up()


def lease_test_domain() -> dds.DomainLease:
    """A free domain of :data:`TEST_DOMAINS` (held until released)."""
    return dds.DomainLease(candidates=TEST_DOMAINS)


@pytest.fixture
def domain() -> Iterator[int]:
    """A private ROS_DOMAIN_ID for one test; the graph under test is started in it."""
    lease = lease_test_domain()
    try:
        yield lease.domain_id
    finally:
        lease.release()


@pytest.fixture
def ros_env(domain: int) -> dict[str, str]:
    """The loopback-only environment of the test's domain (for processes a test starts itself)."""
    return dds.graph_env(domain)


@dataclass
class GraphRun:
    """What one finished graph run left behind."""

    scenario: Scenario
    graph: Any
    wall: float
    startup: float
    bag: Path | None
    error: str | None
    captured: dict[str, list[tuple[int, bytes]]]
    """What the test tap captured: ``{topic: [(monotonic ns, serialized bytes)]}``."""


def run_lockstep(sc: Scenario, capture: tuple[str, ...], bag: Path | None = None) -> GraphRun:
    """Run ``sc`` through the lockstep graph in a leased domain, the test tap capturing ``capture``
    (and counted among the graph's observers, so nothing is published before it listens).

    ``error`` is the launcher's GraphError, or the nodes that exited non-zero; None if all went well.
    """
    from auv_sync_ros.launch import Graph
    from test.faults.tap import Tap

    lease = lease_test_domain()
    tap = Tap(lease.domain_id, capture=capture)
    graph = Graph(sc, mode="lockstep", record_dir=bag, domain_id=lease.domain_id, observers=tap.observers)
    error = None
    wall = startup = 0.0
    try:
        graph.start()
        startup = graph.wait_ready(90.0)
        wall = graph.wait(300.0)
    except GraphError as exc:
        error = str(exc)
    finally:
        graph.stop()
        tap.close()
        lease.release()
    bad = {n: rc for n, rc in graph.exit_codes.items() if rc != 0}
    if bad and error is None:
        error = f"exit codes {bad}; logs in {graph.work_dir}"
    return GraphRun(sc, graph, wall, startup, bag, error, tap.captured)


def tapped_states(run: GraphRun, topic: str) -> np.ndarray:
    """The (N, 10) states ``(eta, nu)`` of the Odometry the tap captured on ``topic``, yaw unwrapped."""
    from auv_sync_ros.ros.conversions import YawUnwrapper, pose_twist_to_state

    unwrap = YawUnwrapper()
    rows = [pose_twist_to_state(*cdr.decode_odometry(d)[1:], unwrap) for _, d in run.captured[topic]]
    return np.array(rows)


@pytest.fixture(scope="session")
def lockstep_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[GraphRun]:
    """The default scenario, 20 s, lockstep, recorded, with the states and commands captured."""
    sc = replace(Scenario(), duration=LOCKSTEP_DURATION)
    capture = (T.ODOM_MASTER, T.ODOM_SLAVE, T.WRENCH_CMD, T.CONTROLLER_STATUS)
    yield run_lockstep(sc, capture, tmp_path_factory.mktemp("lockstep") / "bag")
