"""`auv-sync node NAME [--ros-args ...]`: start one node by name, without ROS's CLI.

The names are the package's nodes (setup.py ``NODES``, installed as the entry-point group
``auv_sync_ros.nodes``; ``ros2 run auv_sync_ros NAME`` starts the same ``main``). The node runs in
this process with the arguments that follow its name (``--help``, ``--ros-args -p ...``).
"""

from __future__ import annotations

import argparse
import sys
from importlib import metadata

from auv_sync_ros.errors import ConfigError

NAME = "node"
HELP = "start one node by name (plant, controller, ...): auv-sync node NAME [--help | --ros-args ...]"
GROUP = "auv_sync_ros.nodes"


def nodes() -> dict[str, metadata.EntryPoint]:
    """The package's nodes by name (the first distribution's entry point if several are installed)."""
    out: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=GROUP):
        out.setdefault(ep.name, ep)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", metavar="NAME", help="the node: " + ", ".join(sorted(nodes())))
    parser.add_argument("args", nargs=argparse.REMAINDER, metavar="...",
                        help="the node's arguments: --help, or --ros-args -p NAME:=VALUE ...")


def run(args: argparse.Namespace) -> int:
    found = nodes()
    if args.name not in found:
        known = ", ".join(sorted(found)) or "none installed"
        raise ConfigError("NAME", f"no node {args.name!r} (the nodes: {known})")
    main = found[args.name].load()
    # A node's main reads sys.argv, as under its console script.
    saved, sys.argv = sys.argv, [f"auv-sync node {args.name}", *args.args]
    try:
        return int(main() or 0)
    finally:
        sys.argv = saved
