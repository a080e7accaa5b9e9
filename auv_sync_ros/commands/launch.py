"""`auv-sync launch`: the whole ROS 2 graph, one OS process per node, until the mission ends.

Loopback-only DDS in a free domain by default; ``--network`` opts out. Progress (sim time,
real-time factor, sync error) on stderr; Ctrl-C stops every node (recorder last). Exit 0 when every
node exited 0; a dead node stops the rest and the command exits 1 naming it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from auv_sync_ros.commands.common import add_scenario_arguments, scenario_from_args
from auv_sync_ros.core import Scenario
from auv_sync_ros.errors import ConfigError, GraphError

NAME = "launch"
HELP = "run the ROS 2 graph (plants, controller, monitor, clock, recorder) in lockstep or realtime"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: deterministic, as fast as possible (default); realtime: wall time x rtf",
    )
    parser.add_argument(
        "--rtf", type=float, default=1.0, metavar="X", help="real-time factor of realtime mode"
    )
    rec = parser.add_mutually_exclusive_group()
    rec.add_argument(
        "--record",
        type=Path,
        metavar="DIR",
        help="rosbag2 directory to record into (default: runs/launch-<time>/bag)",
    )
    rec.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--max-bag-size", type=int, metavar="BYTES",
                        help="start a new file of the bag when one reaches this size (0: never, the default)")
    parser.add_argument("--max-bag-duration", type=float, metavar="S",
                        help="start a new file of the bag after this much ROS time (0: never, the default)")
    parser.add_argument("--compression", choices=("zstd", "lz4", "none"),
                        help="MCAP chunk compression of the bag (default: zstd, as rosbag2's MCAP plugin)")
    parser.add_argument("--domain-id", type=int, metavar="N", help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--namespace", default="", metavar="NS",
                        help="run the whole graph under the ROS namespace NS (topics /NS/..., its clock "
                        "on /NS/clock): several pairs share one domain without cross-talk")
    parser.add_argument(
        "--rt-priority",
        type=int,
        metavar="P",
        help="SCHED_RR priority of the nodes: every node in realtime mode, the plants, the "
        "controller and the recorder in lockstep (default: 20; 0 = normal scheduling; needs "
        "CAP_SYS_NICE, ignored without it)",
    )
    parser.add_argument(
        "--foxglove", type=int, nargs="?", const=8765, metavar="PORT",
        help="serve the running graph live to the Foxglove app (WebSocket, port 8765 unless given; "
        "127.0.0.1 unless --network; layout: config/foxglove_layout.json)",
    )
    parser.add_argument(
        "--network",
        action="store_true",
        help="allow DDS traffic beyond loopback (default: 127.0.0.1 and shared memory only)",
    )
    parser.add_argument(
        "--work-dir",
        type=Path,
        metavar="DIR",
        help="the run's own directory for node logs and parameter files (default: <bag>.launch "
        "beside the bag, numbered if taken, or a temp dir with --no-record)",
    )


class ProgressLine:
    """Prints ``t = ... s / ... s, rtf ..x, |E1| = ... m`` on stderr (one line redrawn on a terminal)."""

    def __init__(self, duration: float) -> None:
        self.duration = duration
        self.tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, p: object) -> None:
        from auv_sync_ros.launch import Progress

        assert isinstance(p, Progress)
        e1 = "n/a" if math.isnan(p.e1_norm) else f"{p.e1_norm:.4f} m"
        line = (
            f"launch: t = {p.sim_time:7.2f} s / {self.duration:.0f} s, rtf {p.rtf:5.1f}x, "
            f"|E1| = {e1}, wall {p.wall_time:5.1f} s"
        )
        if self.tty:
            sys.stderr.write("\r" + line + "\x1b[K")
        elif time.monotonic() - self._last >= 5.0:
            sys.stderr.write(line + "\n")
            self._last = time.monotonic()
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")


def validated_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario of ``args``, with the graph options checked: call before creating anything."""
    sc = scenario_from_args(args)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError("--domain-id", f"must be in [0, 232], got {args.domain_id}")
    size = getattr(args, "max_bag_size", None)
    if size is not None and size < 0:
        raise ConfigError("--max-bag-size", f"must be >= 0 bytes (0: no split by size), got {size}")
    duration = getattr(args, "max_bag_duration", None)
    if duration is not None and not (math.isfinite(duration) and duration >= 0.0):
        raise ConfigError("--max-bag-duration", f"must be >= 0 s (0: no split by duration), got {duration}")
    return sc


def recorder_params(args: argparse.Namespace) -> dict[str, Any]:
    """The recorder parameters given in ``args``; the others keep the recorder's own defaults."""
    given = {k: getattr(args, k, None) for k in ("compression", "max_bag_size", "max_bag_duration")}
    return {k: float(v) if k == "max_bag_duration" else v for k, v in given.items() if v is not None}


def launch_graph(args: argparse.Namespace, record: Path | None, work_dir: Path | None) -> tuple[dict, float]:
    """Build, run and stop the graph of ``args``; return (per-node stats, mission wall time)."""
    from auv_sync_ros.launch import Graph

    sc = validated_scenario(args)
    bar = ProgressLine(sc.duration)
    graph = Graph(
        sc,
        controller=args.controller,
        mode=args.mode,
        rtf=args.rtf,
        record_dir=record,
        domain_id=args.domain_id,
        rt_priority=getattr(args, "rt_priority", None),
        network=args.network,
        work_dir=work_dir,
        node_params={"recorder": recorder_params(args)},
        progress=bar,
        namespace=getattr(args, "namespace", ""),
        foxglove=getattr(args, "foxglove", None),
    )
    try:
        graph.start()
        print(
            f"launch: run files (logs, parameters) in {graph.work_dir}; domain {graph.domain_id}, "
            f"{'network' if args.network else 'loopback-only'} DDS, {args.mode}",
            file=sys.stderr,
        )
        ns_arg = f" --namespace {graph.namespace}" if getattr(graph, "namespace", "") else ""
        print(f"launch: operate it with: auv-sync ctl --domain-id {graph.domain_id}{ns_arg} state|offset "
              "X Y Z PSI|deactivate|activate|enable true|false|reset", file=sys.stderr)  # fmt: skip
        startup = graph.wait_ready()
        print(
            f"launch: graph connected in {startup:.1f} s; running {sc.duration:g} s of sim time",
            file=sys.stderr,
        )
        wall = graph.wait()
    except KeyboardInterrupt:
        bar.close()
        print("launch: interrupted, stopping the graph", file=sys.stderr)
        graph.stop()
        raise
    finally:
        bar.close()
        graph.stop()
    bad = {n: rc for n, rc in graph.exit_codes.items() if rc != 0}
    if bad:
        name, rc = next(iter(bad.items()))
        raise GraphError(f"node {name} exited with code {rc}; log: {graph.nodes[name].log_file}")
    print(
        f"launch: {sc.duration:g} s of sim time in {wall:.2f} s wall ({sc.duration / wall:.1f}x real time)",
        file=sys.stderr,
    )
    return graph.stats, wall


def default_record_dir() -> Path:
    return Path("runs") / time.strftime("launch-%Y%m%d-%H%M%S") / "bag"


def run(args: argparse.Namespace) -> int:
    validated_scenario(args)  # bad input fails before any directory is created
    record = None if args.no_record else (args.record if args.record is not None else default_record_dir())
    if record is not None:
        record.parent.mkdir(parents=True, exist_ok=True)
    try:
        launch_graph(args, record, args.work_dir)
    except GraphError as exc:
        print(f"auv-sync launch: error: {exc}", file=sys.stderr)
        return 1
    if record is not None:
        print(f"bag: {record}")
    return 0
