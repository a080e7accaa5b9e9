"""``auv-sync simulate``: one offline closed-loop run, sampled exactly as the ROS graph runs it."""

from __future__ import annotations

import argparse
import sys

from auv_sync_ros.commands.common import (
    add_scenario_arguments,
    prepare_out_dir,
    scenario_from_args,
    write_json,
)
from auv_sync_ros.commands.engine import Engine, add_engine_argument, choose
from auv_sync_ros.core import DOF_NAMES, compute_metrics
from auv_sync_ros.progress import ProgressBar

HELP = "simulate one controller offline; writes trajectory.npz and metrics.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_engine_argument(parser)


def run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    engine = Engine(choose(args.engine, scenario, (args.controller,)), "auv-sync simulate")
    out = prepare_out_dir(args.out)
    bar = ProgressBar(f"simulate {args.controller}")
    traj, wall = engine.simulate(scenario, args.controller, bar)
    bar.close()
    metrics = compute_metrics(traj, wall, scenario)
    traj.save_npz(out / "trajectory.npz")
    write_json(out / "metrics.json", metrics)
    print(format_summary(metrics))
    print(f"wrote {out / 'trajectory.npz'} and {out / 'metrics.json'}", file=sys.stderr)
    return 0


def format_summary(m: dict) -> str:
    """A short text table of the headline metrics of one run."""

    def fmt(v: float | None, spec: str) -> str:
        return "never" if v is None else format(v, spec)

    lines = [
        f"{m['controller']}: {m['duration_s']:.0f} s simulated in {m['wall_time_s']:.2f} s wall"
        if m.get("wall_time_s") is not None
        else f"{m['controller']}: {m['duration_s']:.0f} s",
        f"{'DOF':<6} {'settle<0.05 (s)':>16} {'steady |E1|':>12} {'max|wrench|':>12}",
    ]
    for i, name in enumerate(DOF_NAMES):
        lines.append(
            f"{name:<6} {fmt(m['settling_time_s'][i], '16.2f'):>16} {m['steady_state_abs_error'][i]:12.2e} "
            f"{m['max_abs_wrench_s'][i]:12.1f}"
        )
    lines.append(
        f"cost U: {fmt(m['cost_initial'], '.3f')} -> {fmt(m['cost_final'], '.4f')};  "
        f"max |s|/rho = {m['max_sliding_ratio']:.3f};  envelope violations: {m['envelope_violations']}"
    )
    return "\n".join(lines)
