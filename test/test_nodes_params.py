"""Node parameters: startup validation (exit 2, one line naming the parameter), shipped params files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from auv_sync_ros.core import Scenario
from auv_sync_ros.ros import params as P

ROOT = Path(__file__).resolve().parents[1]

BAD = [
    ("plant", ["-p", "dt:=5.0"], "dt: must be in [0.0001, 0.1], got 5.0"),
    ("plant", ["-p", "role:=boss"], "role: must be one of master, slave"),
    ("plant", ["-p", "vehicle.inertia:=[1.0,2.0]"], "vehicle.inertia: must have 5 values, got 2"),
    ("plant", ["-p", "initial_eta:=[0.0,0.0,0.0,1.55,0.0]"], "initial_eta"),
    ("plant", ["-p", "vehicle.buoyancy:=1.0"], "vehicle.buoyancy"),
    (
        "controller",
        ["-p", "osm_adp.rho_inf:=[5.0,5.0,5.0,5.0,5.0]"],
        "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0]",
    ),
    ("controller", ["-p", "osm_adp.K:=[1,1,1,1,1]"], "osm_adp.K: must be a list of doubles"),
    ("controller", ["-p", "osm_adp.k1:=-1.0"], "osm_adp.k1: must be in [0, 1e+06], got -1.0"),
    ("controller", ["-p", "controller:=pid"], "controller: must be one of osm_adp, adp"),
    ("monitor", ["-p", "envelope_warn:=2.0"], "envelope_warn: must be in [0, 1]"),
    ("clock", ["-p", "mode:=fast"], "mode: must be one of lockstep, realtime"),
    ("clock", ["-p", "rtf:=0.0"], "rtf: must be in [0.01, 1000]"),
]


@pytest.mark.parametrize(("node", "args", "message"), BAD)
def test_bad_startup_parameter_exits_2_with_one_line(
    ros_env, node: str, args: list[str], message: str
) -> None:
    proc = subprocess.run(  # noqa: PLW1510 - the return code is asserted
        [sys.executable, "-m", f"auv_sync_ros.nodes.{node}", "--ros-args", *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"{node}: error: "), lines[0]
    assert message in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout


@pytest.mark.parametrize("filename", sorted(P.PARAMS_FILES))
def test_shipped_params_files_are_current(filename: str) -> None:
    shipped = (ROOT / "config" / filename).read_text()
    assert shipped == P.params_file_text(Scenario(), filename), f"regenerate config/{filename}"


def test_params_files_hold_the_paper_values() -> None:
    doc = yaml.safe_load((ROOT / "config" / "plant_slave.yaml").read_text())["/**"]["ros__parameters"]
    assert doc["role"] == "slave"
    assert doc["vehicle"]["mass"] == 185.0  # Table 1
    assert doc["use_sim_time"] is True
    ctrl = yaml.safe_load((ROOT / "config" / "controller.yaml").read_text())["/**"]["ros__parameters"]
    assert ctrl["osm_adp"]["rho_inf"] == [0.2] * 5 and ctrl["osm_adp"]["rho0"] == [3.0] * 5
    assert ctrl["master"]["inertia"][0] == 31.43  # Table 2


def test_every_parameter_has_a_descriptor_with_units_and_range() -> None:
    sc = Scenario()
    for specs in (
        P.plant_specs(sc, "master"),
        P.plant_specs(sc, "slave"),
        P.controller_specs(sc),
        P.monitor_specs(sc),
        P.clock_specs(sc),
    ):
        for s in specs:
            d = s.descriptor()
            assert d.description, s.name
            if isinstance(s.default, float) and not isinstance(s.default, bool):
                assert d.floating_point_range, f"{s.name} has no FloatingPointRange"
                assert "(" in s.description, f"{s.name}: no unit in {s.description!r}"
            if isinstance(s.default, int) and not isinstance(s.default, bool):
                assert d.integer_range, s.name
    plant = {s.name: s for s in P.plant_specs(sc, "slave")}
    assert all(plant[n].read_only for n in ("vehicle.mass", "vehicle.inertia", "dt", "initial_eta"))
    ctrl = {s.name: s for s in P.controller_specs(sc)}
    assert not ctrl["osm_adp.rho_inf"].read_only and not ctrl["osm_adp.k1"].read_only
