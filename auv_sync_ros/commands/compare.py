"""`auv-sync compare`: OSM-ADP against ADP, as the paper's figure set, report.md and metrics.json.

Without bag arguments the controllers (``--controllers``, default OSM-ADP and ADP) are simulated
offline on the same scenario (:func:`auv_sync_ros.core.simulate`), one report column each; with
two bags the recorded runs are read with :func:`auv_sync_ros.analysis.compare.read_bag_runs` instead.
Either way :func:`auv_sync_ros.analysis.compare.write_comparison` writes the outputs, and every input
is checked before the first file is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auv_sync_ros.errors import ConfigError

# The heavy imports (matplotlib, the core) are inside the functions: cli.py imports every command
# module to build its parser, and `auv-sync --help` should not pay for matplotlib.
if TYPE_CHECKING:
    from auv_sync_ros.analysis.compare import RunsAndMetrics
    from auv_sync_ros.commands.engine import Engine
    from auv_sync_ros.core.scenario import Scenario
    from auv_sync_ros.core.sim import Trajectory

NAME = "compare"
HELP = ("run OSM-ADP and ADP (or any set of controllers) offline on one scenario (or read two bags) and "
        "write the paper's figure set, report.md and metrics.json")

CONTROLLERS = ("osm_adp", "adp")
"""Controllers compared offline by default, in column order."""


def parse_controllers(text: str) -> tuple[str, ...]:
    """``--controllers a,b,c``: names of ``core.CONTROLLERS``, in the order given, each once.

    Raises
    ------
    ConfigError
        On an empty list, an unknown name or a repeated one.
    """
    from auv_sync_ros.core import CONTROLLERS as KNOWN

    names = tuple(n.strip() for n in text.split(","))
    for n in names:
        if n not in KNOWN:
            raise ConfigError("--controllers", f"unknown controller {n!r} (one of {', '.join(KNOWN)})")
    if len(set(names)) != len(names):
        raise ConfigError("--controllers", f"each controller once, got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="*", metavar="BAG",
                        help="two rosbag2 MCAP bags (directories or .mcap) to compare instead of simulating")
    parser.add_argument("--scenario", metavar="NAME",
                        help="a scenario of the library config/scenarios/ (nominal, current, waves, ...); "
                             "--config and --set apply on top of it")
    parser.add_argument("--config", metavar="FILE",
                        help="scenario YAML (default: the paper's scenario, config/paper_scenario.yaml)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario key, e.g. --set osm_adp.rho_inf=0.15 (repeatable)")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS), metavar="A,B,...",
                        help="controllers to simulate, comma-separated, one column each "
                             f"(default: {','.join(CONTROLLERS)}); any of the --controller choices")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="simulated duration in s (default: the scenario's, 200 s in the paper)")
    parser.add_argument("--namespace", metavar="NS",
                        help="with two bags: the pair's namespace in them (needed when a bag holds several)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="output directory (created): report.md, metrics.json, figures/*.png")
    from auv_sync_ros.commands.engine import add_engine_argument

    add_engine_argument(parser)


def simulate_runs(
    scenario: Scenario, controllers: Sequence[str] = CONTROLLERS, lost: dict[str, str] | None = None,
    engine: Engine | None = None,
) -> RunsAndMetrics:
    """Simulate each controller on ``scenario``: the trajectories and their metrics (with wall time),
    on ``engine`` (default: the Python core, :func:`~auv_sync_ros.core.simulate`).

    A controller whose mission ends because a vehicle left the model's domain (``ModelError``:
    AUV-S pitched to the model's limit) is a result, not a crash: it is left out of the runs and
    its reason put in ``lost`` (if given; else the error propagates).
    """
    from auv_sync_ros.core import compute_metrics, timed_simulate
    from auv_sync_ros.errors import ModelError

    run = timed_simulate if engine is None else engine.simulate
    runs: dict[str, Trajectory] = {}
    metrics: dict[str, dict[str, Any]] = {}
    for name in controllers:
        try:
            traj, wall = run(scenario, name)
        except ModelError as exc:
            if lost is None:
                raise
            lost[name] = str(exc)
            print(f"auv-sync compare: {name}: mission lost: {exc}", file=sys.stderr)
            continue
        runs[name] = traj
        metrics[name] = compute_metrics(traj, wall_time_s=wall, scenario=scenario)
        print(f"auv-sync compare: {name}: {scenario.duration:g} s simulated in {wall:.2f} s", file=sys.stderr)
    return runs, metrics


def _load_scenario(args: argparse.Namespace) -> Scenario:
    from auv_sync_ros.config import load_scenario

    scenario = load_scenario(args.config, args.overrides, args.scenario)
    if args.duration is not None:
        if not math.isfinite(args.duration):
            raise ConfigError("--duration", f"must be a finite number of seconds, got {args.duration}")
        try:
            # Scenario.__post_init__ checks it (positive, a whole number of dt).
            scenario = dataclasses.replace(scenario, duration=args.duration)
        except ConfigError as exc:
            raise ConfigError("--duration", exc.constraint) from None
    return scenario


def _num(v: Any) -> str:
    return "never" if v is None else f"{v:.4g}"


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.analysis.compare import FIGURES_DIR, read_bag_runs, write_comparison
    from auv_sync_ros.analysis.figures import check_out_dir

    out = check_out_dir(args.out)
    if args.bags:
        if len(args.bags) != 2:
            raise ConfigError("BAG", f"give two bags to compare (or none to simulate), got {len(args.bags)}")
        if args.config is not None or args.overrides or args.duration is not None or args.scenario:
            raise ConfigError("--scenario/--config/--set/--duration",
                              "apply to the offline simulation, not to bags")
        if args.controllers != ",".join(CONTROLLERS):
            raise ConfigError("--controllers", "applies to the offline simulation, not to bags")
        if args.engine != "auto":
            raise ConfigError("--engine", "applies to the offline simulation, not to bags")
        runs, metrics = read_bag_runs(args.bags, args.namespace)
        source = "recorded bags: " + ", ".join(str(Path(b)) for b in args.bags)
    else:
        if args.namespace is not None:
            raise ConfigError("--namespace", "applies to bags, not to the offline simulation")
        from auv_sync_ros.commands.engine import Engine, choose

        names = parse_controllers(args.controllers)
        scenario = _load_scenario(args)
        engine = Engine(choose(args.engine, scenario, names), "auv-sync compare")
        lost: dict[str, str] = {}
        runs, metrics = simulate_runs(scenario, names, lost, engine)
        if not runs:
            print("auv-sync compare: error: every mission was lost: "
                  + "; ".join(f"{n}: {why}" for n, why in lost.items()), file=sys.stderr)
            return 1
        what = " + ".join(
            [*([f"library scenario {args.scenario}"] if args.scenario else []),
             *([f"scenario file {args.config}"] if args.config else [])]) or "the paper's scenario"
        sets = f", overrides {' '.join(args.overrides)}" if args.overrides else ""
        gone = "".join(f"; {n}: MISSION LOST ({why}), not in the tables" for n, why in lost.items())
        core = "auv_sync_ros.core.simulate" if engine.choice.engine == "python" else "auv_sync_ros.core.fast"
        source = (f"offline simulation ({core}) of {what}{sets}; "
                  f"duration {scenario.duration:g} s, dt {scenario.dt:g} s{gone}")
    written = write_comparison(runs, metrics, out, source)
    for name, m in metrics.items():
        settling = " ".join(_num(v) for v in m.get("settling_time_s") or [])
        print(f"{name}: U(0) = {_num(m.get('cost_initial'))}, U(end) = {_num(m.get('cost_final'))}, "
              f"settling time x y z theta psi = {settling} s")
    n_fig = len(written) - 2
    print(f"auv-sync compare: wrote {written[-2]}, {written[-1]} and {n_fig} figures in {out / FIGURES_DIR}")
    return 0
