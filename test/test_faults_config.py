"""Fault table row 8: a malformed config file (bad YAML, unknown key, wrong type or length, a violated
constraint) gives a clear error before any process starts, and exit code 2.

"Before any process starts" is checked directly: the launcher's process spawn and its DDS
participant are replaced by tripwires, so a launch that got as far as starting anything fails the
test. One case also runs the real ``auv-sync`` executable end to end.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import pytest

from auv_sync_ros.cli import main
from test.faults.domains import fault_domains
from test.faults.injector import dds_env
from test.faults.procs import auv_sync, tagged_pids

BAD_FILES = [
    ("bad_yaml", "osm_adp: [1.0, 2.0\n", "invalid YAML"),
    ("unknown_key", "osm_adp:\n  bogus: 1.0\n", "osm_adp.bogus: unknown key"),
    ("unknown_group", "plant:\n  mass: 1.0\n", "plant: unknown key"),
    ("wrong_type", "osm_adp:\n  k1: fast\n", "osm_adp.k1: must be a number"),
    ("wrong_length", "osm_adp:\n  gamma: [1.0, 2.0]\n", "osm_adp.gamma: must have 5 elements, got 2"),
    ("cross_field", "osm_adp:\n  rho_inf: 3.5\n", "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0]"),
    ("negative_mass", "slave:\n  mass: -1.0\n", "slave.mass: must be > 0"),
    ("not_a_mapping", "- 1\n- 2\n", "must be a YAML mapping"),
]


class Tripwire(Exception):
    """Raised by a stand-in for anything that would start a process or a DDS participant."""


@pytest.fixture
def no_processes(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Make any attempt to start a node process or the launcher's rclpy probe raise :class:`Tripwire`."""
    from auv_sync_ros.launch import graph

    attempts: list[str] = []

    def popen(*args: Any, **kwargs: Any) -> Any:
        attempts.append(f"Popen {args[0] if args else kwargs.get('args')}")
        raise Tripwire("a process was started")

    def probe(*args: Any, **kwargs: Any) -> Any:
        attempts.append("rclpy probe")
        raise Tripwire("a DDS participant was created")

    monkeypatch.setattr(subprocess, "Popen", popen)
    monkeypatch.setattr(graph, "LauncherNode", probe)
    return attempts


@pytest.mark.parametrize("command", ["launch", "run"])
@pytest.mark.parametrize(("case", "body", "message"), BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_malformed_config_fails_before_any_process_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_processes: list[str],
    command: str, case: str, body: str, message: str,
) -> None:  # fmt: skip
    cfg = tmp_path / f"{case}.yaml"
    cfg.write_text(body)
    out = tmp_path / "out"
    argv = [command, "--config", str(cfg)]
    argv += ["--record", str(out / "bag")] if command == "launch" else ["--out", str(out)]
    try:
        rc = main(argv)
    except Tripwire:
        pytest.fail(f"{command} started something before rejecting the config: {no_processes}")
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2
    assert not no_processes
    assert len(err) == 1 and message in err[0], err
    assert not (out / "bag").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--set", "osm_adp.rho_inf=[0.2, 0.2, 4.0, 0.2, 0.2]"],
         "osm_adp.rho_inf[2]: must be < osm_adp.rho0[2]"),
        (["--set", "dt=0.5"], "dt"),
        (["--duration", "0.015"], "duration"),
        (["--config", "/nonexistent/scenario.yaml"], "cannot read the scenario file"),
        (["--max-bag-size", "-1"], "--max-bag-size: must be >= 0 bytes"),
        (["--max-bag-duration", "nan"], "--max-bag-duration: must be >= 0 s"),
        (["--max-bag-duration", "-5"], "--max-bag-duration: must be >= 0 s"),
    ],
)
def test_bad_overrides_fail_before_any_process_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_processes: list[str], argv: list[str], message: str
) -> None:
    try:
        rc = main(["launch", *argv, "--no-record"])
    except Tripwire:
        pytest.fail(f"launch started something before rejecting its input: {no_processes}")
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and not no_processes
    assert len(err) == 1 and message in err[0], err


@pytest.mark.graph
def test_malformed_config_end_to_end(tmp_path: Path) -> None:
    """The installed ``auv-sync`` executable: exit 2, one line, nothing left running, quickly."""
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("osm_adp:\n  gamma: [1.0, 2.0]\n")
    with fault_domains(1) as (d,):
        args = ["launch", "--config", str(cfg), "--record", str(tmp_path / "bag"), "--domain-id", str(d)]
        run = auv_sync(args, dds_env(d))
        rc, _, err = run.finish(timeout=30)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (rc, err)
    assert lines == ["auv-sync launch: error: osm_adp.gamma: must have 5 elements, got 2"], lines
    assert tagged_pids(run.tag) == []
    assert not (tmp_path / "bag").exists()
