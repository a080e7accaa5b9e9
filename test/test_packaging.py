"""Packaging: colcon builds the ament_python package, and the installed nodes run from lib/auv_sync_ros.

The build uses the venv's colcon (from PyPI) on a copy of the package sources in a temporary
workspace, as a fresh ``src/`` checkout would be built. The installed nodes are then run with the
install's site-packages first on the path (so the installed copy, not the editable checkout, is
imported) and must find their shipped Fast DDS profile and parameter files in ``share/``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent



def _setup_nodes() -> tuple[str, ...]:
    """The ``NODES`` dict of setup.py (the one list of the nodes), read without running setup()."""
    import ast

    tree = ast.parse((ROOT / "setup.py").read_text())
    nodes = next(n.value for n in tree.body
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "NODES")  # fmt: skip
    return tuple(ast.literal_eval(nodes))


NODES = _setup_nodes()
# The recorder writes with the mcap library (package.xml: mcap-ros2-support, docs/bags.md): the one
# pip-only package a node may load.
PIP_ONLY = ("scipy", "matplotlib", "rosbags", "mcap_ros2", "hypothesis", "pytest")


@pytest.fixture(scope="module")
def install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src" / "auv_sync_ros"
    src.mkdir(parents=True)
    for name in ("package.xml", "setup.py", "setup.cfg"):
        shutil.copy2(ROOT / name, src / name)
    for name in ("resource", "config", "auv_sync_ros"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    colcon = VENV_BIN / "colcon"
    proc = subprocess.run(  # noqa: PLW1510 - the return code is asserted
        [
            str(colcon),
            "--log-base",
            "log",
            "build",
            "--base-paths",
            "src",
            "--build-base",
            "build",
            "--install-base",
            "install",
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / "install"


# The installed package must be what runs, not the editable checkout: the venv's editable-install
# finder (a .pth hook) would win over any path. So the installed scripts run on the base interpreter
# with the install's site-packages first and the venv's site-packages (ROS wheels, numpy) as a
# plain path entry: no .pth file of the venv is processed. The ROS wheels' library path is already
# in this process's environment (their bootstrap re-executed the test interpreter with it).
BASE_PYTHON = getattr(sys, "_base_executable", sys.executable)
VENV_SITE = next(p for p in sys.path if p.endswith("site-packages") and p.startswith(sys.prefix))


def _env(install: Path, ros_env: dict[str, str]) -> dict[str, str]:
    env = dict(ros_env)
    site = next((install / "auv_sync_ros" / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = os.pathsep.join([str(site), VENV_SITE])
    env["AMENT_PREFIX_PATH"] = str(install / "auv_sync_ros")
    env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"
    return env


def test_layout(install: Path) -> None:
    pkg = install / "auv_sync_ros"
    for node in (*NODES, "auv-sync"):
        exe = pkg / "lib" / "auv_sync_ros" / node
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    share = pkg / "share" / "auv_sync_ros"
    assert (share / "package.xml").is_file()
    assert (pkg / "share" / "ament_index" / "resource_index" / "packages" / "auv_sync_ros").is_file()
    for f in (
        "fastdds_loopback.xml",
        "plant_master.yaml",
        "plant_slave.yaml",
        "controller.yaml",
        "monitor.yaml",
        "clock.yaml",
        "markers.yaml",
    ):
        assert (share / "config" / f).is_file(), f


@pytest.mark.graph  # runs the installed nodes' processes on a leased domain
def test_installed_nodes_import_nothing_pip_only(
    install: Path, ros_env: dict[str, str], tmp_path: Path
) -> None:
    code = (
        "import sys, importlib\n"
        f"for n in {NODES!r}: importlib.import_module('auv_sync_ros.nodes.' + n)\n"
        "import auv_sync_ros\n"
        "print(auv_sync_ros.__file__)\n"
        f"print(sorted(m for m in {PIP_ONLY!r} if m in sys.modules))\n"
        "from auv_sync_ros.ros.dds import profile_path\n"
        "print(profile_path())\n"
    )
    # cwd away from the checkout: ``-c`` puts the working directory first on sys.path.
    proc = subprocess.run(  # noqa: PLW1510 - the return code is asserted
        [BASE_PYTHON, "-s", "-c", code],
        env=_env(install, ros_env),
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    where, loaded, profile = proc.stdout.splitlines()
    assert where.startswith(str(install)), where
    assert loaded == "[]", f"pip-only modules imported at node start: {loaded}"
    assert profile.startswith(str(install)), profile


@pytest.mark.graph
def test_installed_nodes_run(install: Path, ros_env: dict[str, str], tmp_path: Path) -> None:
    lib = install / "auv_sync_ros" / "lib" / "auv_sync_ros"
    share = install / "auv_sync_ros" / "share" / "auv_sync_ros" / "config"
    env = _env(install, ros_env)
    # A bad parameter: one line, exit 2.
    bad = subprocess.run(  # noqa: PLW1510 - the return code is asserted
        [BASE_PYTHON, "-s", str(lib / "plant"), "--ros-args", "-p", "dt:=5.0"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and bad.stderr.strip().startswith("plant: error: dt:"), bad.stderr
    # The installed clock and slave plant with the shipped parameter files: the plant follows /clock.
    clock_params = yaml.safe_load((share / "clock.yaml").read_text())
    clock_params["/**"]["ros__parameters"]["duration"] = 3.0
    clock_file = tmp_path / "clock.yaml"
    clock_file.write_text(yaml.safe_dump(clock_params))
    plant = subprocess.Popen(
        [
            BASE_PYTHON,
            "-s",
            str(lib / "plant"),
            "--ros-args",
            "--params-file",
            str(share / "plant_master.yaml"),
            "-r",
            "__node:=auv_m_plant",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        time.sleep(3.0)
        clock = subprocess.run(  # noqa: PLW1510 - the return code is asserted
            [BASE_PYTHON, "-s", str(lib / "clock"), "--ros-args", "--params-file", str(clock_file)],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert clock.returncode == 0, clock.stderr
        time.sleep(0.5)
    finally:
        os.killpg(plant.pid, signal.SIGINT)
        out, err = plant.communicate(timeout=30)
    assert plant.returncode == 0, err
    assert "Traceback" not in err
    stats = [ln for ln in out.splitlines() if ln.startswith("auv_sync_ros.stats ")]
    assert stats, out
    import json

    body = json.loads(stats[-1].split(" ", 1)[1])
    assert body["node"] == "auv_m_plant"
    # 3 s at dt = 0.01: t = 0..3 s, 301 states, none missed (the clock's history is transient-local,
    # so even ticks sent before the plant matched the clock arrive).
    assert body["published"].get("/auv_m/odom") == 301, body


def test_the_venv_puts_no_node_on_path() -> None:
    """Issue 19.7: a pip install (the dev venv) has ``auv-sync`` on PATH and no generic node name
    (``link`` would shadow coreutils); every node is listed for ``auv-sync node``."""
    from auv_sync_ros.commands.node import nodes

    assert (VENV_BIN / "auv-sync").is_file()
    on_path = [n for n in NODES if (VENV_BIN / n).exists()]
    assert on_path == [], f"node executables on the venv's PATH: {on_path}"
    assert set(nodes()) == set(NODES)


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_every_node_answers_help_with_its_parameters(flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    from auv_sync_ros.cli import main
    from auv_sync_ros.core import Scenario
    from auv_sync_ros.ros import params as P

    for node in NODES:
        assert main(["node", node, flag]) == 0, node
        out = capsys.readouterr().out
        assert out.startswith(f"usage: ros2 run auv_sync_ros {node} "), out[:200]
        assert f"auv-sync node {node}" in out
        want = [s.name for s in P.node_specs(Scenario(), node)] if node in P.NODES else ["bag_path", "topics"]
        missing = [n for n in want if f"\n  {n} (" not in out]
        assert want and not missing, (node, missing)


def test_auv_sync_node_starts_a_node_and_refuses_an_unknown_one(tmp_path: Path) -> None:
    exe = str(VENV_BIN / "auv-sync")
    bad = subprocess.run([exe, "node", "plant", "--ros-args", "-p", "dt:=5.0"], capture_output=True,
                         text=True, timeout=60, check=False)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.strip().startswith("plant: error: dt:"), bad.stderr
    unknown = subprocess.run([exe, "node", "linkk"], capture_output=True, text=True, timeout=60, check=False)
    assert unknown.returncode == 2, unknown.stderr
    assert unknown.stderr.strip() == ("auv-sync node: error: NAME: no node 'linkk' (the nodes: "
                                      f"{', '.join(sorted(NODES))})")  # fmt: skip


def test_setup_venv_removes_the_old_node_scripts(tmp_path: Path) -> None:
    """A reused venv loses the generic node scripts an older install left in its bin/."""
    import hashlib

    for name in ("requirements.txt", "setup.py"):
        shutil.copy2(ROOT / name, tmp_path / name)
    (tmp_path / "tools").mkdir()
    shutil.copy2(ROOT / "tools" / "setup-venv.sh", tmp_path / "tools" / "setup-venv.sh")
    venv_bin = tmp_path / ".venv" / "bin"
    venv_bin.mkdir(parents=True)
    (venv_bin / "python").symlink_to(sys.executable)
    want = hashlib.sha256((ROOT / "requirements.txt").read_bytes() + (ROOT / "setup.py").read_bytes())
    (tmp_path / ".venv" / ".auv_sync_ros-installed").write_text(want.hexdigest() + "\n")
    old = "#!/usr/bin/python\nimport sys\nfrom auv_sync_ros.nodes.link import main\nsys.exit(main())\n"
    (venv_bin / "link").write_text(old)
    (venv_bin / "other").write_text("#!/bin/sh\necho from auv_sync_ros.nodes.link import main\n")
    proc = subprocess.run(["bash", str(tmp_path / "tools" / "setup-venv.sh")], capture_output=True, text=True,
                          timeout=60, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "installing" not in proc.stderr  # the stamp matched: nothing reinstalled
    assert not (venv_bin / "link").exists() and (venv_bin / "other").exists(), proc.stderr


@pytest.mark.graph  # the nodes' processes on a leased domain
def test_installed_nodes_answer_help(install: Path, ros_env: dict[str, str], tmp_path: Path) -> None:
    """On the colcon install, ``ros2 run``'s executable and ``auv-sync node`` answer --help, exit 0."""
    lib = install / "auv_sync_ros" / "lib" / "auv_sync_ros"
    env = _env(install, ros_env)
    for cmd in ([str(lib / "link"), "--help"], [str(lib / "auv-sync"), "node", "link", "-h"]):
        proc = subprocess.run([BASE_PYTHON, "-s", *cmd], env=env, capture_output=True, text=True, timeout=60,
                              cwd=tmp_path, check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("usage: ros2 run auv_sync_ros link "), proc.stdout[:300]
