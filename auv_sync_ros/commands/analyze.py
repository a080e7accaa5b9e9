"""`auv-sync analyze BAG --out DIR`: metrics.json, the figure set and report.md of a recorded run.

The outputs are those of ``auv-sync compare`` for one run (same writer). A damaged bag (a
truncated MCAP file, no metadata.yaml) is analysed as far as it can be read, with a warning,
and the command then exits 2; a bag lacking a topic the analysis needs exits 2 naming it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_sync_ros.errors import EXIT_USAGE

NAME = "analyze"
HELP = "analyse a recorded bag: metrics.json, the paper's figure set and report.md (as compare)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", type=Path, help="rosbag2 MCAP bag (directory or .mcap)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory (created)")
    parser.add_argument("--no-figures", action="store_true", help="write metrics.json and report.md only")
    parser.add_argument("--namespace", metavar="NS",
                        help="the pair's namespace in the bag (needed when it holds several pairs)")


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.analysis.compare import analyze_bag, summary_table
    from auv_sync_ros.analysis.figures import check_out_dir

    check_out_dir(args.out)
    result = analyze_bag(args.bag, args.out, figures=not args.no_figures, namespace=args.namespace)
    for w in result["warnings"]:
        print(f"auv-sync analyze: warning: {w}", file=sys.stderr)
    where = f", namespace {result['namespace']}" if result["namespace"] else ""
    print(f"bag: {args.bag}  ({result['controller']}, {result['samples']} samples{where})")
    print(summary_table(result["metrics"]))
    print(f"report: {result['report']}")
    print(f"metrics: {result['metrics_path']}")
    if result["partial"]:
        print("auv-sync analyze: error: the bag is damaged; the analysis above covers only what "
              "could be read", file=sys.stderr)
        return EXIT_USAGE
    return 0
