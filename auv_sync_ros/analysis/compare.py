"""What ``auv-sync compare``, ``analyze`` and ``run`` share: runs -> figures, ``report.md``, ``metrics.json``.

* :func:`write_comparison` writes the figure set, ``report.md`` and ``metrics.json`` of one or
  more runs (offline simulations or recorded bags);
* :func:`read_bag_runs` reads recorded runs (:func:`auv_sync_ros.analysis.read.read_trajectory`);
* :func:`analyze_bag` is ``auv-sync analyze``: one bag -> the same outputs as ``compare``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auv_sync_ros.errors import BagError, ConfigError

if TYPE_CHECKING:
    from auv_sync_ros.core.sim import Trajectory

    RunsAndMetrics = tuple[dict[str, Trajectory], dict[str, dict[str, Any]]]

METRICS_NAME = "metrics.json"
FIGURES_DIR = "figures"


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
    from auv_sync_ros.analysis.sea import write_true_vs_measured

    figures = write_figure_set(runs, out / FIGURES_DIR)
    # Under sensor noise the controller acted on what it measured: one figure per run shows both.
    for name, traj in runs.items():
        extra = write_true_vs_measured(name, traj, out / FIGURES_DIR)
        if extra is not None:
            figures.append(extra)
    report = write_report(runs, metrics, out, figures, source)
    path = out / METRICS_NAME
    path.write_text(text, encoding="utf-8")
    return [*figures, report, path]


def read_bag_runs(bags: Sequence[str | os.PathLike[str]], namespace: str | None = None) -> RunsAndMetrics:
    """Read recorded runs and compute their metrics.

    Runs are keyed by their controller name; a second run of the same controller gets
    ``<controller>:<bag name>`` so both stay in the comparison. ``namespace``: the pair's, in
    every bag (default: the one each bag holds; :func:`~auv_sync_ros.analysis.read.read_trajectory`).
    """
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.core import compute_metrics

    runs: dict[str, Trajectory] = {}
    for bag in bags:
        traj, info = read_trajectory(Path(bag), namespace)
        for warning in info.warnings:
            print(f"auv-sync compare: warning: {bag}: {warning}", file=sys.stderr)
        name = traj.controller if traj.controller not in runs else f"{traj.controller}:{Path(bag).name}"
        runs[name] = traj
    return runs, {name: compute_metrics(traj) for name, traj in runs.items()}


def analyze_bag(bag_dir: str | Path, out_dir: str | Path, *, figures: bool = True,
                namespace: str | None = None) -> dict[str, Any]:  # fmt: skip
    """Read a bag, compute its metrics and write ``metrics.json``, ``report.md`` and the figures.

    Parameters
    ----------
    bag_dir : path-like
        rosbag2 directory (or its ``.mcap`` file).
    out_dir : path-like
        Output directory (created).
    figures : bool
        Draw the figure set (the slow part); False writes metrics and report only.
    namespace : str, optional
        The pair's namespace, for a bag that holds several (default: the one it holds).

    Returns
    -------
    dict
        ``controller``, ``metrics`` (compute_metrics of the run), ``warnings`` (list of str),
        ``partial`` (True if the bag was damaged, e.g. a truncated MCAP read up to its last
        complete chunk), ``namespace`` (the pair's, empty for none), ``samples``, ``files``
        (written paths as str), ``report``,
        ``metrics_path`` and ``timings_s`` (read, metrics, write).

    Raises
    ------
    BagError
        If the path is not a bag, or the bag lacks a topic or field the analysis needs.
    """
    from auv_sync_ros.analysis.read import read_trajectory
    from auv_sync_ros.core import compute_metrics

    bag = Path(bag_dir)
    t0 = time.perf_counter()
    traj, contents = read_trajectory(bag, namespace)
    t1 = time.perf_counter()
    scenario = None
    criterion = contents.custom_data.get("docking")
    if criterion:  # a docking mission: the bag carries its criterion (core/metrics.docking_criterion)
        from auv_sync_ros.core.metrics import docking_scenario

        try:
            scenario = docking_scenario(criterion)
        except ConfigError as exc:
            contents.warnings.append(f"{exc}; docking metrics left null")
    metrics = compute_metrics(traj, scenario=scenario)
    t2 = time.perf_counter()
    runs = {traj.controller: traj}
    source = f"recorded bag {bag}" + (" (truncated: complete chunks only)" if contents.truncated else "")
    if figures:
        written = write_comparison(runs, {traj.controller: metrics}, out_dir, source)
    else:
        written = _write_without_figures(runs, {traj.controller: metrics}, Path(out_dir), source)
    t3 = time.perf_counter()
    report = next((p for p in written if p.name == "report.md"), None)
    if report is None:
        raise BagError(f"analysis of {bag} wrote no report.md")
    return {
        "bag": str(bag),
        "controller": traj.controller,
        "metrics": metrics,
        "warnings": list(contents.warnings),
        "partial": contents.truncated,
        "namespace": contents.namespace,
        "samples": len(traj.t),
        "files": [str(p) for p in written],
        "report": str(report),
        "metrics_path": str(Path(out_dir) / METRICS_NAME),
        "timings_s": {"read": t1 - t0, "metrics": t2 - t1, "write": t3 - t2},
    }


def _write_without_figures(runs: dict[str, Any], metrics: dict[str, Any], out: Path,
                           source: str) -> list[Path]:
    from auv_sync_ros.analysis.report import write_report

    text = metrics_json(runs, metrics)
    out.mkdir(parents=True, exist_ok=True)
    report = write_report(runs, metrics, out, [], source)
    path = out / METRICS_NAME
    path.write_text(text, encoding="utf-8")
    return [report, path]


def summary_table(metrics: dict[str, Any]) -> str:
    """A short plain-text table of the headline metrics (for the end of ``auv-sync run``/``analyze``)."""
    dofs = ("x", "y", "z", "theta", "psi")
    rows: list[tuple[str, ...]] = [("metric", *dofs)]

    def fmt(v: Any) -> str:
        return "-" if v is None else f"{v:.4g}"

    for key in ("settling_time_s", "steady_state_abs_error", "max_abs_tau", "max_abs_wrench_s"):
        vals = metrics.get(key)
        if isinstance(vals, list) and len(vals) == len(dofs):
            rows.append((key, *(fmt(v) for v in vals)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    scalars = [f"{k} = {fmt(metrics[k])}" for k in ("max_sliding_ratio", "cost_initial", "cost_final")
               if isinstance(metrics.get(k), (int, float))]
    if "envelope_violations" in metrics:
        scalars.append(f"envelope_violations = {metrics['envelope_violations']}")
    out = [*lines, ", ".join(scalars)]
    if metrics.get("docked") is not None:  # a docking mission
        out.append(f"docked = {metrics['docked']}, docking_time = {fmt(metrics.get('docking_time'))} s, "
                   f"dock_distance = {fmt(metrics.get('dock_distance'))} m, "
                   f"dock_heading_error = {fmt(metrics.get('dock_heading_error'))} rad")
    return "\n".join(out)
