"""The campaign figures (issue 19 item 6): one style per controller in every panel and figure, a
controller without values named in the panel, log axes for values spanning decades.

The table is synthetic (the figures read only the table), so every case is there on purpose: a
controller that never settles, errors from 1e-15 to 5e-2 m, a lost mission. The figures are the
matplotlib objects :func:`write_summary` saves (``Figure.savefig`` is wrapped), not pixels.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

from auv_sync_ros.campaign import plan_from_dict
from auv_sync_ros.campaign.summary import AGGREGATES, write_summary
from auv_sync_ros.core import DOF_NAMES

CONTROLLERS = ["osm_adp", "adp", "pid"]
N = 12


def _table() -> pa.Table:
    rng = np.random.default_rng(3)
    rows: dict[str, list[Any]] = {"run_id": [], "controller": [], "status": [], "message": [],
                                  "envelope_kept": [], "settled": [], "saturated": []}  # fmt: skip
    for d in DOF_NAMES:
        for m in ("settling_time_s", "steady_state_abs_error", "max_abs_wrench_s", "total_variation_tau"):
            rows[f"{m}.{d}"] = []
    for c in CONTROLLERS:
        for r in range(N):
            lost = c == "pid" and r == 0
            rows["run_id"].append(r)
            rows["controller"].append(c)
            rows["status"].append("lost" if lost else "ok")
            rows["message"].append("left the domain" if lost else "")
            rows["envelope_kept"].append(not lost)
            rows["settled"].append(c != "adp" and not lost)
            rows["saturated"].append(False)
            for d in DOF_NAMES:
                # adp never settles; osm_adp's errors reach 1e-15 m, adp's 5e-2 m: decades apart
                settle = None if (c == "adp" or lost) else float(rng.uniform(20, 60))
                err = {"osm_adp": 10 ** rng.uniform(-15, -12), "adp": 10 ** rng.uniform(-3, np.log10(5e-2)),
                       "pid": 10 ** rng.uniform(-6, -4)}[c]  # fmt: skip
                rows[f"settling_time_s.{d}"].append(settle)
                rows[f"steady_state_abs_error.{d}"].append(None if lost else float(err))
                rows[f"max_abs_wrench_s.{d}"].append(None if lost else float(rng.uniform(10, 50)))
                rows[f"total_variation_tau.{d}"].append(None if lost else float(rng.uniform(100, 300)))
    return pa.table(rows)


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Figure]:
    plan = plan_from_dict({"scenario": "nominal", "duration": 3, "controllers": CONTROLLERS, "seed": 1,
                           "samples": N, "vary": {"slave.eta0[0]": {"uniform": [-1.0, 3.0]}}})  # fmt: skip
    saved: dict[str, Figure] = {}
    real = Figure.savefig

    def capture(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        saved[Path(fname).stem] = self
        real(self, fname, *args, **kwargs)

    mp = pytest.MonkeyPatch()
    mp.setattr(Figure, "savefig", capture)
    try:
        write_summary(plan, _table(), tmp_path_factory.mktemp("figs"))
    finally:
        mp.undo()
    assert {"ecdf", "box"} <= set(saved)
    return saved


def _panels(fig: Figure) -> dict[str, Any]:
    labels = {label: name for name, (label, _) in AGGREGATES.items()}
    return {labels[ax.get_title()]: ax for ax in fig.axes if ax.get_title() in labels}


def _styles(fig: Figure, kind: str) -> dict[str, set[tuple[str, str]]]:
    """Controller -> every (colour, line style) its artists have, over all panels of ``fig``."""
    out: dict[str, set[tuple[str, str]]] = {}
    for ax in _panels(fig).values():
        for line in ax.get_lines():
            if kind == "ecdf":
                who = line.get_label().split(" ")[0]
            else:  # the box's outline (the median, whiskers and caps share its colour)
                who = line.get_gid()
                if who is None or line.get_linestyle() == "None":
                    continue
            if who in CONTROLLERS:
                out.setdefault(who, set()).add((to_hex(line.get_color()), line.get_linestyle()))
    return out


def test_each_controller_keeps_one_colour_in_every_panel_and_figure(figures: dict[str, Figure]) -> None:
    ecdf = _styles(figures["ecdf"], "ecdf")
    box = _styles(figures["box"], "box")
    assert set(ecdf) == set(box) == set(CONTROLLERS)
    colours = {}
    for c in CONTROLLERS:
        assert len({col for col, _ in ecdf[c]}) == 1, (c, ecdf[c])  # adp missing from a panel shifts no one
        assert len(ecdf[c]) == 1, (c, ecdf[c])
        assert {col for col, _ in box[c]} == {col for col, _ in ecdf[c]}, (c, box[c], ecdf[c])
        colours[c] = next(iter(ecdf[c]))[0]
    assert len(set(colours.values())) == len(CONTROLLERS), colours
    # in the settling panel adp has nothing to draw; pid keeps the colour it has elsewhere
    settle = _panels(figures["ecdf"])["settling_time_s"]
    drawn = {ln.get_label().split(" ")[0]: to_hex(ln.get_color()) for ln in settle.get_lines()}
    assert set(drawn) == {"osm_adp", "pid"} and drawn["pid"] == colours["pid"]


def test_a_controller_without_values_is_named_in_the_panel(figures: dict[str, Figure]) -> None:
    for kind in ("ecdf", "box"):
        panels = _panels(figures[kind])
        text = "\n".join(t.get_text() for t in panels["settling_time_s"].texts)
        assert f"adp: never settled, {N}/{N}" in text, (kind, text)
        assert "osm_adp:" not in text and "pid:" not in text, (kind, text)
        # panels where everyone has values carry no such note
        assert not [t.get_text() for t in panels["peak_force_N"].texts], kind


def test_values_spanning_decades_go_on_log_axes(figures: dict[str, Figure]) -> None:
    ecdf, box = _panels(figures["ecdf"]), _panels(figures["box"])
    for name in ("steady_state_position_error_m", "steady_state_attitude_error_rad"):
        assert ecdf[name].get_xscale() == "log", name
        assert box[name].get_yscale() == "log", name
    for name in ("settling_time_s", "peak_force_N", "total_variation_tau"):  # within a factor 100
        assert ecdf[name].get_xscale() == "linear", name
        assert box[name].get_yscale() == "linear", name
