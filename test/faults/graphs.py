"""A live graph for a fault test: the launcher's :class:`~auv_sync_ros.launch.graph.Graph` in a
fault-test domain (80-99), with a :class:`~test.faults.injector.FaultInjector` on the same domain.

The injector is created before the graph starts and the graph's writers wait for its readers
(``observers``) before the clock starts, so it sees every message from t = 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from test.faults.domains import fault_domains
from test.faults.injector import FaultInjector, Wrench, prepare_process_env


@contextmanager
def live_graph(
    work: Path,
    *,
    scenario: Any = None,
    controller: str = "osm_adp",
    mode: str = "realtime",
    rtf: float = 1.0,
    duration: float = 10.0,
    record: bool = False,
    node_params: dict[str, dict[str, Any]] | None = None,
    publish: Iterable[str] = (),
    ready_timeout: float = 60.0,
) -> Iterator[tuple[Any, FaultInjector]]:
    """Start a graph through the launcher API and an injector; stop both on exit.

    Yields ``(graph, injector)`` once :meth:`Graph.wait_ready` returned (the clock is running).
    The bag, if ``record``, is ``work / "bag"``.
    """
    prepare_process_env()
    from auv_sync_ros.launch.graph import Graph

    with fault_domains(1) as (domain,):
        inj = FaultInjector(domain, publish=publish)
        g = Graph(
            scenario, controller, duration, mode, rtf,
            record_dir=work / "bag" if record else None, domain_id=domain,
            work_dir=work / "graph", node_params=node_params, observers=inj.observers,
        )  # fmt: skip
        try:
            g.start()
            g.wait_ready(ready_timeout)
            yield g, inj
            inj.check()
        finally:
            g.stop()
            inj.close()


def assert_commands_sane(wrenches: Sequence[Wrench], limit: Sequence[float]) -> None:
    """Every command finite, within ``limit`` per axis, torque x zero."""
    assert wrenches, "no command received"
    for w in wrenches:
        assert all(math.isfinite(v) for v in w.values), f"non-finite command {w}"
        assert all(abs(v) <= m for v, m in zip(w.values, limit, strict=True)), f"command beyond the limit {w}"
        assert w.torque_x == 0.0, w


def assert_clean_exit(graph: Any) -> None:
    """Every node of ``graph`` (stopped) exited with code 0; else name each one with its log's tail."""
    bad = {name: rc for name, rc in graph.exit_codes.items() if rc != 0}
    detail = "\n".join(f"--- {name} exited with {rc}; its log ends:\n" + "\n".join(
        graph.nodes[name].output().splitlines()[-15:]) for name, rc in bad.items())  # fmt: skip
    assert not bad, f"nodes exited non-zero: {bad}\n{detail}"
