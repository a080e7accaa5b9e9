"""`auv-sync compare`: OSM-ADP against ADP, as the paper's figure set, report.md and metrics.json.

Without bag arguments both controllers are simulated offline on the same scenario
(:func:`auv_sync_ros.core.simulate`); with two rosbag2 directories the recorded runs are read with
:func:`auv_sync_ros.bag.reader.read_trajectory` instead. Either way :func:`write_comparison` writes
the outputs, and every input is checked before the first file is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auv_sync_ros.errors import ConfigError

# The heavy imports (matplotlib, the core) are inside the functions: cli.py imports every command
# module to build its parser, and `auv-sync --help` should not pay for matplotlib.
if TYPE_CHECKING:
    from auv_sync_ros.core.scenario import Scenario
    from auv_sync_ros.core.sim import Trajectory

    RunsAndMetrics = tuple[dict[str, Trajectory], dict[str, dict[str, Any]]]

NAME = "compare"
HELP = ("run OSM-ADP and ADP offline on one scenario (or read two bags) and write the paper's figure "
        "set, report.md and metrics.json")

CONTROLLERS = ("osm_adp", "adp")
"""Controllers compared offline, in column order."""

METRICS_NAME = "metrics.json"
FIGURES_DIR = "figures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="*", metavar="BAG",
                        help="two rosbag2 directories to compare instead of simulating")
    parser.add_argument("--config", metavar="FILE",
                        help="scenario YAML (default: the paper's scenario, config/paper_scenario.yaml)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario key, e.g. --set osm_adp.rho_inf=0.15 (repeatable)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="simulated duration in s (default: the scenario's, 200 s in the paper)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="output directory (created): report.md, metrics.json, figures/*.png")


def metrics_json(runs: Mapping[str, Trajectory], metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """``metrics.json`` text: ``{name: metrics}`` in the order of ``runs``.

    Raises
    ------
    ConfigError
        If a run has no metrics or a value is not JSON (NaN and inf are refused: the schema uses null).
    """
    for name in runs:
        if name not in metrics:
            raise ConfigError("metrics", f"no metrics for run {name!r}")
    try:
        text = json.dumps({n: metrics[n] for n in runs}, indent=2, allow_nan=False, default=_numpy_scalar)
    except (TypeError, ValueError) as exc:
        raise ConfigError("metrics", f"not valid JSON ({exc})") from None
    return text + "\n"


def _numpy_scalar(value: Any) -> Any:
    # compute_metrics returns Python floats; numpy scalars or arrays from other producers are accepted too.
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def write_comparison(
    runs: Mapping[str, Trajectory],
    metrics: Mapping[str, Mapping[str, Any]],
    out_dir: str | os.PathLike[str],
    source: str,
) -> list[Path]:
    """Write the figure set, ``report.md`` and ``metrics.json`` of the given runs.

    Parameters
    ----------
    runs : Mapping[str, Trajectory]
        Runs keyed by controller name (``osm_adp``, ``adp``); one run also works.
    metrics : Mapping[str, dict]
        The ``metrics.json`` dictionary of each run (:func:`auv_sync_ros.core.compute_metrics`).
    out_dir : path-like
        Output directory, created if missing; figures go to ``out_dir/figures``.
    source : str
        Where the runs come from, for the report header.

    Returns
    -------
    list of Path
        Every written file: the figures, then ``report.md``, then ``metrics.json``.

    Raises
    ------
    ConfigError
        On unusable runs, metrics or output directory; raised before anything is written.
    """
    from auv_sync_ros.analysis.figures import check_out_dir, check_runs, write_figure_set
    from auv_sync_ros.analysis.report import write_report

    check_runs(runs)
    text = metrics_json(runs, metrics)
    out = check_out_dir(out_dir)
    figures = write_figure_set(runs, out / FIGURES_DIR)
    report = write_report(runs, metrics, out, figures, source)
    path = out / METRICS_NAME
    path.write_text(text, encoding="utf-8")
    return [*figures, report, path]


def simulate_runs(scenario: Scenario, controllers: Sequence[str] = CONTROLLERS) -> RunsAndMetrics:
    """Simulate each controller on ``scenario``: the trajectories and their metrics (with wall time)."""
    from auv_sync_ros.core import compute_metrics, timed_simulate

    runs: dict[str, Trajectory] = {}
    metrics: dict[str, dict[str, Any]] = {}
    for name in controllers:
        traj, wall = timed_simulate(scenario, name)
        runs[name] = traj
        metrics[name] = compute_metrics(traj, wall_time_s=wall)
        print(f"auv-sync compare: {name}: {scenario.duration:g} s simulated in {wall:.2f} s", file=sys.stderr)
    return runs, metrics


def read_bag_runs(bags: Sequence[str | os.PathLike[str]]) -> RunsAndMetrics:
    """Read recorded runs and compute their metrics.

    Runs are keyed by their controller name; a second run of the same controller gets
    ``<controller>:<bag name>`` so both stay in the comparison.
    """
    from auv_sync_ros.core import compute_metrics

    try:
        from auv_sync_ros.bag.reader import read_trajectory
    except ModuleNotFoundError as exc:
        if exc.name != "auv_sync_ros.bag.reader":
            raise
        raise ConfigError("BAG", "reading bags needs auv_sync_ros.bag.reader (not in this build)") from None
    runs: dict[str, Trajectory] = {}
    for bag in bags:
        got: Any = read_trajectory(Path(bag))
        # The contract says read_trajectory -> Trajectory; the reader returns (Trajectory, BagContents)
        # with the bag's warnings. Accept both until the two agree.
        traj, contents = got if isinstance(got, tuple) else (got, None)
        for warning in getattr(contents, "warnings", ()):
            print(f"auv-sync compare: warning: {bag}: {warning}", file=sys.stderr)
        name = traj.controller if traj.controller not in runs else f"{traj.controller}:{Path(bag).name}"
        runs[name] = traj
    return runs, {name: compute_metrics(traj) for name, traj in runs.items()}


def _load_scenario(args: argparse.Namespace) -> Scenario:
    from auv_sync_ros.config import load_scenario

    scenario = load_scenario(args.config, args.overrides)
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
    from auv_sync_ros.analysis.figures import check_out_dir

    out = check_out_dir(args.out)
    if args.bags:
        if len(args.bags) != 2:
            raise ConfigError("BAG", f"give two bags to compare (or none to simulate), got {len(args.bags)}")
        if args.config is not None or args.overrides or args.duration is not None:
            raise ConfigError("--config/--set/--duration", "apply to the offline simulation, not to bags")
        runs, metrics = read_bag_runs(args.bags)
        source = "recorded bags: " + ", ".join(str(Path(b)) for b in args.bags)
    else:
        scenario = _load_scenario(args)
        runs, metrics = simulate_runs(scenario)
        what = f"scenario file {args.config}" if args.config else "the paper's scenario"
        sets = f", overrides {' '.join(args.overrides)}" if args.overrides else ""
        source = (f"offline simulation (auv_sync_ros.core.simulate) of {what}{sets}; "
                  f"duration {scenario.duration:g} s, dt {scenario.dt:g} s")
    written = write_comparison(runs, metrics, out, source)
    for name, m in metrics.items():
        settling = " ".join(_num(v) for v in m.get("settling_time_s") or [])
        print(f"{name}: U(0) = {_num(m.get('cost_initial'))}, U(end) = {_num(m.get('cost_final'))}, "
              f"settling time x y z theta psi = {settling} s")
    n_fig = len(written) - 2
    print(f"auv-sync compare: wrote {written[-2]}, {written[-1]} and {n_fig} figures in {out / FIGURES_DIR}")
    return 0
