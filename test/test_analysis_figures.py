"""The paper's figure set: file names, decodable non-trivial PNGs, decimation, NED axes, bad input."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.image import imread

from auv_sync_ros.analysis.figures import (
    FIGURE_NAMES,
    MAX_PLOT_POINTS,
    decimate_indices,
    iter_figures,
    write_figure_set,
)
from auv_sync_ros.core import Scenario, Trajectory, simulate
from auv_sync_ros.errors import ConfigError

SHORT = Scenario(duration=4.0)


@pytest.fixture(scope="module")
def runs() -> dict[str, Trajectory]:
    return {name: simulate(SHORT, name) for name in ("osm_adp", "adp")}


def stretched(traj: Trajectory, n: int) -> Trajectory:
    """``traj`` with every array repeated to ``n`` rows: the size of a 200-s run, cheaply."""
    out = {}
    for f in dataclasses.fields(traj):
        v = getattr(traj, f.name)
        if isinstance(v, np.ndarray):
            v = np.resize(v, (n, *v.shape[1:]))
        out[f.name] = v
    out["t"] = np.arange(n) * traj.dt
    return Trajectory(**out)


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    assert path.stat().st_size > 10_000, f"{path.name} is suspiciously small"
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] >= 400 and img.shape[1] >= 600, (path.name, img.shape)
    rgb = img[..., :3].reshape(-1, 3)
    assert rgb.std() > 0.05, f"{path.name} is almost blank"
    packed = np.round(rgb * 255).astype(np.uint32) @ np.array([65536, 256, 1], dtype=np.uint32)
    assert np.unique(packed).size > 20, f"{path.name} has too few colours"


def test_two_runs_give_the_whole_set_of_distinct_pngs(runs: dict[str, Trajectory], tmp_path: Path) -> None:
    paths = write_figure_set(runs, tmp_path / "figs")
    assert [p.name for p in paths] == [f"{stem}.png" for stem in FIGURE_NAMES]
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(p.name for p in paths)
    for p in paths:
        assert_png(p)
    assert len({p.read_bytes() for p in paths}) == len(paths), "two figures are identical"


def test_every_run_and_the_master_are_labelled(runs: dict[str, Trajectory]) -> None:
    figs = dict(iter_figures(runs, only=["fig06_position"]))  # the figure read here, not all 16
    labels = {t.get_text() for t in figs["fig06_position"].axes[0].get_legend().get_texts()}
    assert labels == {"AUV-M", "AUV-S (OSM-ADP)", "AUV-S (ADP)"}
    # A different master (e.g. two bags of different scenarios) is drawn once per run.
    other = dataclasses.replace(runs["adp"], eta_m=runs["adp"].eta_m + 1.0)
    figs = dict(iter_figures({"osm_adp": runs["osm_adp"], "adp": other}, only=["fig06_position"]))
    labels = {t.get_text() for t in figs["fig06_position"].axes[0].get_legend().get_texts()}
    assert {"AUV-M (OSM-ADP)", "AUV-M (ADP)"} <= labels


def test_ned_depth_axes_are_inverted(runs: dict[str, Trajectory]) -> None:
    figs = dict(iter_figures(runs, only=["fig04_trajectory_3d", "fig05_planes"]))
    ax3d = figs["fig04_trajectory_3d"].axes[0]
    lo, hi = ax3d.get_zlim()
    assert lo > hi, "z (down) must be drawn downwards"
    side = figs["fig05_planes"].axes[1]
    assert side.yaxis_inverted()
    assert "down" in side.get_ylabel()


def test_long_runs_are_decimated_but_keep_their_peaks(runs: dict[str, Trajectory]) -> None:
    n = 20_001  # a 200-s run at 100 Hz
    big = {name: stretched(r, n) for name, r in runs.items()}
    for stem, fig in iter_figures(big):
        for ax in fig.axes:
            for line in ax.get_lines():
                assert len(line.get_xdata()) <= MAX_PLOT_POINTS + 2, (stem, line.get_label())
        if stem == "fig14_force":
            for ax in fig.axes:
                spec = ax.get_subplotspec()
                assert spec is not None
                if spec.colspan.start != 0:  # the zoom column
                    continue
                row = spec.rowspan.start
                drawn = max(np.max(np.abs(line.get_ydata())) for line in ax.get_lines()
                            if line.get_label().endswith("ADP"))
                full = max(np.max(np.abs(r.wrench_s[:, row])) for r in big.values())
                assert drawn == pytest.approx(full, rel=0, abs=0)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(1, 5000),
    m=st.integers(1, 5),
    max_points=st.integers(10, 600),
    levels=st.sampled_from([0, 3, 1000]),
    seed=st.integers(0, 2**32 - 1),
)
def test_decimation_keeps_ends_and_extremes(n: int, m: int, max_points: int, levels: int, seed: int) -> None:
    y = np.random.default_rng(seed).normal(size=(n, m))
    if levels:  # few distinct values: ties between the extremes of a bucket
        y = np.round(y * levels / 4)
    idx = decimate_indices(y, max_points)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert np.all(np.diff(idx) > 0)
    assert len(idx) <= max(max_points + 2, n if n <= max_points else 0)
    np.testing.assert_array_equal(y[idx].min(axis=0), y.min(axis=0))
    np.testing.assert_array_equal(y[idx].max(axis=0), y.max(axis=0))


def test_bad_runs_are_refused_before_writing(runs: dict[str, Trajectory], tmp_path: Path) -> None:
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="at least one run"):
        write_figure_set({}, out)
    broken = dataclasses.replace(runs["adp"], wrench_s=runs["adp"].wrench_s[:-1])
    with pytest.raises(ConfigError, match=r"runs\[adp\]\.wrench_s"):
        write_figure_set({"osm_adp": runs["osm_adp"], "adp": broken}, out)
    assert not out.exists()


def test_unwritable_out_dir_is_refused(runs: dict[str, Trajectory], tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match="not a directory"):
        write_figure_set(runs, blocker / "figs")
    assert blocker.read_text() == "x"


def test_one_run_with_gaps_is_enough(runs: dict[str, Trajectory], tmp_path: Path) -> None:
    # analyze draws one recorded run, which can have gaps (NaN) and U = 0 samples (not on a log axis).
    r = runs["osm_adp"]
    e1 = r.e1.copy()
    e1[10:20] = np.nan
    cost = r.cost.copy()
    cost[5] = 0.0
    paths = write_figure_set({"osm_adp": dataclasses.replace(r, e1=e1, cost=cost)}, tmp_path)
    assert [p.name for p in paths] == [f"{stem}.png" for stem in FIGURE_NAMES]
    for p in paths:
        assert_png(p)
