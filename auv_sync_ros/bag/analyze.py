"""Offline analysis of a recorded bag: the same ``metrics.json``, figure set and ``report.md`` as
``auv-sync compare`` (both go through :func:`auv_sync_ros.commands.compare.write_comparison`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from auv_sync_ros.bag.reader import read_trajectory
from auv_sync_ros.errors import BagError


def analyze_bag(bag_dir: str | Path, out_dir: str | Path, *, figures: bool = True) -> dict[str, Any]:
    """Read a bag, compute its metrics and write ``metrics.json``, ``report.md`` and the figures.

    Parameters
    ----------
    bag_dir : path-like
        rosbag2 directory (or its ``.mcap`` file).
    out_dir : path-like
        Output directory (created).
    figures : bool
        Draw the figure set (the slow part); False writes metrics and report only.

    Returns
    -------
    dict
        ``controller``, ``metrics`` (compute_metrics of the run), ``warnings`` (list of str),
        ``partial`` (True if the bag was damaged, e.g. a truncated MCAP read up to its last
        complete chunk), ``samples``, ``files`` (written paths as str), ``report``,
        ``metrics_path`` and ``timings_s`` (read, metrics, write).

    Raises
    ------
    BagError
        If the path is not a bag, or the bag lacks a topic or field the analysis needs.
    """
    from auv_sync_ros.commands.compare import METRICS_NAME, write_comparison
    from auv_sync_ros.core import compute_metrics

    bag = Path(bag_dir)
    t0 = time.perf_counter()
    traj, contents = read_trajectory(bag)
    t1 = time.perf_counter()
    metrics = compute_metrics(traj)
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
        "samples": len(traj.t),
        "files": [str(p) for p in written],
        "report": str(report),
        "metrics_path": str(Path(out_dir) / METRICS_NAME),
        "timings_s": {"read": t1 - t0, "metrics": t2 - t1, "write": t3 - t2},
    }


def _write_without_figures(runs: dict[str, Any], metrics: dict[str, Any], out: Path,
                           source: str) -> list[Path]:
    from auv_sync_ros.analysis.report import write_report
    from auv_sync_ros.commands.compare import METRICS_NAME, metrics_json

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
    return "\n".join([*lines, ", ".join(scalars)])
