"""`auv-sync replay BAG`: republish a recorded run with its original timing, and /clock.

Runs loopback-only (the shipped Fast DDS profile, ros.dds.graph_env) on
``--domain-id`` (default: the environment's ROS_DOMAIN_ID) unless ``--network`` is given.
Ctrl-C stops the replay cleanly. Prints the ``auv_sync_ros.stats`` line at the end.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from types import FrameType

from auv_sync_ros.errors import ConfigError

NAME = "replay"
HELP = "republish a bag with its original timing and /clock (monitor, Foxglove, any ROS tool)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", type=Path, help="rosbag2 MCAP bag (directory or .mcap)")
    parser.add_argument("--rate", type=float, default=1.0, metavar="R", help="speed factor (default 1)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics (+ /clock)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("--namespace", metavar="NS",
                        help="replay only the pair under NS (needed when the bag holds several pairs)")
    parser.add_argument("--loop", action="store_true", help="start over at the end until Ctrl-C")
    parser.add_argument("--domain-id", type=int, metavar="ID", help="ROS_DOMAIN_ID (default: environment)")
    parser.add_argument("--network", action="store_true", help="allow DDS traffic beyond loopback")
    parser.add_argument("--wait-subscribers", type=float, default=2.0, metavar="S",
                        help="wait up to S seconds for subscribers before the first message (default 2)")
    parser.add_argument("--settle", type=float, default=1.0, metavar="S",
                        help="then wait S more seconds for discovery to complete both ways (default 1)")


def _graph_env(network: bool, domain_id: int | None) -> None:
    """Put this process on the graph's DDS settings (read when rclpy creates the participant)."""
    if domain_id is not None and not 0 <= domain_id <= 232:
        raise ConfigError("--domain-id", f"must be in [0, 232], got {domain_id}")
    from auv_sync_ros.ros.dds import graph_env

    domain = domain_id if domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    env = graph_env(domain, network=network)
    for key in set(os.environ) - set(env):
        del os.environ[key]
    os.environ.update(env)


def run(args: argparse.Namespace) -> int:
    import math

    from auv_sync_ros.nodes import replay as rp
    from auv_sync_ros.ros.protocol import stats_line

    if not (args.rate > 0 and math.isfinite(args.rate)):
        raise ConfigError("--rate", f"must be a positive number, got {args.rate}")
    if not (args.start_offset >= 0 and math.isfinite(args.start_offset)):
        raise ConfigError("--start-offset", f"must be >= 0 s, got {args.start_offset}")
    p = rp.plan(args.bag, args.topics, args.start_offset, args.namespace)
    for w in p.contents.warnings:
        print(f"auv-sync replay: warning: {w}", file=sys.stderr)
    _graph_env(args.network, args.domain_id)
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = {"flag": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["flag"] = True

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        n = len(p.log_times)
        print(f"auv-sync replay: {n} messages on {len(p.topics)} topics"
              + (f" (the pair under {p.namespace})" if p.namespace else "") + ", "
              f"{(p.end_ns - p.start_ns) / 1e9:.2f} s of bag time at rate {args.rate:g}"
              + (", looping" if args.loop else ""), file=sys.stderr)
        stats = rp.replay(p, args.rate, args.loop, args.wait_subscribers, lambda: stop["flag"], args.settle)
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    print(stats_line(stats), flush=True)
    return 0
