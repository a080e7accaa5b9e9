"""The paper's figure set (Chai et al. 2025, Figs. 4-19) as PNG files, for one or more runs overlaid.

Every figure is drawn on a bare :class:`matplotlib.figure.Figure` (Agg canvas): no pyplot state, no
display, safe to call from any process. Long runs are decimated for *plotting only* with a min/max
envelope per bucket, so peaks and chattering stay visible while a 200-s run at 100 Hz costs a few
thousand points per line; metrics are always computed from the full-rate arrays elsewhere.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from auv_sync_ros.core.vehicle import DOF_NAMES
from auv_sync_ros.errors import ConfigError

if TYPE_CHECKING:
    from auv_sync_ros.core.sim import Trajectory

CONTROLLER_LABELS = {"osm_adp": "OSM-ADP", "adp": "ADP", "osm_adp_sampled": "OSM-ADP (sampled)",
                     "osm_adp_fixed": "OSM-ADP (k1 = 0)", "osm_adp_noppc": "OSM-ADP (no PPC)",
                     "pid": "PID", "smc": "SMC"}  # fmt: skip
"""Display names of the known controllers; other run names are shown as given."""

_CONTROLLER_COLORS = {"osm_adp": "tab:blue", "adp": "tab:red", "osm_adp_sampled": "tab:cyan",
                      "osm_adp_fixed": "tab:olive", "osm_adp_noppc": "tab:pink", "pid": "tab:green",
                      "smc": "tab:purple"}  # fmt: skip
_OTHER_COLORS = ("tab:orange", "tab:brown", "tab:gray", "gold", "navy")
# zorder: drawn above the slaves, which lie on top of the master once synchronized.
_MASTER_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.2, "zorder": 3}

MAX_PLOT_POINTS = 2000
"""Upper bound of points per plotted line (min/max decimation)."""

ZOOM_S = 20.0
"""Length of the transient zoom column of the time-series figures (s)."""

DPI = 100
NED_NOTE = "NED earth frame: z (ζ) positive down"

_EARTH_POS = ("ξ = x (north) [m]", "η = y (east) [m]", "ζ = z (down) [m]")
_ATT = ("θ pitch [rad]", "ψ yaw, unwrapped [rad]")

# Array fields the figures and the report read, with their number of columns (None = 1-D, -1 = any).
_FIELDS: dict[str, int | None] = {
    "t": None,
    "eta_m": 5,
    "nu_m": 5,
    "eta_s": 5,
    "nu_s": 5,
    "e1": 5,
    "e2": 5,
    "tau": 5,
    "wrench_s": 5,
    "s": 5,
    "rho": 5,
    "weights": -1,
    "cost": None,
    "guard": None,
}


# --------------------------------------------------------------------------------------------------
# Input checks and helpers


def check_runs(runs: Mapping[str, Trajectory]) -> None:
    """Reject runs the figures or the report cannot use, with one line naming the run and the field.

    Raises
    ------
    ConfigError
        If ``runs`` is empty, or a run lacks a field or has a field of the wrong shape.
    """
    if not runs:
        raise ConfigError("runs", "at least one run is needed to draw figures")
    for name, traj in runs.items():
        t = np.asarray(getattr(traj, "t", None), dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ConfigError(f"runs[{name}].t", "must be a 1-D time vector with at least 2 samples")
        for field, width in _FIELDS.items():
            if not hasattr(traj, field):
                raise ConfigError(f"runs[{name}].{field}", "missing (not a Trajectory)")
            arr = np.asarray(getattr(traj, field))
            if width is None:
                ok = arr.shape == t.shape
            else:
                ok = arr.ndim == 2 and arr.shape[0] == t.size and (width < 0 or arr.shape[1] == width)
            if not ok:
                want = f"({t.size},)" if width is None else f"({t.size}, {width if width > 0 else 'n'})"
                raise ConfigError(f"runs[{name}].{field}", f"has shape {arr.shape}, expected {want}")


def check_out_dir(out_dir: str | os.PathLike[str], key: str = "--out") -> Path:
    """Check that ``out_dir`` is, or can be created as, a writable directory; create nothing.

    Parameters
    ----------
    out_dir : path-like
        Directory the outputs go to.
    key : str
        Name of the option reported in the error.

    Returns
    -------
    Path
        ``out_dir`` as a Path.

    Raises
    ------
    ConfigError
        If ``out_dir`` is a file, or neither it nor its nearest existing parent is writable.
    """
    path = Path(out_dir)
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ConfigError(key, f"{probe} exists and is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(key, f"{probe} is not writable")
    return path


def label_of(name: str) -> str:
    """Display label of a run: the controller's paper name if known, else the run name."""
    return CONTROLLER_LABELS.get(name, name)


def _colors(names: Sequence[str]) -> dict[str, str]:
    others = iter(_OTHER_COLORS * (1 + len(names) // len(_OTHER_COLORS)))
    return {n: _CONTROLLER_COLORS.get(n) or next(others) for n in names}


def decimate_indices(y: np.ndarray, max_points: int = MAX_PLOT_POINTS) -> np.ndarray:
    """Indices of a min/max envelope decimation of ``y`` along axis 0.

    The rows are split into ``max_points // (2 m)`` consecutive buckets; each keeps the index of
    the minimum and of the maximum of every column, so a chattering or spiky signal keeps its
    visible extent, which a plain stride would alias away.

    Parameters
    ----------
    y : ndarray, shape (n,) or (n, m)
        Samples.
    max_points : int
        Upper bound of the number of indices returned, plus the two ends (if ``max_points >= 2 m``).

    Returns
    -------
    ndarray of int
        Sorted unique indices, always including the first and last sample.
    """
    n = y.shape[0]
    if n <= max_points:
        return np.arange(n)
    cols = y.reshape(n, -1)
    n_buckets = max(max_points // (2 * cols.shape[1]), 1)
    size = -(-n // n_buckets)
    # Pad with copies of the last row so every sample is in a bucket; a pick inside the padding
    # has the last row's value, so clamping it to n - 1 keeps the extreme.
    body = np.pad(cols, ((0, n_buckets * size - n), (0, 0)), mode="edge").reshape(n_buckets, size, -1)
    offsets = (np.arange(n_buckets) * size)[:, None]
    picks = [np.array([0, n - 1])]
    picks.append((np.argmin(body, axis=1) + offsets).ravel())
    picks.append((np.argmax(body, axis=1) + offsets).ravel())
    return np.unique(np.minimum(np.concatenate(picks), n - 1))


def _plot(ax: Axes, t: np.ndarray, y: np.ndarray, t_max: float | None = None, **kw: Any) -> None:
    """Plot ``y(t)`` decimated, optionally only for ``t <= t_max``."""
    if t_max is not None:
        stop = int(np.searchsorted(t, t_max, side="right"))
        t, y = t[:stop], y[:stop]
    idx = decimate_indices(y)
    ax.plot(t[idx], y[idx], **kw)


def _columns(runs: Mapping[str, Trajectory]) -> list[float | None]:
    """End time of each figure column: the whole run, plus a zoom on the transient if the run is long.

    Synchronization happens in the first seconds of a 200-s run; on the full time axis it is a
    vertical line, so the time-series figures get a second column with the first ZOOM_S seconds.
    """
    t_end = max(float(r.t[-1]) for r in runs.values())
    return [None, ZOOM_S] if t_end > 1.5 * ZOOM_S else [None]


def _same_master(runs: Mapping[str, Trajectory]) -> bool:
    """True if every run has the same master motion (then it is drawn once)."""
    first = next(iter(runs.values()))
    return all(
        np.shape(r.eta_m) == np.shape(first.eta_m) and np.allclose(r.eta_m, first.eta_m, equal_nan=True)
        for r in runs.values()
    )


def _masters(runs: Mapping[str, Trajectory]) -> list[tuple[str, Trajectory]]:
    """(label, run) pairs whose master is drawn: one if all masters agree, else one per run."""
    if _same_master(runs):
        return [("AUV-M", next(iter(runs.values())))]
    return [(f"AUV-M ({label_of(n)})", r) for n, r in runs.items()]


def _style(ax: Axes) -> None:
    """Grid and a few ticks: tick objects dominate matplotlib's drawing time, and 5-6 read better."""
    ax.xaxis.set_major_locator(MaxNLocator(6))
    ax.yaxis.set_major_locator(MaxNLocator(5))
    ax.grid(True, alpha=0.3)


def _margins(fig: Figure, *, top: float = 0.75, bottom: float = 0.55, left: float = 0.85, right: float = 0.2,
             hspace: float = 0.12, wspace: float = 0.2) -> None:
    """Fixed margins in inches (top/bottom/left/right); hspace/wspace as fractions of an axes.

    Fixed margins rather than a layout engine: constrained layout doubles the drawing cost of
    every figure, and these figures have a regular grid whose label sizes are known.
    """
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        hspace=hspace, wspace=wspace)


# --------------------------------------------------------------------------------------------------
# Figure builders: each takes the runs and returns a finished Figure.


def _fig_trajectory_3d(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    fig = Figure(figsize=(8, 6.5))
    ax: Any = fig.add_subplot(projection="3d")
    for name, r in runs.items():
        idx = decimate_indices(r.eta_s[:, :3])
        ax.plot(*r.eta_s[idx, :3].T, color=colors[name], label=f"AUV-S ({label_of(name)})", linewidth=1.2)
        ax.scatter(*r.eta_s[0, :3], color=colors[name], marker="o", s=25)
    # The master last: once synchronized the slaves lie on top of it and would hide it.
    for label, r in _masters(runs):
        idx = decimate_indices(r.eta_m[:, :3])
        ax.plot(*r.eta_m[idx, :3].T, label=label, **_MASTER_STYLE)
        ax.scatter(*r.eta_m[0, :3], color="black", marker="o", s=25)
    ax.set_xlabel("ξ = x (north) [m]")
    ax.set_ylabel("η = y (east) [m]")
    ax.set_zlabel("ζ = z (down) [m]")
    # NED: z grows downwards; inverting the axis draws deeper points lower.
    ax.invert_zaxis()
    ax.legend(loc="upper left")
    fig.suptitle(f"Fig. 4  Trajectories of AUV-M and AUV-S (o = start)\n"
                 f"{NED_NOTE}; ζ axis inverted, up is up")
    _margins(fig, top=0.5, bottom=0.1, left=0.1, right=0.3)
    return fig


def _fig_planes(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    fig = Figure(figsize=(12, 5))
    ax_a, ax_b = fig.subplots(1, 2)
    for ax, col, ylabel in ((ax_a, 1, _EARTH_POS[1]), (ax_b, 2, _EARTH_POS[2])):
        for name, r in runs.items():
            idx = decimate_indices(r.eta_s[:, [0, col]])
            ax.plot(r.eta_s[idx, 0], r.eta_s[idx, col], color=colors[name],
                    label=f"AUV-S ({label_of(name)})", linewidth=1.2)
            ax.plot(r.eta_s[0, 0], r.eta_s[0, col], "o", color=colors[name])
        for label, r in _masters(runs):
            idx = decimate_indices(r.eta_m[:, [0, col]])
            ax.plot(r.eta_m[idx, 0], r.eta_m[idx, col], label=label, **_MASTER_STYLE)
            ax.plot(r.eta_m[0, 0], r.eta_m[0, col], "o", color="black")
        ax.set_xlabel(_EARTH_POS[0])
        ax.set_ylabel(ylabel)
        _style(ax)
    ax_b.invert_yaxis()  # z down: deeper is lower on the page
    ax_a.set_title("(a) ξ-η view (plan, o = start)")
    ax_b.set_title("(b) ξ-ζ view (side; ζ axis inverted, up is up)")
    ax_a.legend(loc="best")
    fig.suptitle(f"Fig. 5  Position views   ({NED_NOTE})")
    _margins(fig, top=0.8, wspace=0.25)
    return fig


def _fig_timeseries(
    runs: Mapping[str, Trajectory],
    colors: dict[str, str],
    *,
    field: str,
    cols: Sequence[int],
    ylabels: Sequence[str],
    title: str,
    master_field: str | None = None,
    zero_line: bool = False,
) -> Figure:
    """Rows = DOFs; per run the slave (or error) signal, optionally the master; whole run and zoom columns."""
    limits = _columns(runs)
    zoom = len(limits) > 1
    n_cols = len(limits)
    fig = Figure(figsize=(7 + 4.5 * (n_cols - 1), 1.0 + 2.1 * len(cols)))
    axes = np.atleast_2d(np.asarray(fig.subplots(len(cols), n_cols, sharex="col", squeeze=False)))
    for row, (col, ylabel) in enumerate(zip(cols, ylabels, strict=True)):
        for c in range(n_cols):
            ax = axes[row, c]
            t_max = limits[c]
            if master_field is not None:
                for label, r in _masters(runs):
                    _plot(ax, r.t, np.asarray(getattr(r, master_field))[:, col], t_max, label=label,
                          **_MASTER_STYLE)
            for name, r in runs.items():
                who = f"AUV-S ({label_of(name)})" if master_field is not None else label_of(name)
                _plot(ax, r.t, np.asarray(getattr(r, field))[:, col], t_max, color=colors[name],
                      label=who, linewidth=1.1)
            if zero_line:
                ax.axhline(0.0, color="grey", linewidth=0.6)
            _style(ax)
            if c == 0:
                ax.set_ylabel(ylabel)
        if row == 0:
            axes[0, 0].legend(loc="best", fontsize="small")
            if zoom:
                axes[0, 1].set_title(f"first {ZOOM_S:g} s")
    for c in range(n_cols):
        axes[-1, c].set_xlabel("t [s]")
    fig.suptitle(title)
    _margins(fig, top=0.75 if zoom else 0.55, wspace=0.15)
    return fig


def _fig_peak_wrench(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    fig = Figure(figsize=(10, 4.5))
    ax_f, ax_m = fig.subplots(1, 2, width_ratios=[3, 2])
    names = list(runs)
    width = 0.8 / len(names)
    for ax, cols, ticks, unit in ((ax_f, [0, 1, 2], ["X", "Y", "Z"], "N"), (ax_m, [3, 4], ["M", "N"], "N·m")):
        base = np.arange(len(cols), dtype=float)
        for k, name in enumerate(names):
            peak = np.nanmax(np.abs(np.asarray(runs[name].wrench_s)[:, cols]), axis=0)
            bars = ax.bar(base + (k - (len(names) - 1) / 2) * width, peak, width, color=colors[name],
                          label=label_of(name))
            ax.bar_label(bars, fmt="%.4g", fontsize="small")
        ax.set_xticks(base, ticks)
        ax.set_ylabel(f"max |wrench| [{unit}]")
        ax.grid(True, axis="y", alpha=0.3)
        ax.margins(y=0.15)
    ax_f.set_title("forces (body frame)")
    ax_m.set_title("torques (pitch M, yaw N)")
    ax_f.legend(loc="best")
    fig.suptitle("Fig. 16  Peak |force| and |torque| commanded to AUV-S")
    _margins(fig, top=0.8, wspace=0.25)
    return fig


def _fig_weights(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    # Laws without a critic (pid, smc) get no empty row when others have weights to show.
    names = [n for n in runs if np.shape(runs[n].weights)[1] > 0] or list(runs)
    limits = _columns(runs)
    fig = Figure(figsize=(7 + 4.5 * (len(limits) - 1), 1.0 + 3.0 * len(names)))
    axes = np.asarray(fig.subplots(len(names), len(limits), squeeze=False))
    for row, name in enumerate(names):
        r = runs[name]
        w = np.asarray(r.weights)
        for c, t_max in enumerate(limits):
            ax = axes[row, c]
            for i in range(w.shape[1]):
                _plot(ax, r.t, w[:, i], t_max, label=f"W{i + 1}", linewidth=1.0)
            ax.set_title(f"{label_of(name)}: {w.shape[1]} critic weights"
                         + (f", first {ZOOM_S:g} s" if t_max is not None else ""))
            _style(ax)
        axes[row, 0].set_ylabel("weight [-]")
        if w.shape[1]:  # a recorded run may carry no weights
            axes[row, 0].legend(loc="center right", fontsize="x-small", ncol=2 if w.shape[1] > 5 else 1)
    for c in range(len(limits)):
        axes[-1, c].set_xlabel("t [s]")
    fig.suptitle("Fig. 17  Critic weights")
    _margins(fig, top=0.7, hspace=0.35, wspace=0.15)
    return fig


def _fig_cost(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    positive = False
    for name, r in runs.items():
        u = np.asarray(r.cost, dtype=float)
        # log scale: non-positive samples (U = 0 exactly) are left out rather than clipped to a fake value
        u = np.where(u > 0, u, np.nan)
        positive |= bool(np.any(np.isfinite(u)))
        _plot(ax, r.t, u, color=colors[name], linewidth=1.1,
              label=f"{label_of(name)}: U(0) = {r.cost[0]:.4g}, U(end) = {r.cost[-1]:.3g}")
    if positive:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("instantaneous cost U [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Fig. 18  Cost U over time (Table 3 reports U at start and end)")
    _margins(fig, top=0.45)
    return fig


def _fig_envelope(runs: Mapping[str, Trajectory], colors: dict[str, str]) -> Figure:
    limits = _columns(runs)
    zoom = len(limits) > 1
    n_cols = len(limits)
    # The envelope belongs to OSM-ADP; other runs' s are drawn against it for comparison.
    ref_name = "osm_adp" if "osm_adp" in runs else next(iter(runs))
    ref = runs[ref_name]
    rho = np.asarray(ref.rho, dtype=float)
    units = ("m/s", "m/s", "m/s", "rad/s", "rad/s")
    fig = Figure(figsize=(7 + 4.5 * (n_cols - 1), 11))
    axes = np.asarray(fig.subplots(5, n_cols, sharex="col", squeeze=False))
    for i in range(5):
        for c in range(n_cols):
            ax = axes[i, c]
            t_max = limits[c]
            stop = int(np.searchsorted(ref.t, t_max, side="right")) if t_max is not None else ref.t.size
            if np.any(np.isfinite(rho[:stop, i])):
                idx = decimate_indices(rho[:stop, i])
                ax.fill_between(ref.t[:stop][idx], -rho[:stop, i][idx], rho[:stop, i][idx], color="0.85",
                                label="±ρ(t)")
                ax.plot(ref.t[:stop][idx], rho[:stop, i][idx], color="0.4", linewidth=0.8)
                ax.plot(ref.t[:stop][idx], -rho[:stop, i][idx], color="0.4", linewidth=0.8)
            for name, r in runs.items():
                _plot(ax, r.t, np.asarray(r.s)[:, i], t_max, color=colors[name],
                      label=f"s{i + 1} ({label_of(name)})", linewidth=1.1)
            ax.axhline(0.0, color="grey", linewidth=0.6)
            _style(ax)
            if c == 0:
                ax.set_ylabel(f"s{i + 1} ({DOF_NAMES[i]}) [{units[i]}]")
    axes[0, 0].legend(loc="upper right", fontsize="small")
    if zoom:
        axes[0, 1].set_title(f"first {ZOOM_S:g} s")
    for c in range(n_cols):
        axes[-1, c].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 19  Sliding surfaces s = K E1 + E2 inside the performance bound ±ρ(t)\n"
                 f"(bound of {label_of(ref_name)})")
    _margins(fig, top=0.9 if zoom else 0.75, wspace=0.15)
    return fig


# --------------------------------------------------------------------------------------------------
# The set


def _timeseries_specs() -> list[tuple[str, dict[str, Any]]]:
    pos, att = [0, 1, 2], [3, 4]
    e_pos = ("x_e [m]", "y_e [m]", "z_e [m]")
    e_att = ("θ_e [rad]", "ψ_e [rad]")
    return [
        ("fig06_position", {"field": "eta_s", "master_field": "eta_m", "cols": pos, "ylabels": _EARTH_POS,
                            "title": f"Fig. 6  Position of AUV-M and AUV-S   ({NED_NOTE})"}),
        ("fig07_attitude", {"field": "eta_s", "master_field": "eta_m", "cols": att, "ylabels": _ATT,
                            "title": "Fig. 7  Attitude of AUV-M and AUV-S"}),
        ("fig08_position_error", {"field": "e1", "cols": pos, "ylabels": e_pos,
                                  "zero_line": True,
                                  "title": "Fig. 8  Position error E1 = η_S - η_M (earth frame)"}),
        ("fig09_attitude_error", {"field": "e1", "cols": att, "ylabels": e_att,
                                  "zero_line": True, "title": "Fig. 9  Attitude error E1 = η_S - η_M"}),
        ("fig10_position_error_rate", {"field": "e2", "cols": pos, "zero_line": True,
                                       "ylabels": ("dx_e/dt [m/s]", "dy_e/dt [m/s]", "dz_e/dt [m/s]"),
                                       "title": "Fig. 10  Position error derivative E2 (earth-frame rates)"}),
        ("fig11_attitude_error_rate", {"field": "e2", "cols": att, "zero_line": True,
                                       "ylabels": ("dθ_e/dt [rad/s]", "dψ_e/dt [rad/s]"),
                                       "title": "Fig. 11  Attitude error derivative E2"}),
        ("fig12_velocity", {"field": "nu_s", "master_field": "nu_m", "cols": pos,
                            "ylabels": ("u surge [m/s]", "v sway [m/s]", "w heave [m/s]"),
                            "title": "Fig. 12  Body-frame velocity of AUV-M and AUV-S"}),
        ("fig13_angular_velocity", {"field": "nu_s", "master_field": "nu_m", "cols": att,
                                    "ylabels": ("q pitch rate [rad/s]", "r yaw rate [rad/s]"),
                                    "title": "Fig. 13  Body-frame angular velocity of AUV-M and AUV-S"}),
        ("fig14_force", {"field": "wrench_s", "cols": pos, "zero_line": True,
                         "ylabels": ("X surge force [N]", "Y sway force [N]", "Z heave force [N]"),
                         "title": "Fig. 14  Force commanded to AUV-S (body frame)"}),
        ("fig15_torque", {"field": "wrench_s", "cols": att, "zero_line": True,
                          "ylabels": ("M pitch torque [N·m]", "N yaw torque [N·m]"),
                          "title": "Fig. 15  Torque commanded to AUV-S (body frame)"}),
    ]


FIGURE_NAMES = (
    "fig04_trajectory_3d",
    "fig05_planes",
    "fig06_position",
    "fig07_attitude",
    "fig08_position_error",
    "fig09_attitude_error",
    "fig10_position_error_rate",
    "fig11_attitude_error_rate",
    "fig12_velocity",
    "fig13_angular_velocity",
    "fig14_force",
    "fig15_torque",
    "fig16_peak_wrench",
    "fig17_weights",
    "fig18_cost",
    "fig19_sliding_envelope",
)
"""File stems of the figure set, in order (``<stem>.png``)."""

FIGURE_CAPTIONS = {
    "fig04_trajectory_3d": "3-D trajectories of AUV-M and AUV-S (paper Fig. 4)",
    "fig05_planes": "ξ-η and ξ-ζ views (Fig. 5)",
    "fig06_position": "Position response, master vs slave (Fig. 6)",
    "fig07_attitude": "Attitude response, master vs slave (Fig. 7)",
    "fig08_position_error": "Position error E1 (Fig. 8)",
    "fig09_attitude_error": "Attitude error E1 (Fig. 9)",
    "fig10_position_error_rate": "Position error derivative E2 (Fig. 10)",
    "fig11_attitude_error_rate": "Attitude error derivative E2 (Fig. 11)",
    "fig12_velocity": "Velocities (Fig. 12)",
    "fig13_angular_velocity": "Angular velocities (Fig. 13)",
    "fig14_force": "Forces commanded to AUV-S (Fig. 14)",
    "fig15_torque": "Torques commanded to AUV-S (Fig. 15)",
    "fig16_peak_wrench": "Peak |force| and |torque| per DOF (Fig. 16)",
    "fig17_weights": "Critic weights of each method (Fig. 17)",
    "fig18_cost": "Cost U over time, log scale (Fig. 18, Table 3)",
    "fig19_sliding_envelope": "Sliding surfaces inside ±ρ(t) (Fig. 19)",
}
"""One-line caption of each figure, used by the report."""


def iter_figures(
    runs: Mapping[str, Trajectory], only: Sequence[str] | None = None
) -> Iterator[tuple[str, Figure]]:
    """Build the figure set one figure at a time, without writing anything.

    Parameters
    ----------
    runs : Mapping[str, Trajectory]
        As for :func:`write_figure_set`.
    only : sequence of str, optional
        Build just these stems (default: all of :data:`FIGURE_NAMES`).

    Yields
    ------
    (str, Figure)
        File stem (one of :data:`FIGURE_NAMES`, in order) and the finished figure.

    Raises
    ------
    ConfigError
        If ``runs`` is empty or a run lacks a field or has inconsistent shapes.
    """
    check_runs(runs)
    colors = _colors(list(runs))
    builders: dict[str, Callable[[], Figure]] = {
        "fig04_trajectory_3d": lambda: _fig_trajectory_3d(runs, colors),
        "fig05_planes": lambda: _fig_planes(runs, colors),
        "fig16_peak_wrench": lambda: _fig_peak_wrench(runs, colors),
        "fig17_weights": lambda: _fig_weights(runs, colors),
        "fig18_cost": lambda: _fig_cost(runs, colors),
        "fig19_sliding_envelope": lambda: _fig_envelope(runs, colors),
    }
    for stem, spec in _timeseries_specs():
        builders[stem] = functools.partial(_fig_timeseries, runs, colors, **spec)
    for stem in FIGURE_NAMES if only is None else [n for n in FIGURE_NAMES if n in only]:
        # NaN samples (gaps in a recorded run) are drawn as gaps; their comparison warnings are noise.
        with np.errstate(invalid="ignore"):
            fig = builders[stem]()
        yield stem, fig


def write_figure_set(runs: Mapping[str, Trajectory], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the paper's figure set (Figs. 4-19) for the given runs as PNG files.

    Parameters
    ----------
    runs : Mapping[str, Trajectory]
        Runs to overlay, keyed by controller name (``"osm_adp"``, ``"adp"``; other names are drawn
        as given). One or two runs are the intended use; more are drawn with further colours.
    out_dir : path-like
        Directory for the PNGs; created if missing.

    Returns
    -------
    list of Path
        The written files ``<out_dir>/<stem>.png``, in the order of :data:`FIGURE_NAMES`.

    Raises
    ------
    ConfigError
        If ``runs`` is empty, a run lacks a field or has inconsistent shapes, or ``out_dir`` cannot be
        written. Raised before any file is written.
    """
    check_runs(runs)
    out = check_out_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stems = list(FIGURE_NAMES)
    jobs = min(len(os.sched_getaffinity(0)), MAX_JOBS, len(stems))
    if jobs <= 1:
        _render(runs, out, stems)
    else:
        # matplotlib draws in one thread, and drawing (ticks, text) is most of the cost: render the
        # set in `jobs` processes. Fork (no re-import: ~0.5 s less) unless this process runs threads,
        # including the middleware threads of rclpy that `threading` cannot see; then spawn.
        threaded = threading.active_count() > 1 or "rclpy" in sys.modules
        ctx = multiprocessing.get_context("spawn" if threaded else "fork")
        with ctx.Pool(jobs, initializer=_quiet_worker) as pool:
            pool.starmap(_render, [(runs, out, stems[i::jobs]) for i in range(jobs)])
    return [out / f"{stem}.png" for stem in stems]


def _quiet_worker() -> None:
    # The pool ends its workers with SIGTERM; a forked worker inherits the CLI's handler, which
    # raises Stopped (cli.install_stop_handlers), and one idle in the pool's queue then printed a
    # traceback at the end of every `compare`. Ctrl-C is the parent's to handle.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


MAX_JOBS = 4
"""Most processes :func:`write_figure_set` renders with (one per available CPU up to this)."""


def _render(runs: Mapping[str, Trajectory], out: Path, stems: Sequence[str]) -> None:
    for stem, fig in iter_figures(runs, stems):
        # zlib level 3 instead of PIL's 6: ~20 % faster for the set, files ~8 % larger.
        fig.savefig(out / f"{stem}.png", dpi=DPI, pil_kwargs={"compress_level": 3})
