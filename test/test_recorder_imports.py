"""The recorder node imports nothing pip-only: it must start in a native ROS 2 install."""

from __future__ import annotations

import subprocess
import sys

# PyYAML is not on the list: rclpy itself imports it (python3-yaml is a ROS 2 dependency).
PIP_ONLY = ("numpy", "scipy", "rosbags", "mcap", "mcap_ros2", "matplotlib", "hypothesis", "ruamel")


def test_recorder_imports_without_pip_only_packages() -> None:
    # Block the packages (an import raises ImportError), import the node, and list what got loaded.
    code = (
        "import sys\n"
        f"for name in {PIP_ONLY!r}: sys.modules[name] = None\n"
        "import auv_sync_ros.nodes.recorder as r\n"
        "import auv_sync_ros.bag.mcap_writer, auv_sync_ros.bag.rosbag2, auv_sync_ros.bag.synthetic\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        f"{PIP_ONLY!r} and sys.modules[m] is not None))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "[]"


def test_the_blocking_works() -> None:
    code = "import sys\nsys.modules['numpy'] = None\nimport auv_sync_ros.bag.reader\n"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert p.returncode != 0 and "numpy" in p.stderr
