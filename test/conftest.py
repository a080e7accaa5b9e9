"""Shared fixtures of the graph tests: private DDS domains and one recorded lockstep graph.

Graph tests take their ROS_DOMAIN_ID from 10-39 (the range of this test set) through
:class:`auv_sync_ros.ros.dds.DomainLease`, so concurrent test runs never share a domain. The
``lockstep_run`` fixture runs the launcher once per session (20 s of sim time with the recorder and
a test tap capturing the states and commands, :class:`test.faults.tap.Tap`) and every lockstep test
reads its results:
this keeps the whole graph test set to a few wall minutes on 2 cores.
"""

from __future__ import annotations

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
