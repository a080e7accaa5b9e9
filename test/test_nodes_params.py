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
    ("plant", ["-p", "dt:=5.0"], "dt: must be in (0, 0.1], got 5.0"),
    ("plant", ["-p", "dt:=0.0"], "dt: must be in (0, 0.1], got 0.0"),
    ("plant", ["-p", "role:=boss"], "role: must be one of master, slave"),
    ("plant", ["-p", "vehicle.inertia:=[1.0,2.0]"], "vehicle.inertia: must have 5 elements, got 2"),
    ("plant", ["-p", "initial_eta:=[0.0,0.0,0.0,1.55,0.0]"], "initial_eta"),
    ("plant", ["-p", "vehicle.buoyancy:=1.0"], "vehicle.buoyancy: must equal vehicle.weight"),
    ("plant", ["-p", "vehicle.mass:=-185.0"], "vehicle.mass: must be > 0, got -185.0"),
    (
        "controller",
        ["-p", "osm_adp.rho_inf:=[5.0,5.0,5.0,5.0,5.0]"],
        "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0]",
    ),
    ("controller", ["-p", "osm_adp.K:=[1,1,1,1,1]"], "osm_adp.K: must be a list of doubles"),
    ("controller", ["-p", "osm_adp.k1:=-1.0"], "osm_adp.k1: must be in [0, 1e+06], got -1.0"),
    ("controller", ["-p", "osm_adp.k1:=fast"], "osm_adp.k1: must be a number, got 'fast'"),
    ("controller", ["-p", "osm_adp.gamma:=[10.0,10.0,0.0,5.0,5.0]"],
     "osm_adp.gamma[2]: must be > 0, got 0.0"),
    ("controller", ["-p", "controller:=mpc"], "controller: must be one of osm_adp, adp, osm_adp_sampled"),
    ("controller", ["-p", "smc.boundary_layer:=[0.0,1.0,1.0,1.0,1.0]"],
     "smc.boundary_layer[0]: must be in (0, 1e+06], got 0.0"),
    ("monitor", ["-p", "envelope_warn:=2.0"], "envelope_warn: must be in [0, 1]"),
    ("monitor", ["-p", "osm_adp.rho_inf:=[5.0,5.0,5.0,5.0,5.0]"],
     "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0]"),
    ("clock", ["-p", "mode:=fast"], "mode: must be one of lockstep, realtime"),
    ("clock", ["-p", "rtf:=0.0"], "rtf: must be in [0.01, 1000]"),
]


@pytest.mark.graph  # each case starts the node's rclpy process on a leased domain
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
    assert doc["use_sim_time"] is False  # ROS default: a node started alone runs on wall time
    ctrl = yaml.safe_load((ROOT / "config" / "controller.yaml").read_text())["/**"]["ros__parameters"]
    assert ctrl["osm_adp"]["rho_inf"] == [0.2] * 5 and ctrl["osm_adp"]["rho0"] == [3.0] * 5
    assert ctrl["master"]["inertia"][0] == 31.43  # Table 2


def test_every_parameter_has_a_descriptor_with_units_and_its_constraint() -> None:
    sc = Scenario()
    for node in P.NODES:
        for role in ("master", "slave"):
            for s in P.node_specs(sc, node, role):
                d = s.descriptor()
                assert d.description and d.read_only == s.read_only, s.name
                assert d.additional_constraints == s.param.constraint(), s.name
                if s.param.kind in ("float", "int", "vector"):
                    assert d.description.endswith(f"({s.param.unit})") and s.param.unit, s.name
                bounded = s.param.lo is not None or s.param.hi is not None
                ranges = list(d.floating_point_range) + list(d.integer_range)
                # A ROS range only where rclpy's own check can never be the one that answers at runtime.
                assert bool(ranges) == (bounded and s.read_only and s.param.kind in ("float", "int")), s.name
    plant = {s.name: s for s in P.plant_specs(sc, "slave")}
    assert all(plant[n].read_only for n in ("vehicle.mass", "vehicle.inertia", "dt", "initial_eta"))
    ctrl = {s.name: s for s in P.controller_specs(sc)}
    assert not ctrl["osm_adp.rho_inf"].read_only and not ctrl["osm_adp.k1"].read_only
    assert ctrl["slave.mass"].read_only and ctrl["osm_adp.W0"].read_only
    assert all(s.read_only for s in P.monitor_specs(sc))  # the monitor applies nothing at runtime


def test_one_declaration_gives_every_boundary_the_same_message(tmp_path: Path) -> None:
    """The scenario's ``osm_adp.k1`` and the controller's: one Param, one message for one mistake."""
    from auv_sync_ros.config import load_scenario
    from auv_sync_ros.errors import ConfigError

    ctrl = {s.name: s for s in P.controller_specs(Scenario())}
    messages = []
    for attempt in (
        lambda: load_scenario(None, ["osm_adp.k1=-1.0"]),
        lambda: ctrl["osm_adp.k1"].check(-1.0),
        lambda: P.controller_config({**P.scenario_values(Scenario(), "controller"), "osm_adp.k1": -1.0}),
    ):
        with pytest.raises(ConfigError) as info:
            attempt()
        messages.append(str(info.value))
    assert messages == ["osm_adp.k1: must be in [0, 1e+06], got -1.0"] * 3


def test_generated_files_are_current() -> None:
    """``python -m auv_sync_ros.ros.params --check`` (config/*.yaml and docs/parameters.md)."""
    assert P.main(["--root", str(ROOT), "--check"]) == 0, "run: python -m auv_sync_ros.ros.params"
    doc = (ROOT / "docs" / "parameters.md").read_text()
    for path in ("osm_adp.k1", "master.eta0", "vehicle.mass", "lockstep_publish_every"):
        assert f"`{path}`" in doc, path


def test_plant_frame_ids_are_parameters_with_per_role_defaults() -> None:
    for role, body in (("master", "auv_m/base_link_frd"), ("slave", "auv_s/base_link_frd")):
        values = P.scenario_values(Scenario(), "plant", role=role)
        assert (values["frame_id"], values["child_frame_id"]) == ("world_ned", body)
