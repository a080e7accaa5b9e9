"""Scenario files, overrides, and `auv-sync simulate` on good and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.cli import main
from auv_sync_ros.config import dump_scenario, load_scenario
from auv_sync_ros.core import Scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "paper_scenario.yaml"


def test_shipped_scenario_file_is_the_builtin_default():
    assert load_scenario(PAPER) == Scenario()


def test_dump_and_load_round_trip(tmp_path):
    sc = load_scenario(None, ["osm_adp.rho_inf=0.15", "slave.eta0[2]=1.5", "osm_adp.sdot=exact"])
    (tmp_path / "s.yaml").write_text(dump_scenario(sc))
    assert load_scenario(tmp_path / "s.yaml") == sc
    assert sc.osm_adp.rho_inf == (0.15,) * 5 and sc.eta0_slave[2] == 1.5


def test_partial_file_keeps_paper_values(tmp_path):
    (tmp_path / "s.yaml").write_text("duration: 10.0\nosm_adp:\n  k1: 0.0\n")
    sc = load_scenario(tmp_path / "s.yaml")
    assert sc.duration == 10.0 and sc.osm_adp.k1 == 0.0 and sc.slave == Scenario().slave


YAML12_FLOATS = [("1e-7", 1e-7), ("1E-3", 1e-3), ("+2.5e-2", 0.025), ("3.0e-1", 0.3), ("1_0e-2", 0.1)]


@pytest.mark.parametrize(("text", "value"), YAML12_FLOATS)
def test_yaml_1_2_floats_are_numbers_in_files_and_overrides(tmp_path, text, value):
    # PyYAML's YAML 1.1 resolver reads 1e-7 (no dot) as the string '1e-7'.
    (tmp_path / "s.yaml").write_text(f"osm_adp:\n  rho_inf: {text}\n")
    assert load_scenario(tmp_path / "s.yaml").osm_adp.rho_inf == (value,) * 5
    assert load_scenario(None, [f"osm_adp.rho_inf={text}"]).osm_adp.rho_inf == (value,) * 5
    assert load_scenario(None, [f"osm_adp.rho_inf[1]={text}"]).osm_adp.rho_inf[1] == value


def test_yaml_ints_and_strings_stay_what_they_were():
    from auv_sync_ros.config import load_yaml

    got = load_yaml("a: 12\nb: e5\nc: 1e\nd: '1e-7'\ne: 0x10")
    assert got == {"a": 12, "b": "e5", "c": "1e", "d": "1e-7", "e": 16}
    assert isinstance(load_yaml("12"), int)
    assert load_yaml("[1E+3, -2.5e2, .5e1]") == [1e3, -250.0, 5.0]


BAD = [
    (["--set", "osm_adp.bogus=1"], "osm_adp.bogus: unknown key"),
    (["--set", "osm_adp.gamma=[1, 2, 3]"], "osm_adp.gamma: must have 5 elements, got 3"),
    (["--set", "osm_adp.k1=fast"], "osm_adp.k1: must be a number"),
    (["--set", "slave.mass=-185"], "slave.mass: must be > 0"),
    (["--set", "osm_adp.rho_inf=3.5"], "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0]"),
    (["--set", "osm_adp.gamma[3]=0"], r"osm_adp.gamma[3]: must be > 0"),
    (["--set", "dt=0"], "dt: must be in (0, 0.1], got 0.0"),
    (["--set", "dt=-0.01"], "dt: must be in (0, 0.1], got -0.01"),
    (["--set", "dt=0.5"], "dt: must be in (0, 0.1], got 0.5"),
    (["--set", "plant_substeps=1.5"], "plant_substeps: must be an integer"),
    (["--set", "master.eta0[3]=1.55"], "master.eta0[3]: |theta| must be < 85 deg"),
    (["--duration", "0.015"], "duration: must be a whole number of dt"),
]


@pytest.mark.parametrize(("argv", "message"), BAD)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    rc = main(["simulate", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("duration: [200\n", "invalid YAML at line"),
        ("- 1\n- 2\n", "must be a YAML mapping"),
        ("wrench_limit: 'big'\n", "wrench_limit: must be a list of 5 numbers"),
        ("master:\n  inertia: [1, 2, 3, 4]\n", "master.inertia: must have 5 elements, got 4"),
        ("slave: 3\n", "slave: must be a mapping"),
    ],
)
def test_bad_scenario_file(tmp_path, capsys, text, message):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    rc = main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()


def test_missing_config_file(tmp_path, capsys):
    assert main(["simulate", "--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read the scenario file" in capsys.readouterr().err


def test_simulate_writes_the_trajectory_and_metrics(tmp_path):
    # As users run it: the console entry point in a subprocess, via python -m.
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "auv_sync_ros", "simulate", "--controller", "adp", "--duration", "5",
         "--out", str(out)],
        capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with np.load(out / "trajectory.npz") as z:
        for key in ("t", "eta_m", "nu_m", "eta_s", "nu_s", "tau", "wrench_s", "s", "rho", "weights", "cost"):
            assert key in z.files
        assert z["t"].shape == (501,) and z["eta_s"].shape == (501, 5) and z["weights"].shape == (501, 10)
    m = json.loads((out / "metrics.json").read_text())
    assert m["controller"] == "adp" and m["duration_s"] == pytest.approx(5.0) and m["wall_time_s"] > 0


def test_help_everywhere():
    for cmd in ([], ["simulate"]):
        proc = subprocess.run(
            [sys.executable, "-m", "auv_sync_ros", *cmd, "--help"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0 and "usage:" in proc.stdout
