"""The compiled mission (core/fast.py) is simulate(): every controller, every sea condition of the
library, a lost mission, random offsets and gains; and it compiles the core's own code."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from auv_sync_ros.config import load_scenario, scenario_names
from auv_sync_ros.core import CONTROLLERS, Scenario, Trajectory, fast, simulate
from auv_sync_ros.errors import ModelError, UnsupportedError

SHORT = 12.0  # s: every condition has acted (the link's first losses, the lag, waves, noise)
HARSH = 60.0  # s: the harsh sea's current and waves have pushed every controller for a while

pytestmark = pytest.mark.usefixtures("compiled_core")  # one compile per machine and source version


def assert_same(a: Trajectory, b: Trajectory) -> None:
    """Every field of the two trajectories equal, arrays to <= 1e-9 (None where the other is None)."""
    for f in dataclasses.fields(Trajectory):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
            assert va is not None and vb is not None, f.name
            assert va.shape == vb.shape and va.dtype == vb.dtype, f.name
            if va.size:
                diff = np.max(np.abs(va.astype(float) - vb.astype(float)))
                assert diff <= 1e-9, (f.name, diff)
        else:
            assert va == vb, f.name


def _mission(name: str, duration: float) -> Scenario:
    return load_scenario(scenario=name, overrides=[f"duration={duration:g}"])


@pytest.mark.parametrize("name", scenario_names())
def test_every_controller_in_every_sea_is_simulate(name: str) -> None:
    sc = _mission(name, HARSH if name == "harsh" else SHORT)
    if sc.navigation.on:  # not compiled yet (docs/navigation.md): refused by name, never run wrong
        with pytest.raises(UnsupportedError, match=r"navigation\.mode"):
            fast.simulate_fast(sc, "osm_adp")
        return
    for controller in CONTROLLERS:
        assert_same(fast.simulate_fast(sc, controller), simulate(sc, controller))


def test_the_white_body_wrench_is_simulate() -> None:
    """``waves.*.white_density`` (navigation's unmodelled forcing) reaches the compiled plant
    through the same wave table, with the navigation scenario's densities."""
    nav = load_scenario(scenario="navigation")
    dens = [f"waves.{v}.white_density=[{','.join(map(repr, nav.plant_conditions(v).waves.white_density))}]"
            for v in ("master", "slave")]  # fmt: skip
    sc = load_scenario(scenario="waves", overrides=[f"duration={SHORT:g}", *dens])
    assert any(sc.plant_conditions("slave").waves.white_density)
    for controller in ("osm_adp", "pid"):
        assert_same(fast.simulate_fast(sc, controller), simulate(sc, controller))


@pytest.mark.parametrize("controller", ["osm_adp", "adp"])
def test_the_paper_mission_is_simulate(controller: str) -> None:
    sc = Scenario()  # nominal, 200 s
    a = fast.simulate_fast(sc, controller)
    assert len(a) == 20001
    assert_same(a, simulate(sc, controller))


def test_a_lost_mission_raises_the_same_model_error() -> None:
    sc = _mission("harsh", 200.0)  # the PID loses AUV-S at t = 118 s (docs/scenarios.md)
    with pytest.raises(ModelError) as slow:
        simulate(sc, "pid")
    with pytest.raises(ModelError) as quick:
        fast.simulate_fast(sc, "pid")
    assert type(quick.value) is type(slow.value)
    assert str(quick.value) == str(slow.value)
    assert str(quick.value).startswith("slave state at t = 118.")


def test_a_lost_master_raises_the_same_model_error() -> None:
    # AUV-M alone is pushed past the pitch limit: the error names it, as simulate()'s does.
    sc = dataclasses.replace(Scenario(duration=5.0), master_input=(0.0, 0.0, 0.0, 4000.0, 0.0))
    with pytest.raises(ModelError) as slow:
        simulate(sc, "osm_adp")
    with pytest.raises(ModelError) as quick:
        fast.simulate_fast(sc, "osm_adp")
    assert str(quick.value) == str(slow.value)
    assert str(quick.value).startswith("master state at t = ")


def test_random_offsets_and_gains_are_simulate() -> None:
    rng = np.random.default_rng(14)
    base = Scenario(duration=15.0)
    for _ in range(3):
        off = rng.uniform(-2.0, 2.0, 5) * (1, 1, 1, 0.2, 1)
        osm = dataclasses.replace(base.osm_adp, k1=float(rng.uniform(0.1, 2.0)),
                                  K=tuple(float(v) for v in rng.uniform(0.5, 2.0, 5)))  # fmt: skip
        sc = dataclasses.replace(base, eta0_slave=tuple(float(v) for v in off), osm_adp=osm)
        for controller in ("osm_adp", "osm_adp_sampled", "adp"):
            assert_same(fast.simulate_fast(sc, controller), simulate(sc, controller))


def test_the_compiled_code_is_the_core_code() -> None:
    c = fast.compiled()
    for mod, names in fast.KERNELS.items():
        for n in names:
            py = getattr(mod, n)
            assert not hasattr(py, "py_func"), f"{mod.__name__}.{n} was replaced in its module"
            assert c.kernels[n].py_func.__code__ is py.__code__, n
    for n, d in c.loop.items():
        assert d.py_func.__code__ is getattr(fast, n).__code__, n
    for d in c.missions.values():
        assert d.py_func.__code__ is fast._slave_run.__code__


def test_missions_sharing_auv_m_reuse_its_mission_and_stay_simulate() -> None:
    """AUV-M's side is kept for the next mission when nothing of AUV-M changed (a campaign of
    offsets): the results are still simulate()'s, a changed AUV-M is recomputed, and a caller that
    writes into its Trajectory does not reach the next mission."""
    base = _mission("acoustic", SHORT)  # the link: the Python channel is the cached part's cost
    first = fast.simulate_fast(base, "osm_adp")
    first.eta_m[:] = 0.0
    assert first.eta_m_seen is not None
    first.eta_m_seen[:] = 0.0
    moved = dataclasses.replace(base, eta0_slave=(0.5, -0.3, 0.2, 0.0, 0.1))
    assert len(fast._master_memo) == 1
    key, side = next(iter(fast._master_memo.items()))
    assert_same(fast.simulate_fast(moved, "adp"), simulate(moved, "adp"))
    assert fast._master_memo.get(key) is side  # reused, not recomputed
    other = dataclasses.replace(moved, eta0_master=(2.5, 2.0, 2.0, 0.0, 0.0))
    assert_same(fast.simulate_fast(other, "osm_adp"), simulate(other, "osm_adp"))
    assert next(iter(fast._master_memo)) != key


def test_the_compiled_channel_is_the_link_nodes_channel_past_a_block_of_loss_draws() -> None:
    # 50 Hz for 30 s: 1,500 transmissions, past the first block of 1,024 loss draws; half lost, so
    # long runs of losses age the prediction past its acceleration horizon.
    sc = load_scenario(scenario="acoustic", overrides=["duration=30", "link.rate=50", "link.loss=0.5"])
    a, b = fast.simulate_fast(sc, "osm_adp"), simulate(sc, "osm_adp")
    assert_same(a, b)
    assert a.master_age is not None and float(np.max(a.master_age)) > 0.1


def test_a_standoff_mission_is_simulate() -> None:
    """The shaped offset (core/standoff.py) and its feed-forward, compiled: every controller, over
    the link (measured knowledge) too."""
    sc = _mission("nominal", SHORT)
    sc = dataclasses.replace(sc, offset=(-5.0, 1.0, 1.0, 0.3))
    for controller in CONTROLLERS:
        assert_same(fast.simulate_fast(sc, controller), simulate(sc, controller))
    measured = load_scenario(scenario="acoustic", overrides=[f"duration={SHORT:g}", "offset=[-5, 1, 1, 0.3]"])
    assert_same(fast.simulate_fast(measured, "osm_adp"), simulate(measured, "osm_adp"))
