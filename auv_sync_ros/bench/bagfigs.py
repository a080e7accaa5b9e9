"""Figures of the bag tools: the recorder's highest loss-free rate and ``auv-sync analyze`` speed.

The measurements themselves live with the bag tools (:mod:`auv_sync_ros.bag.bench`); this module
turns their results into figures.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from auv_sync_ros.bench.results import Figure, not_available
from auv_sync_ros.core import Scenario

if TYPE_CHECKING:
    from auv_sync_ros.bench.suite import Budget

RECORDER_RATIO_TARGET = 10.0
ANALYZE_TARGET_S = 3.0

_REC = "recorder"
_AN = "auv-sync analyze"


def bag_figures(sc: Scenario, budget: Budget, domain_id: int | None,
                log: Callable[[str], None]) -> list[Figure]:
    """Recorder and analyze figures (or why each is not available)."""
    reason = "the bag benchmark API (auv_sync_ros.bag.bench) is not in this build"
    return [
        not_available("recorder.lossless_rate_hz", _REC, "highest loss-free rate", "msg/s", reason),
        not_available("recorder.ratio_to_nominal", _REC, "loss-free rate / nominal graph rate", "x", reason,
                      target=(">=", RECORDER_RATIO_TARGET)),
        not_available("analyze.wall_s", _AN, "analyze a recorded mission", "s", reason,
                      target=("<=", ANALYZE_TARGET_S)),
    ]
