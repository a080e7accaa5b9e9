"""The one parameter schema (core/schema.py): checks, messages, the tree the boundaries walk."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from auv_sync_ros.config import LEAVES, load_scenario
from auv_sync_ros.core import Scenario, make_controller
from auv_sync_ros.core.scenario import ControllerConfig
from auv_sync_ros.core.schema import Param, build, leaves, param, validate
from auv_sync_ros.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("p", "value", "message"),
    [
        (Param("float", "x", lo=0.0, hi=1e6), -1.0, "k: must be in [0, 1e+06], got -1.0"),
        (Param("float", "x", lo=0.0, hi=1e6), 2e6, "k: must be in [0, 1e+06], got 2000000.0"),
        (Param("float", "x", lo=0.0, lo_open=True), 0.0, "k: must be > 0, got 0.0"),
        (Param("float", "x", lo=0.0, lo_open=True, hi=0.1), 0.0, "k: must be in (0, 0.1], got 0.0"),
        (Param("float", "x", hi=1.0, hi_open=True), 1.0, "k: must be < 1, got 1.0"),
        (Param("float", "x"), "fast", "k: must be a number, got 'fast'"),
        (Param("float", "x"), True, "k: must be a number, got True"),
        (Param("float", "x"), math.nan, "k: must be finite, got nan"),
        (Param("int", "x", lo=1, hi=10), 1.5, "k: must be an integer, got 1.5"),
        (Param("int", "x", lo=1, hi=10), 0, "k: must be in [1, 10], got 0"),
        (Param("bool", "x"), 1, "k: must be true or false, got 1"),
        (Param("str", "x", choices=("a", "b")), "c", "k: must be one of a, b, got 'c'"),
        (Param("vector", "x", length=5), "big", "k: must be a list of 5 numbers, got str"),
        (Param("vector", "x", length=5), [1.0, 2.0], "k: must have 5 elements, got 2"),
        (Param("vector", "x", length=3, lo=0.0, lo_open=True), [1, 0, 1], "k[1]: must be > 0, got 0.0"),
        (Param("vector", "x", length=3), [1, math.inf, 1], "k[1]: must be finite, got inf"),
    ],
)
def test_one_check_one_message(p: Param, value: object, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        p.check("k", value)
    assert str(info.value) == message


def test_check_normalises() -> None:
    assert Param("vector", "x", length=2).check("k", [1, 2]) == (1.0, 2.0)
    assert Param("float", "x").check("k", 3) == 3.0 and isinstance(Param("float", "x").check("k", 3), float)
    assert Param("vector", "x", length=5, lo=0.0).constraint() == "5 elements, each >= 0"
    assert Param("str", "x", choices=("a", "b")).constraint() == "one of a, b"


def test_the_scenario_file_keys_are_the_schema() -> None:
    """The shipped scenario file's keys are schema leaves, grouped as the schema groups them (today it
    lists every one; a new parameter need not be added there, its default is the schema's)."""

    def flat(d: dict, prefix: str = "") -> set[str]:
        out: set[str] = set()
        for k, v in d.items():
            out |= flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}"}
        return out

    shipped = yaml.safe_load((ROOT / "config" / "paper_scenario.yaml").read_text())
    assert flat(shipped) <= set(LEAVES) and "master.eta0" in flat(shipped)
    assert LEAVES["master.eta0"].attrs == ("eta0_master",)
    assert LEAVES["osm_adp.k1"].attrs == ("osm_adp", "k1") and LEAVES["osm_adp.k1"].default == 0.5


def test_a_new_parameter_is_one_declaration() -> None:
    """Declared on a field, a parameter is checked by its value object and walked by the boundaries."""

    @dataclass(frozen=True)
    class Gains:
        alpha: float = param(0.5, "a new gain", unit="1/s", lo=0.0, hi=2.0)

        def __post_init__(self) -> None:
            validate(self, "gains.")

    [leaf] = list(leaves(Gains))
    assert (leaf.path, leaf.default, leaf.param.unit) == ("alpha", 0.5, "1/s")
    assert build(Gains, {("alpha",): 1}).alpha == 1.0
    with pytest.raises(ConfigError, match=r"^gains.alpha: must be in \[0, 2\], got 3.0$"):
        Gains(alpha=3.0)


def test_cross_field_rules_live_in_the_value_objects() -> None:
    with pytest.raises(ConfigError, match=r"osm_adp.rho_inf\[2\]: must be < osm_adp.rho0\[2\]"):
        load_scenario(None, ["osm_adp.rho_inf[2]=3.0"])
    with pytest.raises(ConfigError, match=r"master\.buoyancy: must equal master\.weight"):
        load_scenario(None, ["master.buoyancy=1.0"])
    with pytest.raises(ConfigError, match=r"slave.eta0\[3\]: \|theta\| must be < 85 deg"):
        load_scenario(None, ["slave.eta0[3]=1.5"])
    with pytest.raises(ConfigError, match="duration: must be a whole number of dt"):
        Scenario(duration=0.015)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["osm_adp.k1[0]=1"], "osm_adp.k1: is not a list; drop the [index]"),
        (["osm_adp.gamma[5]=1"], "osm_adp.gamma[5]: index out of range (the list has 5 elements)"),
        (["osm_adp=1"], "osm_adp: is a group of keys; set one of them, e.g. osm_adp.K"),
        (["master.eta0_master=1"], "master.eta0_master: unknown key"),
        (["k1"], "k1: override must look like KEY=VALUE"),
    ],
)
def test_bad_overrides(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario(None, overrides)
    assert str(info.value).startswith(message)


def test_overrides_compose_and_broadcast() -> None:
    sc = load_scenario(None, ["osm_adp.gamma=2", "osm_adp.gamma[4]=3", "master.input[0]=0.5"])
    assert sc.osm_adp.gamma == (2.0, 2.0, 2.0, 2.0, 3.0)
    assert sc.master_input == (0.5, 1.0, 1.0, 1.0, 1.0) and sc.master == Scenario().master


def test_a_controller_config_is_what_a_controller_sees() -> None:
    """The controller node builds a ControllerConfig; the offline run passes its Scenario: same steps."""
    sc = Scenario()
    cfg = ControllerConfig()
    x_m, x_s = sc.x0_master, sc.x0_slave
    for name in ("osm_adp", "adp"):
        a, b = make_controller(name, sc), make_controller(name, cfg)
        assert a.step(0.5, x_m, x_s, a.initial_state()) == b.step(0.5, x_m, x_s, b.initial_state())
