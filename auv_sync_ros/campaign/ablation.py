"""The tables and figure of ``docs/robust-at-sea.md`` from finished campaigns (the harsh ablations).

``python -m auv_sync_ros.campaign.ablation LABEL=DIR [LABEL=DIR ...] [--out FIG.png]`` reads each
campaign directory's ``runs.parquet`` and prints, per (campaign, controller), the completion rate
with its 95 % Clopper-Pearson interval, which vehicle the lost missions lost (AUV-M pitched over on
its own, or AUV-S), and the median of the aggregates of ``campaign/summary.py`` with a 95 %
distribution-free interval of the median (order statistics of the binomial(n, 1/2)). ``--out``
draws the completion rates and median TV per row.

``python -m auv_sync_ros.campaign.ablation --pitch-figure FIG.png [--set KEY=VALUE ...]`` flies the
harsh scenario (with the overrides) with ``osm_adp`` and ``osm_adp_robust`` up to the end or the
loss (``simulate()`` raises at a loss and keeps nothing) and draws AUV-M's pitch, the pitch the link
gives AUV-S, AUV-S's pitch and its pitch moment around the largest |theta_S|.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from auv_sync_ros.campaign.summary import derived

METRICS = ("steady_state_position_error_m", "peak_force_N", "peak_moment_Nm", "total_variation_tau")
HEAD = ("median steady abs(E1) x y z (m)", "median peak force (N)", "median peak moment (N m)",
        "median TV(tau)")  # fmt: skip


def median_ci(x: np.ndarray) -> tuple[float, float, float]:
    """Median and its 95 % interval from order statistics (exact binomial(n, 1/2) ranks)."""
    from scipy import stats

    x = np.sort(x[np.isfinite(x)])
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan
    lo = int(stats.binom.ppf(0.025, n, 0.5))
    hi = min(n - 1, int(n - 1 - lo))
    return float(np.median(x)), float(x[max(lo - 1, 0)]), float(x[hi])


def rate_ci(k: int, n: int) -> tuple[float, float, float]:
    from scipy import stats

    ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    return 100.0 * k / n, 100.0 * ci.low, 100.0 * ci.high


def rows(label: str, directory: Path) -> list[dict[str, object]]:
    table = pq.read_table(directory / "runs.parquet")
    cols = derived(table)
    ctrl = np.array(table.column("controller").to_pylist())
    msg = np.array([m or "" for m in table.column("message").to_pylist()])
    out = []
    for c in dict.fromkeys(ctrl.tolist()):
        sel = ctrl == c
        ok = cols["completed"][sel] > 0
        n, k = int(sel.sum()), int(ok.sum())
        lost = msg[sel][~ok]
        row: dict[str, object] = {"campaign": label, "controller": c, "n": n, "completed": rate_ci(k, n),
                                  "lost_master": int(sum("master" in m for m in lost)),
                                  "lost_slave": int(sum("slave" in m for m in lost))}  # fmt: skip
        for m in METRICS:
            row[m] = median_ci(cols[m][sel][ok])
        out.append(row)
    return out


def markdown(all_rows: Sequence[dict[str, object]]) -> str:
    head = ["campaign", "controller", "completed % [95 % CI]", "lost: AUV-M / AUV-S", *HEAD]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in all_rows:
        c = r["completed"]
        assert isinstance(c, tuple)
        cells = [str(r["campaign"]), str(r["controller"]), f"{c[0]:.1f} [{c[1]:.1f}, {c[2]:.1f}]",
                 f"{r['lost_master']} / {r['lost_slave']}"]  # fmt: skip
        for m in METRICS:
            v = r[m]
            assert isinstance(v, tuple)
            cells.append(f"{v[0]:.4g} [{v[1]:.4g}, {v[2]:.4g}]")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(all_rows: Sequence[dict[str, object]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['campaign']}\n{r['controller']}" for r in all_rows]
    y = np.arange(len(all_rows))[::-1]
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.38 * len(all_rows) + 1.2), sharey=True)
    panels = ((axes[0], "completed", "completed (%) [95 % CI]", False),
              (axes[1], "total_variation_tau", "median TV(tau) [95 % CI]", True))  # fmt: skip
    for ax, key, title, log in panels:
        v = np.array([r[key] for r in all_rows], dtype=float)
        ax.errorbar(v[:, 0], y, xerr=[v[:, 0] - v[:, 1], v[:, 2] - v[:, 0]], fmt="o", capsize=3)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        if log:
            ax.set_xscale("log")
    axes[0].axvline(99.0, color="r", linewidth=0.8, linestyle="--")
    axes[0].set_yticks(y, labels, fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fly(sc: Any, controller: str) -> tuple[np.ndarray, str | None]:
    """The closed loop of ``simulate()``, recorded until the end or the loss: rows of
    ``t, theta_M, theta_M given, theta_S, M`` and the loss message (None: completed)."""
    from auv_sync_ros.core.link import MasterChannel, needs_channel
    from auv_sync_ros.core.sim import mission_setup
    from auv_sync_ros.core.vehicle import plant_step
    from auv_sync_ros.errors import ModelError

    ctrl, sea_m, sea_s, _ = mission_setup(sc, controller)
    xm, xs, dt, sub = sc.x0_master, sc.x0_slave, sc.dt, sc.plant_substeps
    state = ctrl.initial_state()
    ch = MasterChannel.for_config(sc) if needs_channel(sc) else None
    rows = []
    for k in range(sc.steps + 1):
        ym = sea_m.measure(k, xm) if sea_m is not None else xm
        ys = sea_s.measure(k, xs) if sea_s is not None else xs
        if ch is None:
            res, seen = ctrl.step(k * dt, ym, ys, state), ym
        else:
            c = ch.step(k, ym)
            res, seen = ctrl.step(k * dt, c.x, ys, state, master_accel=c.accel), c.x
        rows.append((k * dt, xm[3], seen[3], xs[3], res.wrench[3]))
        try:
            xm = sea_m.step(k, xm, sc.master_input, sc.master, sub) if sea_m else plant_step(
                k * dt, xm, sc.master_input, sc.master, dt, sub)
            xs = sea_s.step(k, xs, res.wrench, sc.slave, sub) if sea_s else plant_step(
                k * dt, xs, res.wrench, sc.slave, dt, sub)
        except ModelError as exc:
            return np.array(rows), str(exc)
        state = res.state
    return np.array(rows), None


def pitch_figure(overrides: Sequence[str], path: Path) -> str:
    """The pitch-loss figure (module docstring); returns one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from auv_sync_ros.config import load_scenario

    sc = load_scenario(None, overrides, "harsh")
    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex="col")
    lines = []
    w = slice(0, 0)
    for col, name in enumerate(("osm_adp", "osm_adp_robust")):
        a, lost = fly(sc, name)
        k = int(np.argmax(np.abs(a[:, 3])))
        if col == 0:  # both around the paper's controller's worst pitch: the same sea, the same moment
            w = slice(max(0, k - 600), k + 150)
        t = a[w, 0]
        ax = axes[0, col]
        ax.plot(t, np.degrees(a[w, 1]), label="AUV-M pitch (true)")
        ax.plot(t, np.degrees(a[w, 2]), "--", label="AUV-M pitch as the link gives it")
        ax.plot(t, np.degrees(a[w, 3]), label="AUV-S pitch")
        ax.axhline(85.0, color="r", linewidth=0.8)
        ax.axhline(-85.0, color="r", linewidth=0.8)
        ax.set_ylabel("deg")
        ax.set_title(f"{name}: {'lost: ' + lost if lost else 'completed'}"[:90], fontsize=8)
        ax.legend(fontsize=7)
        axes[1, col].plot(t, a[w, 4])
        axes[1, col].set_ylabel("pitch moment M (N m)")
        axes[1, col].set_xlabel("t (s)")
        th_s = np.degrees(np.max(np.abs(a[:, 3])))
        lines.append(f"{name}: max |theta_S| {th_s:.1f} deg at t = {a[k, 0]:.2f} s, "
                     f"max |theta_M| {np.degrees(np.max(np.abs(a[:, 1]))):.1f} deg, max |theta_M given| "
                     f"{np.degrees(np.max(np.abs(a[:, 2]))):.1f} deg; {lost or 'completed'}")  # fmt: skip
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.campaign.ablation", description=__doc__)
    ap.add_argument("campaigns", nargs="*", metavar="LABEL=DIR")
    ap.add_argument("--out", type=Path, help="figure file (png)")
    ap.add_argument("--pitch-figure", type=Path, help="the pitch-loss figure of one harsh mission (png)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override of harsh")
    a = ap.parse_args(argv)
    if a.pitch_figure is not None:
        print(pitch_figure(a.set, a.pitch_figure))
        return 0
    all_rows: list[dict[str, object]] = []
    for spec in a.campaigns:
        label, sep, d = spec.partition("=")
        if not sep or not (Path(d) / "runs.parquet").is_file():
            print(f"ablation: {spec}: expected LABEL=DIR with DIR/runs.parquet", file=sys.stderr)
            return 2
        all_rows += rows(label, Path(d))
    print(markdown(all_rows))
    if a.out is not None:
        figure(all_rows, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
