"""Figures of the bag tools: the recorder's highest loss-free rate and ``auv-sync analyze`` speed.

The measurements are :mod:`auv_sync_ros.bench.recorder`'s; this module runs them
under the suite's budget and domain and turns their dicts into figures.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import Scenario

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget

RECORDER_RATIO_TARGET = 10.0
ANALYZE_TARGET_S = 3.0

LOWER_BOUND = "lower bound: every rate tried was loss-free"

_REC = "recorder"
_AN = "auv-sync analyze"


def _why(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def recorder_figures(budget: Budget, domain_id: int | None, log: Callable[[str], None]) -> list[Figure]:
    """Highest loss-free recorder rate and its ratio to the nominal graph rate."""
    try:
        from auv_sync_ros.bench import recorder as bag_bench
        from auv_sync_ros.ros.dds import DomainLease

        nominal = float(bag_bench.NOMINAL_RATE_HZ)
        # Quick: one trial at the target rate says whether the target holds; full: the whole ladder.
        kwargs: dict[str, Any] = ({"rates": (RECORDER_RATIO_TARGET * nominal,), "seconds": 1.0}
                                  if budget.quick else {})
        with DomainLease(domain_id) as lease:
            log(f"recorder: loss-free rate ladder on domain {lease.domain_id}")
            res = bag_bench.recorder_max_rate(domain_id=lease.domain_id, **kwargs)
    except Exception as exc:  # any failure of the recorder run becomes the row's reason
        reason = _why(exc)
        return [
            not_available("recorder.lossless_rate_hz", _REC, "highest loss-free rate", "msg/s", reason),
            not_available("recorder.ratio_to_nominal", _REC, "loss-free rate / nominal graph rate", "x",
                          reason, target=(">=", RECORDER_RATIO_TARGET)),
        ]
    trials = res["trials"]
    all_clean = all(t["lost"] == 0 for t in trials)
    cond = {
        "tried_hz": [t["rate_hz"] or "unpaced" for t in trials],
        "achieved_hz": [round(t["achieved_hz"]) for t in trials],
        "lost": [t["lost"] for t in trials],
        "nominal_hz": res["nominal_hz"],
        "compression": "zstd (the recorder's default)",
        "bound": LOWER_BOUND if all_clean else "the last rate tried lost messages",
    }
    best = float(res["max_loss_free_hz"])
    if best <= 0.0 or not math.isfinite(best):
        reason = f"no loss-free rate among those tried (lost {cond['lost']})"
        return [
            not_available("recorder.lossless_rate_hz", _REC, "highest loss-free rate", "msg/s", reason,
                          conditions=cond),
            not_available("recorder.ratio_to_nominal", _REC, "loss-free rate / nominal graph rate", "x",
                          reason, target=(">=", RECORDER_RATIO_TARGET), conditions=cond),
        ]
    ratio = figure("recorder.ratio_to_nominal", _REC, "loss-free rate / nominal graph rate", "x",
                   best / float(res["nominal_hz"]), target=(">=", RECORDER_RATIO_TARGET), conditions=cond)
    if all_clean and not ratio["meets_target"]:
        # The publisher, not the recorder, set the limit: the target is neither met nor missed.
        ratio["meets_target"] = None
    return [
        figure("recorder.lossless_rate_hz", _REC, "highest loss-free rate", "msg/s", best, conditions=cond),
        ratio,
    ]


def analyze_figures(budget: Budget, log: Callable[[str], None]) -> list[Figure]:
    """``auv-sync analyze`` on a recorded mission: with the figure set (the default) and without."""
    cond: dict[str, Any] = {"mission_s": budget.analyze_mission_s, "runs": budget.analyze_runs,
                            "bag": "from an offline run (every topic of the graph at 100 Hz), zstd chunks",
                            "statistic": "median over runs"}
    try:
        from auv_sync_ros.bench import recorder as bag_bench

        runs = []
        for i in range(budget.analyze_runs):
            log(f"analyze: {budget.analyze_mission_s:.0f}-s bag, run {i + 1}/{budget.analyze_runs}")
            runs.append(bag_bench.analyze_speed(duration=budget.analyze_mission_s, figures=True))
    except Exception as exc:  # a failing analysis becomes the row's reason
        reason = _why(exc)
        return [
            not_available("analyze.wall_s", _AN, "analyze (with figures, the default)", "s", reason,
                          target=("<=", ANALYZE_TARGET_S), conditions=cond),
            not_available("analyze.no_figures_s", _AN, "analyze --no-figures", "s", reason, conditions=cond),
        ]
    cond["messages"] = runs[-1]["messages"]
    cond["bag_mib"] = round(runs[-1]["bag_bytes"] / 2**20, 1)
    cond["breakdown_no_figures_s"] = {k: round(v, 3) for k, v in runs[-1]["breakdown_s"].items()}
    cond["with_figures"] = "the command line in a fresh process (interpreter start and imports included)"
    full = spread(r["analyze_with_figures_s"] for r in runs)
    bare = spread(r["analyze_no_figures_s"] for r in runs)
    return [
        figure("analyze.wall_s", _AN, "analyze (with figures, the default)", "s", full["median"],
               spread_=full, target=("<=", ANALYZE_TARGET_S), conditions=cond),
        figure("analyze.no_figures_s", _AN, "analyze --no-figures", "s", bare["median"], spread_=bare,
               conditions=cond),
    ]


def bag_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                log: Callable[[str], None]) -> list[Figure]:
    """Recorder and analyze figures (or why each is not available)."""
    return recorder_figures(budget, domain_id, log) + analyze_figures(budget, log)
