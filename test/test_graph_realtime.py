"""The graph in realtime mode: the command rate on the wall clock, and the monitor's timing statistics."""

from __future__ import annotations

import numpy as np
import pytest

from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.launch import Graph
from test.faults.graphs import assert_clean_exit
from test.faults.tap import Tap

pytestmark = pytest.mark.graph


@pytest.mark.parametrize("rtf", [1.0, 2.0])
def test_realtime_command_rate(domain: int, tmp_path, rtf: float) -> None:
    duration = 3.0
    with Tap(domain, capture=(T.WRENCH_CMD,)) as tap:
        g = Graph(duration=duration, mode="realtime", rtf=rtf, domain_id=domain, work_dir=tmp_path,
                  observers=tap.observers)
        wall = g.run()
    # The mission takes its sim time / rtf of wall time (plus the end-of-run flush).
    assert duration / rtf * 0.95 <= wall <= duration / rtf + 4.0
    rx = [(t, cdr.stamp_ns(d)) for t, d in tap.captured[T.WRENCH_CMD]]
    stamps = [ns for _, ns in rx if ns % 10_000_000 == 0]
    n = round(duration / 0.01) + 1
    assert stamps == [k * 10_000_000 for k in range(n)], "one command per 10 ms of ROS time"
    t = np.array([t for t, ns in rx if ns % 10_000_000 == 0]) * 1e-9
    rate = (len(t) - 1) / (t[-1] - t[0])
    # Paced at the requested factor, not unpaced nor at another one; the rate's precision is a timing
    # (auv-sync bench): a loaded fresh clone gave 179.2 Hz of 200 once, outside the 5 % asserted then.
    assert rate == pytest.approx(100.0 * rtf, rel=0.15), f"command rate {rate:.1f} Hz on the wall clock"
    # The realtime protocol: every command held to the samples' phase by the controller's pacer
    # (ros/pacing.py) and none lost at the stop; how evenly they come out is the jitter bench's.
    ctrl = g.stats["controller"]
    assert ctrl["paced"]["sent"] == ctrl["published"][T.CONTROLLER_STATUS] >= n, ctrl
    assert ctrl["paced"]["dropped"] == 0, ctrl
    timing = g.stats["monitor"]["timing"]
    assert timing["command_period_ms"]["p50"] == pytest.approx(10.0 / rtf, rel=0.1)
    assert timing["state_to_command_ms"]["n"] >= n - 2
    assert_clean_exit(g)
