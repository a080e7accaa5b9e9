"""Fault table row 6: a parameter out of range at startup (ROS params YAML or command line).

Every node executable is started as a real process, as ``ros2 run`` would, with one bad
parameter: it must exit with code 2 and print exactly one line on stderr that names the parameter
and what it must satisfy, and never a traceback.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from test.faults.domains import fault_domains
from test.faults.injector import dds_env

BIN = Path(sys.executable).parent
RCL_LOG = re.compile(r"^\[(ERROR|WARN)\] \[[0-9.]+\] \[rcl\]")


@pytest.fixture(scope="module")
def env() -> Iterator[dict[str, str]]:
    with fault_domains(1) as (d,):
        yield dds_env(d)


def _run(node: str, args: list[str], env: dict[str, str]) -> tuple[int, list[str]]:
    p = subprocess.run([str(BIN / "auv-sync"), "node", node, "--ros-args", *args], env=env,
                       capture_output=True, text=True, timeout=30, check=False)  # fmt: skip
    return p.returncode, [ln for ln in p.stderr.splitlines() if ln.strip()]


CMDLINE = [
    ("controller", ["-p", "osm_adp.k1:=-1.0"], "osm_adp.k1", "[0, 1e+06]"),
    ("controller", ["-p", "osm_adp.rho_inf:=[5.0, 0.2, 0.2, 0.2, 0.2]"], "osm_adp.rho_inf[0]",
     "< osm_adp.rho0[0]"),
    ("controller", ["-p", "osm_adp.gamma:=[10.0, 10.0]"], "osm_adp.gamma", "must have 5 elements, got 2"),
    ("controller", ["-p", "state_timeout:=0.0"], "state_timeout", "[0.001, 10]"),
    ("controller", ["-p", "controller:=mpc"], "controller", "osm_adp, adp, osm_adp_sampled"),
    ("plant", ["-p", "role:=slave", "-p", "vehicle.mass:=-5.0"], "vehicle.mass", "must be > 0, got -5.0"),
    ("plant", ["-p", "role:=master", "-p", "initial_eta:=[0.0, 0.0, 0.0, 1.6, 0.0]"], "initial_eta", "85"),
    ("clock", ["-p", "dt:=5.0"], "dt", "must be in (0, 0.1], got 5.0"),
    ("monitor", ["-p", "envelope_warn:=2.0"], "envelope_warn", "[0, 1]"),
]


@pytest.mark.graph
@pytest.mark.parametrize(("node", "args", "name", "constraint"), CMDLINE)
def test_bad_parameter_on_the_command_line_exits_2_with_one_line(
    env: dict[str, str], node: str, args: list[str], name: str, constraint: str
) -> None:
    rc, err = _run(node, args, env)
    assert rc == 2, (rc, err)
    assert len(err) == 1, err
    assert name in err[0] and constraint in err[0], err[0]
    assert "Traceback" not in err[0]


PARAMS_FILES = [
    ("controller", "osm_adp:\n      gamma: [1.0, 2.0]\n", "osm_adp.gamma", "must have 5 elements, got 2"),
    ("controller", "osm_adp:\n      k1: 1\n", "osm_adp.k1", "double"),
    ("controller", "osm_adp:\n      mu: [0.5, 0.5, -0.5, 0.5, 0.5]\n", "osm_adp.mu[2]", "> 0, got -0.5"),
    ("plant", "role: slave\n    wrench_limit: [0.0, 1.0, 1.0, 1.0, 1.0]\n", "wrench_limit[0]", "> 0, got 0"),
]


@pytest.mark.graph
@pytest.mark.parametrize(("node", "body", "name", "constraint"), PARAMS_FILES)
def test_bad_parameter_in_a_params_file_exits_2_with_one_line(
    tmp_path: Path, env: dict[str, str], node: str, body: str, name: str, constraint: str
) -> None:
    f = tmp_path / f"{node}.yaml"
    f.write_text("/**:\n  ros__parameters:\n    " + body)
    rc, err = _run(node, ["--params-file", str(f)], env)
    assert rc == 2, (rc, err)
    assert len(err) == 1, err
    assert name in err[0] and constraint in err[0], err[0]


@pytest.mark.graph
@pytest.mark.parametrize("node", ["controller", "plant"])
def test_unparsable_params_file_exits_2_with_one_line(tmp_path: Path, env: dict[str, str], node: str) -> None:
    """Invalid YAML in ``--params-file``: rcl refuses it inside ``rclpy.init``; still one line, exit 2."""
    f = tmp_path / "broken.yaml"
    f.write_text("/**:\n  ros__parameters:\n    osm_adp: [\n")
    rc, err = _run(node, ["--params-file", str(f)], env)
    assert rc == 2, (rc, err)
    assert not any("Traceback" in ln for ln in err), "\n".join(err)
    # rcl logs its own "[ERROR] [...] [rcl]: Failed to parse global arguments" from C before Python
    # runs; beyond that, the node must say what is wrong in one line of its own.
    ours = [ln for ln in err if not RCL_LOG.match(ln)]
    assert len(ours) == 1 and ours[0].startswith(f"{node}: error:") and str(f) in ours[0], err
