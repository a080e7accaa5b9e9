"""What a node process pays to start (issue 24): every graph starts several, and most missions of
the suite are short, so their start-up is most of a graph's CPU.

No rclpy context is created here: the node modules are imported in a fresh interpreter, and the
controller's parameter callback is called on a stand-in for its node.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
from types import SimpleNamespace
from typing import Any

import pytest
from rclpy.parameter import Parameter

from auv_sync_ros import core
from auv_sync_ros.core import Scenario
from auv_sync_ros.ros import dds
from auv_sync_ros.ros import params as P

NODES = ("allocator", "clock", "controller", "estimator", "foxglove", "link", "markers", "monitor",
         "plant", "recorder", "replay")  # fmt: skip

HEAVY = ("scipy", "matplotlib", "numba", "llvmlite", "pyarrow", "pandas", "dask", "rosbags",
         "auv_sync_ros.core.sim", "auv_sync_ros.core.metrics", "auv_sync_ros.core.fast",
         "auv_sync_ros.core.navigation.loop", "auv_sync_ros.analysis", "auv_sync_ros.campaign")  # fmt: skip
"""Nothing a node runs: the offline mission, its metrics and the compiled core, the analysis stack."""


def test_the_node_modules_list_is_complete() -> None:
    from pathlib import Path

    here = Path(core.__file__).parents[1] / "nodes"
    assert sorted(p.stem for p in here.glob("*.py") if p.stem != "__init__") == sorted(NODES)


def test_no_node_imports_the_offline_or_analysis_stack() -> None:
    # One interpreter for all: if none of the heavy modules is loaded once every node module is,
    # no node loads one (each row: what is loaded once that node is, for the message).
    code = (
        "import importlib, sys\n"
        f"heavy = {HEAVY!r}\n"
        f"for name in {NODES!r}:\n"
        "    importlib.import_module('auv_sync_ros.nodes.' + name)\n"
        "    got = sorted(m for m in sys.modules if any(m == h or m.startswith(h + '.') for h in heavy))\n"
        "    print(name, got)\n"
        "print('auv_sync_ros.core.scenario' in sys.modules, 'mcap' in sys.modules)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       check=False)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    *rows, sanity = p.stdout.strip().splitlines()
    assert rows == [f"{name} []" for name in NODES]
    assert sanity == "True True"  # the check sees the modules the nodes do load


@pytest.mark.parametrize("name", core.__all__)
def test_every_core_export_is_the_defining_modules_object(name: str) -> None:
    value = getattr(core, name)
    module = importlib.import_module(f"auv_sync_ros.core.{core._MODULE_OF[name]}")
    assert value is getattr(module, name)


def test_core_loads_its_exports_on_first_use() -> None:
    p = subprocess.run(
        [sys.executable, "-c",
         "import sys\nfrom auv_sync_ros.core import Scenario, vehicle\n"
         "print('auv_sync_ros.core.sim' in sys.modules, vehicle.__name__)\n"
         "from auv_sync_ros.core import simulate\nprint('auv_sync_ros.core.sim' in sys.modules)\n"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["False", "auv_sync_ros.core.vehicle", "True"]


def test_an_unknown_core_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'simulator'"):
        _ = core.simulator
    assert "simulate" in dir(core)


def test_controller_does_not_rebuild_its_config_for_rclpys_own_parameters(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from auv_sync_ros.nodes import controller as C

    specs = {s.name: s for s in P.controller_specs(Scenario())}
    built: list[dict[str, Any]] = []
    real = P.controller_config

    def counting(values: dict[str, Any]) -> Any:
        built.append(values)
        return real(values)

    monkeypatch.setattr(P, "controller_config", counting)
    fake = SimpleNamespace(values={n: s.default for n, s in specs.items()}, specs=specs,
                           pending_gains=None, timeout_ns=0, last_step_ns=-1)  # fmt: skip
    # What rclpy passes for each QoS override it declares at startup, and use_sim_time.
    ros_own = [Parameter("qos_overrides./auv_s/wrench_cmd.publisher.depth", value=10),
               Parameter("use_sim_time", value=True)]  # fmt: skip
    res = C.ControllerNode._on_set(fake, ros_own)  # type: ignore[arg-type]
    assert res.successful and built == [] and fake.pending_gains is None
    # One of its own, tunable, changes: the config is rebuilt once and applied at the next step.
    res = C.ControllerNode._on_set(fake, [*ros_own, Parameter("state_timeout", value=0.2)])  # type: ignore[arg-type]
    assert res.successful, res.reason
    assert len(built) == 1 and built[0]["state_timeout"] == 0.2
    assert fake.pending_gains is not None and fake.values["state_timeout"] == 0.2
    # A refusal still comes from the schema, whatever rclpy's own parameters came with it.
    res = C.ControllerNode._on_set(fake, [*ros_own, Parameter("state_timeout", value=-1.0)])  # type: ignore[arg-type]
    assert not res.successful and res.reason.startswith("state_timeout: ")


def test_graph_processes_run_openblas_single_threaded() -> None:
    # OpenBLAS' worker threads cost each node process ~0.07 CPU-s at the numpy import (measured
    # 0.18 -> 0.11 CPU-s) and the nodes' matrices are 10 x 10 at most; a user's setting is kept.
    assert dds.graph_env(7, base={})["OPENBLAS_NUM_THREADS"] == "1"
    assert dds.graph_env(7, base={"OPENBLAS_NUM_THREADS": "4"})["OPENBLAS_NUM_THREADS"] == "4"


def test_the_roles_declared_first_are_the_specs_ones() -> None:
    # Built at import without a scenario; the node's full declaration must agree with them.
    assert P.PLANT_ROLE == P.plant_specs(Scenario(), "master")[0]
    assert P.ESTIMATOR_ROLE == P.estimator_specs(Scenario(), "master")[0]
