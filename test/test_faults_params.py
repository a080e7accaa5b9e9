"""Fault table row 7: ``set_parameters`` at runtime, through the standard parameter services
(``rcl_interfaces/srv/SetParameters``) of a running realtime graph.

Tunable gains are validated (range, length, type, finiteness, and cross-field rules such as
rho_inf < rho0) and applied between controller steps; plant constants and the graph's structure
are read-only and refused. A refused change leaves the value as it was; the loop keeps running.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest

from auv_sync_ros.core import Scenario
from test.faults.graphs import assert_clean_exit, assert_commands_sane, live_graph
from test.faults.injector import wait_for

SC = Scenario()
DT_NS = 10_000_000

# The reasons are the schema's one-line messages, the same as at startup and in a scenario file.
REFUSED_CONTROLLER = [
    ("osm_adp.k1", -1.0, "osm_adp.k1: must be in [0, 1e+06], got -1.0"),  # out of range
    ("osm_adp.k1", math.nan, "osm_adp.k1: must be finite, got nan"),  # non-finite
    ("osm_adp.k1", "fast", ""),  # wrong type (rclpy refuses the type change itself)
    ("osm_adp.gamma", [1.0, 2.0], "osm_adp.gamma: must have 5 elements, got 2"),  # wrong length
    ("osm_adp.gamma", [10.0, 10.0, -1.0, 5.0, 5.0], "osm_adp.gamma[2]: must be > 0, got -1.0"),
    # Cross-field: rho_inf < rho0, either way round.
    ("osm_adp.rho_inf", [4.0] * 5, "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0] (3.0), got 4.0"),
    ("osm_adp.rho0", [0.1] * 5, "osm_adp.rho_inf[0]: must be < osm_adp.rho0[0] (0.1), got 0.2"),
    # The baselines' gains (issue 13): range, and the rule between a gain and the sample period.
    ("pid.integral_limit", [-1.0] * 5, "pid.integral_limit[0]: must be in [0, 1e+09], got -1.0"),
    ("pid.kd", [-1.0] * 5, "pid.kd[0]: must be in [0, 1e+06], got -1.0"),
    ("smc.boundary_layer", [0.01] * 5,
     "smc.boundary_layer[0]: must be > k dt / 2 (0.05) for a stable sampled loop, got 0.01"),
    ("slave.mass", 100.0, "read-only"),  # the controller's plant model
    ("master_input", [0.0, 0.0, 0.0, 0.0, 0.0], "read-only"),
    ("dt", 0.02, "read-only"),  # the graph's sampling
    ("controller", "adp", "read-only"),
    ("no_such_parameter", 1.0, ""),
]

REFUSED_PLANTS = [
    ("auv_s_plant", "vehicle.mass", 100.0),
    ("auv_s_plant", "vehicle.inertia", [1.0, 1.0, 1.0, 1.0, 1.0]),
    ("auv_s_plant", "wrench_limit", [1.0e9, 1.0e9, 1.0e9, 1.0e9, 1.0e9]),
    ("auv_m_plant", "body_input", [5.0, 5.0, 5.0, 5.0, 5.0]),
    ("auv_m_plant", "initial_eta", [0.0, 0.0, 0.0, 0.0, 0.0]),
    ("auv_m_plant", "dt", 0.02),
]


@pytest.mark.graph
def test_runtime_gains_validated_and_applied_between_steps_plant_constants_refused(tmp_path: Path) -> None:
    with live_graph(tmp_path, mode="realtime", rtf=1.0, duration=60.0) as (g, inj):
        assert wait_for(lambda: inj.clock_ns() > 100 * DT_NS, 20.0), "clock did not run"

        # A valid scalar gain: accepted and read back.
        (res,) = inj.set_parameters("controller", {"osm_adp.k1": 0.25})
        assert res.successful, res.reason
        assert inj.get_parameters("controller", ["osm_adp.k1"]) == {"osm_adp.k1": 0.25}

        # A valid vector gain with a visible effect: |tau_i| < gamma_i with the new gamma from the
        # next step on. The old commands exceed it (|tau| ~ 0.1-0.9 here), so the change is seen.
        new_gamma = [0.05, 0.05, 0.05, 0.02, 0.02]
        assert wait_for(lambda: len(inj.statuses()) >= 20, 10.0)
        ratios = [abs(v) / g_ for s in inj.statuses()[-20:]
                  for v, g_ in zip(s.fields["tau"], new_gamma, strict=True)]  # fmt: skip
        assert max(ratios) >= 1.0, max(ratios)
        t_req = time.monotonic()
        (res,) = inj.set_parameters("controller", {"osm_adp.gamma": new_gamma})
        t_ack = time.monotonic()
        assert res.successful, res.reason

        def switched() -> tuple[list[Any], int]:
            """Statuses in step order, and the index from which every step obeys the new gamma."""
            steps = sorted(inj.statuses(), key=lambda s: s.fields["t"][0])
            obeys = [all(abs(v) < g_ for v, g_ in zip(s.fields["tau"], new_gamma, strict=True))
                     for s in steps]
            i0 = len(obeys)
            while i0 > 0 and obeys[i0 - 1]:
                i0 -= 1
            return steps, i0

        # In step order, the commands switch once, cleanly, from the old bound to the new one: every
        # step after the switch obeys the new gamma (waited for in step order: under load the
        # injector receives statuses computed before the change after the acknowledgement), every
        # step published before the request ran with the old one, and the switch is seen promptly
        # after the acknowledgement.
        holds = wait_for(lambda: len(switched()[0]) - switched()[1] >= 30, 10.0)
        steps, i0 = switched()
        assert holds, f"the new gamma did not hold for the steps after the change ({len(steps) - i0} did)"
        last_before = max(i for i, s in enumerate(steps) if s.wall < t_req)
        assert last_before < i0, "a step published before the request already obeys the new gamma"
        switch_after = steps[i0].wall - t_ack
        print(f"params: new gamma in force from t = {steps[i0].fields['t'][0]:.2f} s, "
              f"seen {switch_after * 1000:.0f} ms after the acknowledgement")  # fmt: skip
        # "Promptly", not a latency target (timings live in auv-sync bench): what the injector sees
        # lags the graph on a loaded machine (1.6 s once beside a numba compile, 5.3 s once in a fresh
        # clone's graph phase); a gain that never took fails `holds` above, within its 10 s.
        assert switch_after < 10.0

        # Refused: out of range, wrong length/type, non-finite, cross-field, read-only, unknown.
        names = sorted({n for n, _, _ in REFUSED_CONTROLLER if n != "no_such_parameter"})
        before = inj.get_parameters("controller", names)
        for name, value, why in REFUSED_CONTROLLER:
            (res,) = inj.set_parameters("controller", {name: value})
            assert not res.successful, (name, value)
            assert why in res.reason, (name, value, res.reason)
        assert inj.get_parameters("controller", names) == before

        # Plant constants are read-only on the plants themselves.
        for node, name, value in REFUSED_PLANTS:
            was = inj.get_parameters(node, [name])
            (res,) = inj.set_parameters(node, {name: value})
            assert not res.successful, (node, name)
            assert inj.get_parameters(node, [name]) == was

        # The loop kept stepping through all of it.
        t_calls = time.monotonic()
        stepping = wait_for(lambda: len(inj.statuses(since=t_calls)) >= 50, 10.0)
        assert stepping, "the controller stopped stepping"
        g.stop()
        stats = g.stats
    assert_clean_exit(g)
    ctrl = stats["controller"]
    assert ctrl is not None
    # Realtime on a shared 2-core machine: a late state (> 50 ms of ROS time) is a stale event by
    # design; reported, not asserted (the stale row has its own test).
    print(f"params: controller stale events during the run: {ctrl.get('stale_events')}")
    assert_commands_sane(inj.wrenches(), SC.wrench_limit)
