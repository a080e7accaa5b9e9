"""The table and figure of docs/thrusters.md ("Campaign") from a finished run of
``config/campaigns/thruster_failures.yaml``:

    nice -n 5 auv-sync campaign config/campaigns/thruster_failures.yaml --out DIR --workers 1
    nice -n 5 .venv/bin/python tools/thruster_failures_table.py DIR [FIGURE.png]

A failure run is the nominal run (same allocation, same initial offset, same sea seed) up to the
failure time (>= 25 s), so its envelope violations after the failure are its violations minus the
nominal run's; this script flies those nominal runs (one per allocation and sample, ``simulate()``)
and checks that they violate the envelope only before the earliest failure time.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
from scipy import stats

from auv_sync_ros.config import load_layout, load_scenario
from auv_sync_ros.core import simulate


def _nominal(rows: list[dict[str, Any]], samples: int) -> dict[tuple[str, int], tuple[int, float]]:
    """``(allocation, sample) -> (violations, last violation time)`` of the runs without a failure."""
    out = {}
    for r in rows:
        key = (r["thrusters.allocation"], r["run_id"] % samples)
        if key in out:
            continue
        ov = ["thrusters.layout=paper_six", f"duration={r['duration_s']:g}",
              f"thrusters.allocation={key[0]}", f"slave.eta0[0]={r['slave.eta0[0]']!r}",
              f"slave.eta0[1]={r['slave.eta0[1]']!r}", f"seed={r['seed']}"]  # fmt: skip
        tr = simulate(load_scenario(None, ov, "nominal"))
        bad = np.any(np.abs(tr.s) / tr.rho >= 1.0, axis=1)
        out[key] = (int(bad.sum()), float(tr.t[bad].max()) if bad.any() else -1.0)
    return out


def _cp(k: int, n: int) -> str:
    lo = stats.beta.ppf(0.025, k, n - k + 1) if k > 0 else 0.0
    hi = stats.beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
    return f"{k}/{n} = {100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def _t(x: list[float]) -> str:
    a = np.asarray(x, dtype=float)
    h = stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / np.sqrt(len(a))
    return f"{a.mean():.0f} [{a.mean() - h:.0f}, {a.mean() + h:.0f}]"


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    samples = int(json.loads((out / "campaign.json").read_text())["spec"].get("samples", 1))
    names = [t.name for t in load_layout("paper_six").thrusters]
    for r in rows:
        if r["status"] != "ok":
            raise SystemExit(f"run {r['run_id']} was lost ({r['message']}): not handled here")
        idx, rest = r["thrusters.failures"].split("@")
        r["idx"], r["tf"], r["j"] = int(idx), float(rest.split(":")[0]), r["run_id"] % samples
        r["pos"] = max(r[f"steady_state_abs_error.{d}"] for d in "xyz")
        r["att"] = max(r[f"steady_state_abs_error.{d}"] for d in ("theta", "psi"))
    nominal = _nominal(rows, samples)
    first = min(r["tf"] for r in rows)
    late = {k: v for k, v in nominal.items() if v[1] >= first}
    if late:
        raise SystemExit(f"nominal runs violate the envelope after {first:g} s: {late}")
    for r in rows:
        r["after"] = r["envelope_violations"] - nominal[(r["thrusters.allocation"], r["j"])][0]
    print("nominal runs (violations, last violation s):", nominal)
    methods = ("constrained", "pinv")

    def cell(sel: list[dict[str, Any]]) -> str:
        sel = sorted(sel, key=lambda r: r["j"])
        kept = sum(r["after"] == 0 for r in sel)
        after = "/".join(str(r["after"]) for r in sel)
        pos = "/".join(f"{r['pos']:.3g}" for r in sel)
        att = "/".join(f"{r['att']:.3g}" for r in sel)
        return (
            f"{kept}/{len(sel)} ({after}) | {pos} | {att} | {np.mean([r['thrust_used_Ns'] for r in sel]):.0f}"
        )

    head = "kept (viol. after) | ss pos m | ss att rad | thrust N s"
    print(f"| dead | at s | constrained: {head} | pinv: {head} |")
    print("|---|---|" + "---|" * 8)
    times = sorted({r["tf"] for r in rows})
    for i in sorted({r["idx"] for r in rows}):
        for tf in times:
            cells = [cell([r for r in rows if (r["idx"], r["tf"], r["thrusters.allocation"]) == (i, tf, m)])
                     for m in methods]  # fmt: skip
            print(f"| {i} {names[i]} | {tf:g} | {cells[0]} | {cells[1]} |")
    print("\n| allocation | envelope kept after the failure (95 % Clopper-Pearson) | thrust used N s, mean "
          "[95 % t] | ss pos m, median | ss att rad, median |")  # fmt: skip
    print("|---|---|---|---|---|")
    for m in methods:
        s = [r for r in rows if r["thrusters.allocation"] == m]
        kept, used = _cp(sum(r["after"] == 0 for r in s), len(s)), _t([r["thrust_used_Ns"] for r in s])
        pos, att = np.median([r["pos"] for r in s]), np.median([r["att"] for r in s])
        print(f"| {m} | {kept} | {used} | {pos:.3g} | {att:.3g} |")
    pair = {(r["thrusters.failures"], r["j"]): r for r in rows if r["thrusters.allocation"] == "pinv"}
    d = np.array([r["thrust_used_Ns"] - pair[(r["thrusters.failures"], r["j"])]["thrust_used_Ns"]
                  for r in rows if r["thrusters.allocation"] == "constrained"])  # fmt: skip
    w = stats.wilcoxon(d)
    print(f"\nthrust used, constrained - pinv on the same run: median {np.median(d):.0f} N s, lower in "
          f"{np.mean(d < 0) * 100:.0f} % of runs, Wilcoxon p = {w.pvalue:.3g}")  # fmt: skip
    if len(argv) > 1:
        _figure(rows, names, times, methods, Path(argv[1]))
    return 0


def _figure(rows: list[dict[str, Any]], names: list[str], times: list[float], methods: tuple[str, ...],
            path: Path) -> None:  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4), constrained_layout=True)
    style = {"constrained": ("C0", "o"), "pinv": ("C3", "s")}
    for ax, key, label in ((axes[0], "pos", "steady-state |E1| x y z (m)"),
                           (axes[1], "att", "steady-state |E1| theta psi (rad)")):  # fmt: skip
        for m in methods:
            c, mk = style[m]
            for k, tf in enumerate(times):
                sel = [r for r in rows if r["thrusters.allocation"] == m and r["tf"] == tf]
                x = [r["idx"] + (k - 1) * 0.12 + (0.04 if m == "pinv" else -0.04) for r in sel]
                filled = [r["after"] == 0 for r in sel]
                ax.scatter(x, [r[key] for r in sel], s=18, marker=mk, edgecolors=c,
                           facecolors=[c if f else "none" for f in filled],
                           label=m if k == 0 else None)  # fmt: skip
        ax.set_yscale("log")
        ax.set_xticks(range(len(names)), names, rotation=25, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, title="filled: envelope kept", title_fontsize=7)
    fig.suptitle("paper_six, one thruster dead at 25 / 50 / 100 s (left to right), 2 offsets", fontsize=9)
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
