"""Fault table rows 2 and 5, against a live graph: bad states into the controller, bad wrenches into
the slave plant.

Row 2 runs in lockstep, so the outcome can be compared with the offline simulation: if a refused
state reached the controller or its weights anywhere, the graph's commands and weights would
differ from ``simulate()`` of the same scenario. Row 5 runs in realtime (the injected commands
compete with the controller's, as a rogue publisher would).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.core import Scenario, simulate
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.conversions import seconds_to_ns
from test.faults.graphs import assert_clean_exit, assert_commands_sane, live_graph
from test.faults.injector import BAD_ODOMETRY_KINDS, WARN, bad_odometry, wait_for

SC = Scenario()
DT_NS = seconds_to_ns(SC.dt)


@pytest.mark.graph
def test_bad_states_are_refused_counted_diagnosed_and_never_reach_the_weights(tmp_path: Path) -> None:
    # Long enough for 20+ injections at the lockstep graph's full speed: the count is the injector's
    # 4-ms loop against the graph's real-time factor, and 12 s once gave 19 (fresh clone, 2026-12-24).
    duration = 30.0
    sent = {T.ODOM_MASTER: 0, T.ODOM_SLAVE: 0}
    frames = {T.ODOM_MASTER: T.FRAME_MASTER, T.ODOM_SLAVE: T.FRAME_SLAVE}
    kinds = itertools.cycle(BAD_ODOMETRY_KINDS)
    with live_graph(tmp_path, mode="lockstep", duration=duration, publish=sent) as (g, inj):
        end_ns = seconds_to_ns(duration)
        # Interleave bad states with the running lockstep: each stamped a few samples ahead, so the
        # controller holds pending good states of the same stamps when the bad ones arrive.
        while inj.clock_ns() < end_ns - 20 * DT_NS and g.nodes["clock"].running:
            k = max(inj.clock_ns(), 0) // DT_NS
            for topic in sent:
                x = SC.x0_master if topic == T.ODOM_MASTER else SC.x0_slave
                bad = bad_odometry(next(kinds), x, (k + 2) * DT_NS, T.FRAME_WORLD, frames[topic])
                inj.publish(topic, bad)
                sent[topic] += 1
            time.sleep(0.004)
        g.wait(timeout=120)
        g.stop()
        stats = g.stats
    assert_clean_exit(g)
    assert min(sent.values()) >= 20, f"too few injections landed during the run: {sent}"
    # Counted: every bad state, exactly, by both consumers of the states.
    for node in ("controller", "monitor"):
        st = stats[node]
        assert st is not None
        assert st.get("rejected", {}) == sent, (node, st.get("rejected"), sent)
    # Commands: one per sample, finite and within the limit.
    cmds = sorted(inj.wrenches(), key=lambda w: w.stamp_ns)
    n = round(duration / SC.dt) + 1
    assert [w.stamp_ns for w in cmds] == [k * DT_NS for k in range(n)]
    assert_commands_sane(cmds, SC.wrench_limit)
    # Never reached the weights: the run is the offline run, command by command and weight by weight.
    ref = simulate(replace(SC, duration=duration), "osm_adp")
    wrench = np.array([w.values for w in cmds])
    assert np.max(np.abs(wrench - ref.wrench_s)) <= 1e-9
    statuses = sorted(inj.statuses(), key=lambda s: s.fields["t"][0])
    assert len(statuses) == n
    weights = np.array([s.fields["weights"] for s in statuses])
    assert np.max(np.abs(weights - ref.weights)) <= 1e-9  # status carries W used at each sample
    # Diagnosed: the controller's inputs status turned WARN and carries the count.
    diags = inj.diags(match="controller: inputs")
    warned = [d for d in diags if d.level == WARN and int(d.values.get("rejected_states", "0")) > 0]
    assert warned, [(d.level, d.message) for d in diags]


WRENCH_FAULTS = {
    "nan_X": (math.nan, 0.0, 0.0, 0.0, 0.0),
    "inf_N": (0.0, 0.0, 0.0, 0.0, math.inf),
    "minus_inf_M": (0.0, 0.0, 0.0, -math.inf, 0.0),
    "huge_X": (1.0e9, 0.0, 0.0, 0.0, 0.0),
    "just_over_Z": (0.0, 0.0, SC.wrench_limit[2] * 1.01, 0.0, 0.0),
    "huge_negative_M": (0.0, 0.0, 0.0, -1.0e7, 0.0),
}


@pytest.mark.graph
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_bad_wrenches_are_refused_held_and_diagnosed_by_the_slave_plant(tmp_path: Path, mode: str) -> None:
    """Bad commands stamped with the current time, as a rogue publisher would send them."""
    repeats = 10
    # Long enough for either mode (lockstep runs several times faster than real time); stopped early.
    with live_graph(tmp_path, mode=mode, duration=60.0, publish=[T.WRENCH_CMD]) as (g, inj):
        assert wait_for(lambda: inj.clock_ns() > seconds_to_ns(1.0), 20.0), "clock did not run"
        # The slave plant is the command's one reader (the master's input is fixed).
        assert inj.wait_matched(T.WRENCH_CMD, 1)
        t_inject = time.monotonic()
        for _ in range(repeats):
            for values in WRENCH_FAULTS.values():
                inj.publish(T.WRENCH_CMD, inj.wrench_msg(values, inj.clock_ns()))
            time.sleep(0.01)
        sent = repeats * len(WRENCH_FAULTS)

        # Diagnosed while it happens: the slave plant's command status goes WARN with the count.
        def diag_count() -> int:
            ds = [d for d in inj.diags(since=t_inject, match="auv_s_plant: command") if d.level == WARN]
            return max((int(d.values.get("rejected", "0")) for d in ds), default=0)

        assert wait_for(lambda: diag_count() >= sent, 10.0), diag_count()
        t_end = inj.clock_ns() + seconds_to_ns(1.0)
        wait_for(lambda: inj.clock_ns() >= t_end, 10.0)  # the plant runs on the held command a while
        codes = g.stop()
        stats = g.stats
    assert all(rc in (0, None) for rc in codes.values()), codes
    plant = stats["auv_s_plant"]
    assert plant is not None and plant.get("rejected") == {T.WRENCH_CMD: sent}, plant
    # Held, never applied: a single 1e9 N sample on the 215 kg slave would reach ~5e4 m/s.
    odom = inj.odom(T.ODOM_SLAVE, since=t_inject)
    assert len(odom) > 50, "too few slave states after the injection"
    assert all(o.finite for o in odom)
    assert max(o.speed for o in odom) < 5.0
    # The controller's own commands stayed sane throughout.
    assert_commands_sane(inj.wrenches(), SC.wrench_limit)
