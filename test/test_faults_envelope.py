"""Fault table rows 3 and 4, against a live graph (lockstep where the outcome can be compared with
the offline simulation of the same scenario):

* row 3: |s_i| >= rho_i from the start (initial offset beyond rho0), and after a disturbance kick
  mid-run (realtime, no offline reference): finite, bounded commands
  through the documented guard (``StepResult.guard``, ``guard`` in the status), WARN/ERROR on
  ``/diagnostics``, counted in the metrics (``envelope_violations`` of ``auv-sync analyze``);
* row 4: weight updates that would leave the bound (learning rate k1 = 1e6): the update is refused
  and the weights held (adaptation frozen for that sample, the core's documented choice), ERROR on
  ``/diagnostics``, commands finite and bounded.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.core import ControllerState, Scenario, make_controller, simulate
from auv_sync_ros.interface import topics as T
from test.faults.graphs import assert_clean_exit, assert_commands_sane, live_graph
from test.faults.injector import ERROR, WARN, wait_for

DURATION = 3.0
NS = 1_000_000_000


def _statuses(inj: object) -> list[dict[str, list[float]]]:
    return [s.fields for s in sorted(inj.statuses(), key=lambda s: s.fields["t"][0])]  # type: ignore[attr-defined]


@pytest.mark.graph
def test_envelope_violation_goes_through_the_guard_is_diagnosed_and_counted(tmp_path: Path) -> None:
    base = Scenario()
    # Slave 10 m behind the master's x: s_x(0) = -12 m/s, four times rho0 = 3.
    sc = replace(base, eta0_slave=(-10.0, 0.0, 0.0, 0.0, 0.0), duration=DURATION)
    with live_graph(tmp_path, scenario=sc, mode="lockstep", duration=DURATION, record=True) as (g, inj):
        g.wait(timeout=120)
        g.stop()
    assert_clean_exit(g)
    st = _statuses(inj)
    n = round(DURATION / sc.dt) + 1
    assert len(st) == n
    guard = np.array([s["guard"][0] for s in st]) > 0.5
    ratio = np.array([max(abs(a) / b for a, b in zip(s["s"], s["rho"], strict=True)) for s in st])
    assert guard[0] and ratio[0] >= 1.0, (guard[0], ratio[0])
    # The documented guard, bit for bit as offline: same samples guarded, same commands.
    ref = simulate(sc, "osm_adp")
    assert np.array_equal(guard, ref.guard)
    wrench = np.array([s["wrench"] for s in st])
    assert np.max(np.abs(wrench - ref.wrench_s)) <= 1e-9
    tau = np.array([s["tau"] for s in st])
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) < np.array(sc.osm_adp.gamma))
    assert_commands_sane(inj.wrenches(), sc.wrench_limit)
    # Diagnosed: the monitor's envelope status reached ERROR (|s|/rho >= 1).
    env = inj.diags(match="monitor: envelope")
    assert any(d.level == ERROR for d in env), [(d.level, d.message) for d in env]
    # Counted in the metrics of the recorded run.
    out = tmp_path / "analysis"
    exe = str(Path(sys.executable).with_name("auv-sync"))
    p = subprocess.run([exe, "analyze", str(tmp_path / "bag"), "--out", str(out), "--no-figures"],
                       capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert p.returncode == 0, p.stderr
    (metrics,) = json.loads((out / "metrics.json").read_text()).values()
    violations = int(np.count_nonzero(ratio >= 1.0))
    print(f"envelope: {int(guard.sum())} guarded samples, {violations} with |s|/rho >= 1, "
          f"metrics envelope_violations = {metrics['envelope_violations']}")  # fmt: skip
    assert metrics["envelope_violations"] == violations > 0


@pytest.mark.graph
def test_disturbance_kick_beyond_the_envelope_stays_bounded_and_is_diagnosed(tmp_path: Path) -> None:
    """A kick mid-run (realtime): the injector floods the slave with a valid but large surge force for
    0.3 s, so |s| leaves the shrunken envelope; the controller goes on through the guard."""
    sc = Scenario()
    kick = (sc.wrench_limit[0], 0.0, 0.0, 0.0, 0.0)  # 5 kN surge, at the limit: accepted by the plant
    with live_graph(tmp_path, mode="realtime", duration=60.0, publish=[T.WRENCH_CMD]) as (g, inj):
        assert wait_for(lambda: inj.clock_ns() > 3 * NS, 30.0), "clock did not run"
        t_kick = time.monotonic()
        while time.monotonic() < t_kick + 0.3:
            inj.publish(T.WRENCH_CMD, inj.wrench_msg(kick, inj.clock_ns()))
            time.sleep(0.002)
        t_after = time.monotonic()
        assert wait_for(lambda: len(inj.statuses(since=t_after)) >= 150, 20.0), "the controller stopped"
        g.stop()
    assert_clean_exit(g)
    after = [s.fields for s in inj.statuses(since=t_kick)]
    ratio = [max(abs(a) / b for a, b in zip(s["s"], s["rho"], strict=True)) for s in after]
    guarded = sum(s["guard"][0] > 0.5 for s in after)
    print(f"kick: max |s|/rho = {max(ratio):.2f}, {guarded} guarded steps of {len(after)} after the kick")
    assert max(ratio) >= 1.0, "the kick did not leave the envelope (test too weak)"
    assert guarded > 0
    tau = np.array([s["tau"] for s in after])
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) < np.array(sc.osm_adp.gamma))
    assert_commands_sane(inj.wrenches(), sc.wrench_limit)
    env = inj.diags(since=t_kick, match="monitor: envelope")
    assert any(d.level == ERROR for d in env), [(d.level, d.message) for d in env]


@pytest.mark.graph
def test_weights_beyond_their_bound_are_refused_held_and_diagnosed(tmp_path: Path) -> None:
    base = Scenario()
    sc = replace(base, osm_adp=replace(base.osm_adp, k1=1.0e6), duration=DURATION)
    # How often the core refuses the update in this scenario (the same call sequence as the graph).
    ref = simulate(sc, "osm_adp")
    ctrl = make_controller("osm_adp", sc)
    rows = zip(ref.t, ref.eta_m, ref.nu_m, ref.eta_s, ref.nu_s, ref.weights, strict=True)
    rejected = sum(
        ctrl.step(float(t), (*em, *nm), (*es, *ns), ControllerState(tuple(w))).weights_rejected
        for t, em, nm, es, ns, w in rows
    )
    assert rejected > 100  # the scenario really exercises the bound
    with live_graph(tmp_path, scenario=sc, mode="lockstep", duration=DURATION) as (g, inj):
        g.wait(timeout=120)
        g.stop()
    assert_clean_exit(g)
    st = _statuses(inj)
    weights = np.array([s["weights"] for s in st])
    limit = sc.osm_adp.weight_limit
    assert np.all(np.isfinite(weights)) and np.all(np.abs(weights) <= limit)
    # Held, as the core documents: the graph's weights are the offline ones (W used at each sample),
    # sample by sample for the statuses this test's own reader got (it missed 51 of 301 once, in a
    # fresh clone's loaded graph phase).
    ks = np.array([round(s["t"][0] / sc.dt) for s in st])
    assert len(set(ks.tolist())) >= len(ref.t) // 2, len(ks)
    assert np.max(np.abs(weights - ref.weights[ks])) <= 1e-9
    assert_commands_sane(inj.wrenches(), sc.wrench_limit)
    # ERROR on /diagnostics: the controller must say its adaptation is refusing updates.
    ctrl_diags = inj.diags(match="controller")
    flagged = [d for d in ctrl_diags
               if d.level >= WARN and "weight" in (d.message + " ".join(d.values)).lower()]  # fmt: skip
    print(f"weights: {rejected} refused updates offline; controller diagnostics seen: "
          f"{sorted({(d.level, d.message) for d in ctrl_diags})[:4]}")  # fmt: skip
    assert any(d.level == ERROR for d in flagged), "no ERROR on /diagnostics for refused weight updates"
