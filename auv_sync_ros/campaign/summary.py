"""``summary.md`` and the figures of a finished campaign: statistics per controller, paired comparison.

The per-DOF metrics are summarised through documented aggregates (:data:`AGGREGATES`), each a
function of one row, so a run has one number per aggregate:

* ``settling_time_s``: the largest per-DOF settling time (every DOF within 0.05); null if one never settles;
* ``steady_state_position_error_m`` / ``steady_state_attitude_error_rad``: the largest per-DOF mean |E1|
  of the last 20 s over x, y, z / theta, psi;
* ``peak_force_N`` / ``peak_moment_Nm``: the largest |X|, |Y|, |Z| / |M|, |N| of the slave's command;
* ``total_variation_tau``: the sum over DOFs of the total variation of tau (chatter; equations §8).

Statistics are over the missions that completed (a lost mission has no metrics; its share is in the
success rates). Mean: 95 % t-interval; rates: Clopper-Pearson 95 % interval; paired comparison: the
first controller against each other one on the same run ids, Wilcoxon signed-rank test.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from auv_sync_ros.campaign.spec import CampaignPlan
from auv_sync_ros.campaign.store import write_text
from auv_sync_ros.core import DOF_NAMES

FIGURES = "figures"
SUMMARY = "summary.md"

Column = Callable[[dict[str, np.ndarray]], np.ndarray]


def _agg(metric: str, dofs: Sequence[str], how: str) -> Column:
    def f(cols: dict[str, np.ndarray]) -> np.ndarray:
        a = np.column_stack([cols[f"{metric}.{d}"] for d in dofs])
        if how == "sum":
            return a.sum(axis=1)
        return a.max(axis=1)  # NaN (null) in any DOF stays NaN: "never settled" is not a number

    return f


AGGREGATES: dict[str, tuple[str, Column]] = {
    "settling_time_s": ("settling time, all DOFs (s)", _agg("settling_time_s", DOF_NAMES, "max")),
    "steady_state_position_error_m": (
        "steady-state |E1|, x y z (m)",
        _agg("steady_state_abs_error", DOF_NAMES[:3], "max"),
    ),
    "steady_state_attitude_error_rad": (
        "steady-state |E1|, theta psi (rad)",
        _agg("steady_state_abs_error", DOF_NAMES[3:], "max"),
    ),
    "peak_force_N": ("peak |X|, |Y|, |Z| (N)", _agg("max_abs_wrench_s", DOF_NAMES[:3], "max")),
    "peak_moment_Nm": ("peak |M|, |N| (N m)", _agg("max_abs_wrench_s", DOF_NAMES[3:], "max")),
    "total_variation_tau": (
        "total variation of tau, sum over DOFs",
        _agg("total_variation_tau", DOF_NAMES, "sum"),
    ),
}
"""Aggregate name -> (label, function of the table's columns)."""

RATES = ("completed", "envelope_kept", "settled", "not_saturated", "success")
"""Success rates: mission not lost; envelope kept; every DOF settled; command never at the limit;
success = completed and envelope kept and settled."""


def _float_cols(table: pa.Table) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            out[name] = np.array([np.nan if v is None else float(v) for v in col.to_pylist()])
    return out


def derived(table: pa.Table) -> dict[str, np.ndarray]:
    """Per row: every numeric column, the aggregates, the rates' booleans (as 0/1), ``controller``."""
    cols = _float_cols(table)
    for name, (_, f) in AGGREGATES.items():
        cols[name] = f(cols)
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()])

    def flag(name: str) -> np.ndarray:
        return np.array([bool(v) for v in table.column(name).to_pylist()]) & ok

    cols["completed"] = ok.astype(float)
    cols["envelope_kept"] = flag("envelope_kept").astype(float)
    cols["settled"] = flag("settled").astype(float)
    cols["not_saturated"] = (ok & ~flag("saturated")).astype(float)
    cols["success"] = (flag("envelope_kept") & flag("settled")).astype(float)
    return cols


def _ci_mean(x: np.ndarray) -> tuple[float, float]:
    from scipy import stats

    if x.size < 2 or np.all(x == x[0]):
        m = float(np.mean(x))
        return m, m
    lo, hi = stats.t.interval(0.95, x.size - 1, loc=np.mean(x), scale=stats.sem(x))
    return float(lo), float(hi)


def _rate(k: int, n: int) -> str:
    from scipy import stats

    if n == 0:
        return "n/a"
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    return f"{100 * k / n:.1f} % [{100 * ci.low:.1f}, {100 * ci.high:.1f}] ({k}/{n})"


def _g(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.4g}"


def stats_rows(cols: dict[str, np.ndarray], ctrl: np.ndarray, controllers: Sequence[str]) -> list[list[str]]:
    rows = []
    for name, (label, _) in AGGREGATES.items():
        for c in controllers:
            x = cols[name][(ctrl == c) & (cols["completed"] > 0)]
            n_all = int(np.count_nonzero(ctrl == c))
            x = x[np.isfinite(x)]
            if x.size == 0:
                rows.append([label, c, f"0/{n_all}", "n/a", "n/a", "n/a", "n/a"])
                continue
            lo, hi = _ci_mean(x)
            p5, p50, p95 = np.percentile(x, [5, 50, 95])
            rows.append(
                [
                    label,
                    c,
                    f"{x.size}/{n_all}",
                    _g(p50),
                    f"{_g(p5)} / {_g(p95)}",
                    f"{_g(float(np.mean(x)))} [{_g(lo)}, {_g(hi)}]",
                    _g(float(np.max(x))),
                ]
            )
    return rows


def paired_rows(
    cols: dict[str, np.ndarray], ctrl: np.ndarray, run_id: np.ndarray, controllers: Sequence[str]
) -> list[list[str]]:
    """The first controller against each other one on the same runs (lower is better for every aggregate)."""
    from scipy import stats

    rows = []
    ref = controllers[0]
    for other in controllers[1:]:
        for name, (label, _) in AGGREGATES.items():
            a = dict(zip(run_id[ctrl == ref], cols[name][ctrl == ref], strict=True))
            b = dict(zip(run_id[ctrl == other], cols[name][ctrl == other], strict=True))
            ids = [i for i in a if i in b and math.isfinite(a[i]) and math.isfinite(b[i])]
            if not ids:
                rows.append([label, f"{ref} - {other}", "0", "n/a", "n/a", "n/a"])
                continue
            d = np.array([a[i] - b[i] for i in ids])
            better = float(np.mean(d < 0))
            if np.all(d == 0):
                p = "n/a (all equal)"
            else:
                p = f"{stats.wilcoxon(d).pvalue:.3g}"
            rows.append(
                [
                    label,
                    f"{ref} - {other}",
                    str(len(ids)),
                    _g(float(np.median(d))),
                    f"{100 * better:.1f} %",
                    p,
                ]
            )
    return rows


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def row(cells: Sequence[str]) -> str:  # a label's |X| must not split the cell
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return [row(header), "|" + "---|" * len(header), *(row(r) for r in rows), ""]


LINE_STYLES = ("-", "--", "-.", ":")
LOG_SPAN = 100.0
"""A panel's values go on a log axis when its largest positive value is this many times its smallest."""


def controller_styles(controllers: Sequence[str]) -> dict[str, dict[str, str]]:
    """Controller -> ``{"color", "linestyle"}``, fixed by the controller's place in the campaign.

    Every panel and figure draws a controller with its own style, whether or not the other
    controllers have values there (matplotlib's colour cycle would shift when one is left out);
    the line styles tell apart two controllers whose curves coincide.
    """
    colors = [f"C{k}" for k in range(10)]
    return {
        c: {"color": colors[k % len(colors)], "linestyle": LINE_STYLES[k % len(LINE_STYLES)]}
        for k, c in enumerate(controllers)
    }


def _why_none(name: str, cols: dict[str, np.ndarray], sel: np.ndarray) -> str:
    """Why a controller has no value of aggregate ``name``: its missions were lost, or never settled."""
    n = int(np.count_nonzero(sel))
    lost = int(np.count_nonzero(sel & (cols["completed"] == 0)))
    parts = []
    if n - lost:
        parts.append(f"{'never settled' if name == 'settling_time_s' else 'no value'}, {n - lost}/{n}")
    if lost:
        parts.append(f"lost, {lost}/{n}")
    return "; ".join(parts) or "no mission"


def _use_log(values: Sequence[np.ndarray]) -> bool:
    pos = np.concatenate([v[v > 0] for v in values]) if values else np.empty(0)
    return pos.size > 1 and float(pos.max()) > LOG_SPAN * float(pos.min())


def campaign_figures(cols: dict[str, np.ndarray], ctrl: np.ndarray, plan: CampaignPlan) -> dict[str, Any]:
    """The ECDF and box figures (``{"ecdf": Figure, "box": Figure}``), one panel per aggregate.

    Per panel: each controller in its :func:`controller_styles` style; a controller without a
    value is named in the panel with the reason ("adp: never settled, 1000/1000"); values spanning
    more than :data:`LOG_SPAN` go on a log axis (non-positive ones, which it cannot show, are counted).
    """
    from matplotlib.figure import Figure

    styles = controller_styles(plan.controllers)
    figs = {}
    for kind in ("ecdf", "box"):
        fig = Figure(figsize=(12, 7), layout="constrained")
        axes = fig.subplots(2, 3).ravel()
        for ax, name in zip(axes, AGGREGATES, strict=True):
            data = {c: cols[name][(ctrl == c) & np.isfinite(cols[name])] for c in plan.controllers}
            log = _use_log(list(data.values()))
            notes = [f"{c}: {_why_none(name, cols, ctrl == c)}" for c, x in data.items() if not x.size]
            hidden = sum(int(np.count_nonzero(x <= 0)) for x in data.values()) if log else 0
            if hidden:
                notes.append(f"{hidden} value(s) <= 0 not on the log axis")
            for k, (c, x) in enumerate(data.items()):
                st = styles[c]
                if not x.size:
                    continue
                if kind == "ecdf":
                    xs = np.sort(x)
                    ax.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post",
                            label=f"{c} (n={x.size})", gid=c, **st)  # fmt: skip
                else:
                    line = {"color": st["color"]}
                    shown = x[x > 0] if log and np.any(x > 0) else x
                    b = ax.boxplot([shown], positions=[k + 1], widths=0.6,
                                   boxprops={**line, "linestyle": st["linestyle"]}, whiskerprops=line,
                                   capprops=line, medianprops=line,
                                   flierprops={"markeredgecolor": st["color"]})  # fmt: skip
                    for artists in b.values():
                        for a in artists:
                            a.set_gid(c)
            if kind == "box":
                ax.set_xticks(range(1, len(data) + 1), list(data), rotation=30, ha="right")
                ax.set_xlim(0.4, len(data) + 0.6)
                if log:
                    ax.set_yscale("log")
            else:
                ax.set_ylabel("share of runs")
                if log:
                    ax.set_xscale("log")
                if any(x.size for x in data.values()):
                    ax.legend(fontsize=7, loc="lower right")
            if not any(x.size for x in data.values()):
                notes.insert(0, "no finite value")
            if notes:
                ax.text(0.02, 0.98, "\n".join(notes), ha="left", va="top", fontsize=7,
                        transform=ax.transAxes, gid="missing",
                        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"})  # fmt: skip
            ax.set_title(AGGREGATES[name][0], fontsize=9)
            ax.grid(alpha=0.3)
        fig.suptitle(
            f"{plan.describe}: {plan.n_runs} runs per controller "
            f"({'ECDF' if kind == 'ecdf' else 'box: median, quartiles, 1.5 IQR'})"
        )
        figs[kind] = fig
    return figs


def _figures(
    cols: dict[str, np.ndarray], ctrl: np.ndarray, plan: CampaignPlan, table: pa.Table, out: Path
) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for kind, fig in campaign_figures(cols, ctrl, plan).items():
        path = out / f"{kind}.png"
        fig.savefig(path, dpi=90)
        written.append(path)
    grid = plan.grid_axes
    if len(grid) == 2:
        metric = plan.heatmap or "settling_time_s"
        if metric not in cols:
            metric = "settling_time_s"
        written += _heatmaps(cols, ctrl, plan, table, metric, out)
    return written


def _heatmaps(
    cols: dict[str, np.ndarray], ctrl: np.ndarray, plan: CampaignPlan, table: pa.Table, metric: str, out: Path
) -> list[Path]:
    from matplotlib.figure import Figure

    ax0, ax1 = plan.grid_axes
    key0 = np.array(table.column(ax0.key).to_pylist(), dtype=object)
    key1 = np.array(table.column(ax1.key).to_pylist(), dtype=object)
    written = []
    for c in plan.controllers:
        fig = Figure(figsize=(11, 4.5), layout="constrained")
        for ax, (what, label) in zip(
            fig.subplots(1, 2), (("success", "success rate"), (metric, f"median {metric}")), strict=True
        ):
            z = np.full((len(ax0.args), len(ax1.args)), np.nan)
            for r, v0 in enumerate(ax0.args):
                for k, v1 in enumerate(ax1.args):
                    sel = (ctrl == c) & (key0 == v0) & (key1 == v1)
                    x = cols[what][sel]
                    x = x[np.isfinite(x)]
                    if x.size:
                        z[r, k] = np.mean(x) if what == "success" else np.median(x)
            im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(
                range(len(ax1.args)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ax1.args]
            )
            ax.set_yticks(
                range(len(ax0.args)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ax0.args]
            )
            ax.set_xlabel(ax1.key)
            ax.set_ylabel(ax0.key)
            ax.set_title(f"{c}: {label}")
            for (r, k), v in np.ndenumerate(z):
                ax.text(
                    k,
                    r,
                    "-" if not math.isfinite(v) else f"{v:.3g}",
                    ha="center",
                    va="center",
                    color="w",
                    fontsize=8,
                )
            fig.colorbar(im, ax=ax)
        path = out / f"heatmap_{c}.png"
        fig.savefig(path, dpi=90)
        written.append(path)
    return written


def write_summary(plan: CampaignPlan, table: pa.Table, out: Path) -> list[Path]:
    """Write ``summary.md`` and ``figures/*.png`` of the assembled ``table``; return [summary, *figures]."""
    cols = derived(table)
    ctrl = np.array(table.column("controller").to_pylist())
    run_id = np.array(table.column("run_id").to_pylist())
    figures = _figures(cols, ctrl, plan, table, out / FIGURES)
    lines = [
        f"# Campaign summary: {plan.describe}",
        "",
        f"{plan.n_runs} runs x {len(plan.controllers)} controllers ({', '.join(plan.controllers)}); "
        f"seed {plan.seed}, samples {plan.samples}, grid points {plan.grid_points}; varied: "
        f"{', '.join(f'`{a.key}` ({a.kind})' for a in plan.axes) or 'nothing but the sea seed'}; "
        f"fixed: {', '.join(f'`{f}`' for f in plan.fixed) or 'none'}.",
        f"Run i again alone: `{plan.simulate_command(0, plan.controllers[0])}` (run 0; "
        "`auv-sync campaign SPEC --out DIR --export i` writes its full trajectory and figures).",
        "",
        "## Success rates (95 % Clopper-Pearson interval)",
        "",
        "success = completed (not lost), envelope kept (|s_i| < rho_i throughout) and every DOF settled; "
        "not saturated = the command never reached the wrench limit.",
        "",
    ]
    rate_rows = []
    for c in plan.controllers:
        sel = ctrl == c
        n = int(np.count_nonzero(sel))
        rate_rows.append([c, *(_rate(int(np.sum(cols[r][sel])), n) for r in RATES)])
    lines += _table(["controller", *RATES], rate_rows)
    lines += ["## Per controller (completed missions; aggregates: docs/campaigns.md)", ""]
    lines += _table(
        ["metric", "controller", "n", "median", "5 % / 95 %", "mean [95 % CI]", "max"],
        stats_rows(cols, ctrl, plan.controllers),
    )
    if len(plan.controllers) > 1:
        lines += [
            f"## Paired comparison per run (difference {plan.controllers[0]} - other; lower is better)",
            "",
            "Over the runs where both missions have the value (completed; settled for settling time).",
            "",
        ]
        lines += _table(
            ["metric", "pair", "n", "median difference", f"{plan.controllers[0]} better in", "Wilcoxon p"],
            paired_rows(cols, ctrl, run_id, plan.controllers),
        )
    lost = [
        (int(r), c, m)
        for r, c, s, m in zip(
            run_id, ctrl, table.column("status").to_pylist(), table.column("message").to_pylist(), strict=True
        )
        if s == "lost"
    ]
    if lost:
        lines += ["## Lost missions", "", f"{len(lost)} mission(s) left the model's domain; first ones:", ""]
        lines += [f"- run {r} {c}: {m}" for r, c, m in lost[:10]] + [""]
    lines += ["## Figures", "", *(f"![{p.stem}]({FIGURES}/{p.name})" for p in figures), ""]
    path = out / SUMMARY
    write_text(path, "\n".join(lines))
    return [path, *figures]
