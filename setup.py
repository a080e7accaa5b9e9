"""ament_python build of auv_sync_ros (colcon) and the editable install of the dev venv (pip)."""

import sys
from glob import glob

from setuptools import find_packages, setup

package_name = "auv_sync_ros"

# Every node, by name (ros2 run auv_sync_ros <node>, auv-sync node <node>).
NODES = {
    "plant": "auv_sync_ros.nodes.plant:main",
    "controller": "auv_sync_ros.nodes.controller:main",
    "monitor": "auv_sync_ros.nodes.monitor:main",
    "clock": "auv_sync_ros.nodes.clock:main",
    "recorder": "auv_sync_ros.nodes.recorder:main",
    "markers": "auv_sync_ros.nodes.markers:main",
    "link": "auv_sync_ros.nodes.link:main",
    "allocator": "auv_sync_ros.nodes.allocator:main",
    "foxglove": "auv_sync_ros.nodes.foxglove:main",
    "estimator": "auv_sync_ros.nodes.estimator:main",
}

# The node executables are console scripts only for colcon's ament_python build, which runs
# `setup.py install|develop` and puts them in lib/auv_sync_ros (setup.cfg), where `ros2 run` looks.
# A pip install (a PEP 517 wheel, editable or not: the dev venv) would put them on PATH under
# generic names (`link`, `clock`, ...), so it installs `auv-sync` only. Both list every node in the
# entry-point group `auv_sync_ros.nodes`, which `auv-sync node NAME` reads.
AMENT_BUILD = bool({"install", "develop"} & set(sys.argv[1:]))
NODE_ENTRY_POINTS = [f"{name} = {target}" for name, target in NODES.items()]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", sorted(glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.json"))),
        (f"share/{package_name}/config/scenarios", sorted(glob("config/scenarios/*.yaml"))),
        (f"share/{package_name}/config/campaigns", sorted(glob("config/campaigns/*.yaml"))),
        (f"share/{package_name}/config/thrusters", sorted(glob("config/thrusters/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="auv_sync_ros maintainers",
    maintainer_email="maintainers@auv-sync.invalid",
    description="OSM-ADP master-slave synchronization control of two AUVs as ROS 2 nodes.",
    license="Apache-2.0",
    # colcon picks pytest over unittest when the test dependencies name it; setuptools >= 72 no longer
    # keeps ``tests_require`` (colcon would see none and run unittest: 0 tests), the ``test`` extra it reads too.
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": (NODE_ENTRY_POINTS if AMENT_BUILD else []) + ["auv-sync = auv_sync_ros.cli:main"],
        "auv_sync_ros.nodes": NODE_ENTRY_POINTS,
    },
)
