"""What the recorder node loads: rclpy, message packages, the mcap writer; no analysis stack.

The node may import the ``mcap`` library (declared in package.xml; a native ROS 2 install gets it
with pip, docs/bags.md), but nothing of the analysis side: numpy, scipy, matplotlib, rosbags or our
analysis/core code would slow its start and tie a vehicle's recorder to the offline tools.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

ANALYSIS_SIDE = ("numpy", "scipy", "matplotlib", "rosbags", "mcap_ros2", "auv_sync_ros.analysis",
                 "auv_sync_ros.core")


def _loaded(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          check=False)


def test_recorder_imports_no_analysis_side_module() -> None:
    code = (
        "import sys\n"
        "import auv_sync_ros.nodes.recorder as r\n"
        f"bad = {ANALYSIS_SIDE!r}\n"
        "print(sorted(m for m in sys.modules if any(m == b or m.startswith(b + '.') for b in bad)))\n"
        "print('mcap.writer' in sys.modules)\n"
    )
    p = _loaded(code)
    assert p.returncode == 0, p.stderr[-2000:]
    loaded, mcap = p.stdout.strip().splitlines()
    assert loaded == "[]"
    assert mcap == "True"  # the check sees the modules the node does load


def test_the_reader_side_loads_numpy_but_never_rclpy() -> None:
    # Analysis runs without ROS (and its figure pool forks only while rclpy is not loaded).
    p = _loaded("import sys\nimport auv_sync_ros.analysis.read, auv_sync_ros.analysis.compare\n"
                "print('numpy' in sys.modules, 'rclpy' in sys.modules)\n")
    assert p.returncode == 0 and p.stdout.strip() == "True False", p.stderr[-2000:]


@pytest.mark.graph  # starts the recorder's rclpy process on a leased domain
def test_every_recorder_parameter_is_declared_read_only_with_a_descriptor(ros_env: dict[str, str]) -> None:
    """``ros2 param describe`` on the recorder shows what each parameter is and its rule."""
    code = (
        "import rclpy\nfrom rclpy.node import Node\nfrom rclpy.parameter import Parameter\n"
        "import auv_sync_ros.nodes.recorder as r\n"
        "rclpy.init()\n"
        "node = Node('recorder', parameter_overrides=[Parameter('bag_path', value='/tmp/x')])\n"
        "r._params(node)\n"
        "for name in [n for n, *_ in r._PARAMS]:\n"
        "    d = node.describe_parameter(name)\n"
        "    print(name, d.read_only, bool(d.description), bool(d.additional_constraints))\n"
        "node.destroy_node()\nrclpy.shutdown()\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       check=False, env=ros_env)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [line.split() for line in p.stdout.strip().splitlines()]
    assert [r[0] for r in rows] == ["bag_path", "topics", "chunk_size", "flush_period", "compression",
                                    "max_bag_size", "max_bag_duration", "custom_data"]  # fmt: skip
    assert all(r[1:] == ["True", "True", "True"] for r in rows), rows
