"""`auv-sync bag info|recover BAG`: inspect a bag; repair one cut short by SIGKILL."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "bag"
HELP = "bag tools: `info BAG` (contents, integrity) and `recover BAG` (rebuild summary and metadata.yaml)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("info", "recover"),
                        help="info: describe; recover: repair in place")
    parser.add_argument("bag", metavar="BAG", type=Path,
                        help="rosbag2 directory (with or without metadata.yaml) or one .mcap file")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.bag.recover import bag_info, format_info, recover_bag

    if args.action == "info":
        info = bag_info(args.bag)
        print(json.dumps(info, indent=2) if args.json else format_info(info))
        return 0
    result = recover_bag(args.bag)
    if args.json:
        print(json.dumps(result, indent=2))
    elif result["recovered"]:
        total = sum(result["messages"].values())
        print(f"recovered {args.bag}: {total} messages kept; rewrote {', '.join(result['recovered'])} "
              f"up to its last complete chunk ({result['problem']}); metadata.yaml rewritten")
    elif result["metadata_written"]:
        print(f"{args.bag}: MCAP files intact; metadata.yaml rebuilt")
    else:
        print(f"{args.bag}: intact, nothing to recover")
    return 0
