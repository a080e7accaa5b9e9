"""`auv-sync run --out DIR`: the main job, the paper's recovery scenario through the ROS 2 graph.

Launches the graph in lockstep (loopback-only DDS, a free domain) with the recorder writing
``DIR/bag``, analyses the bag into ``DIR/analysis`` (metrics.json, figures, report.md), and prints
the bag path, a metrics summary and the report path. Node logs and parameter files go to
``DIR/graph``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_sync_ros.commands import launch as launch_cmd
from auv_sync_ros.commands.common import add_scenario_arguments, prepare_out_dir
from auv_sync_ros.errors import ConfigError, GraphError

NAME = "run"
HELP = "main job: the recovery scenario through the ROS 2 graph (lockstep), recorded and analysed"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory (created)")
    add_scenario_arguments(parser)
    parser.add_argument("--domain-id", type=int, metavar="N", help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--network", action="store_true", help="allow DDS traffic beyond loopback")


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    bag = out / "bag"
    if bag.exists():
        raise ConfigError("--out", f"{bag} already exists: choose a new output directory")
    # Validate the scenario before creating anything.
    launch_cmd.scenario_from_args(args)
    out = prepare_out_dir(out)
    args.mode, args.rtf = "lockstep", 1.0
    try:
        launch_cmd.launch_graph(args, bag, out / "graph")
    except GraphError as exc:
        print(f"auv-sync run: error: {exc}", file=sys.stderr)
        return 1
    from auv_sync_ros.analysis.compare import analyze_bag, summary_table

    result = analyze_bag(bag, out / "analysis")
    for w in result.get("warnings", []):
        print(f"auv-sync run: warning: {w}", file=sys.stderr)
    print(f"bag: {bag}")
    print(summary_table(result["metrics"]))
    print(f"report: {result['report']}")
    return 0
