"""``--engine`` of ``auv-sync simulate`` and ``compare``: the compiled core gives simulate()'s outputs,
says which engine ran and whether it compiled, and a mission it does not implement falls back
(``auto``) or is refused in one line (``compiled``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from auv_sync_ros.cli import main
from auv_sync_ros.commands import engine as E
from auv_sync_ros.core import CONTROLLERS, Scenario, Trajectory, fast
from auv_sync_ros.errors import ConfigError, UnsupportedError
from test.test_fast_core import assert_same

pytestmark = pytest.mark.usefixtures("compiled_core")

SHORT = ["--duration", "5"]


def _simulate(tmp: Path, name: str, *argv: str) -> tuple[dict, Trajectory, str]:
    out = tmp / name
    rc = main(["simulate", *SHORT, "--out", str(out), *argv])
    assert rc == 0
    metrics = json.loads((out / "metrics.json").read_text())
    return metrics, Trajectory.load_npz(out / "trajectory.npz"), str(out)


@pytest.mark.parametrize("scenario", ["nominal", "acoustic"])
def test_simulate_writes_the_same_outputs_on_both_engines(tmp_path: Path, scenario: str, capsys) -> None:
    mp, tp, _ = _simulate(tmp_path, "py", "--scenario", scenario, "--engine", "python")
    err_py = capsys.readouterr().err
    mc, tc, _ = _simulate(tmp_path, "c", "--scenario", scenario, "--engine", "compiled")
    err_c = capsys.readouterr().err
    assert "engine python (asked for)" in err_py
    # The session's warm-up compiled the nominal mission; a link mission may compile its channel's kernels.
    want = "loaded from the cache" if scenario == "nominal" else ""
    assert f"engine compiled (asked for; osm_adp: {want}" in err_c, err_c
    mp.pop("wall_time_s")
    mc.pop("wall_time_s")
    assert mc == mp
    assert_same(tc, tp)


def test_compare_runs_every_controller_on_the_compiled_core(tmp_path: Path, capsys) -> None:
    rc = main(["compare", *SHORT, "--controllers", "osm_adp,pid", "--engine", "compiled",
               "--out", str(tmp_path / "c")])  # fmt: skip
    assert rc == 0
    err = capsys.readouterr().err
    assert err.count("engine compiled") == 1, err  # said once, for the first mission
    metrics = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert set(metrics) == {"osm_adp", "pid"}
    assert "auv_sync_ros.core.fast" in (tmp_path / "c" / "report.md").read_text()


def test_auto_takes_python_when_the_cache_is_cold_or_the_missions_are_short(monkeypatch) -> None:
    short = Scenario(duration=20.0)
    long = Scenario(duration=2000.0)
    monkeypatch.setattr(fast, "cache_is_warm", lambda controllers: False)
    cold = E.choose("auto", long, ("osm_adp",))
    assert cold.engine == "python" and "cache is cold" in cold.reason
    monkeypatch.setattr(fast, "cache_is_warm", lambda controllers: True)
    few = E.choose("auto", short, ("osm_adp",))
    assert few.engine == "python" and "less than" in few.reason, few
    many = E.choose("auto", long, ("osm_adp", "adp"))
    assert many.engine == "compiled", many
    assert E.choose("python", long, ("osm_adp",)).engine == "python"


def test_warm_up_marks_the_cache_warm() -> None:
    fast.warm_up(("osm_adp",))
    assert fast.cache_is_warm(("osm_adp",))
    assert fast.cache_is_warm(CONTROLLERS)  # the session's warm-up took them all
    assert not fast.cache_is_warm(("no_such_controller",))


@dataclasses.dataclass(frozen=True)
class _Future(Scenario):
    """A scenario with a key the compiled core has never heard of (as a new feature adds one)."""

    sonar_rate: float = 0.0


def test_a_key_the_compiled_core_lacks_is_refused_by_name_only_when_set() -> None:
    fast.check_supported(_Future())  # at its default: the compiled mission is the same
    with pytest.raises(UnsupportedError) as exc:
        fast.simulate_fast(_Future(duration=1.0, sonar_rate=2.0))
    assert exc.value.feature == "sonar_rate"
    assert str(exc.value) == "the compiled core does not support the scenario key sonar_rate (set to 2.0)"
    auto = E.choose("auto", _Future(sonar_rate=2.0), ("osm_adp",))
    assert auto.engine == "python" and "sonar_rate" in auto.reason
    with pytest.raises(ConfigError, match="sonar_rate"):
        E.choose("compiled", _Future(sonar_rate=2.0), ("osm_adp",))


def test_a_sub_key_the_compiled_core_lacks_is_refused(monkeypatch) -> None:
    monkeypatch.setitem(fast.SUPPORTED, "current", ("speed", "direction"))  # as if 'vertical' were new
    sc = dataclasses.replace(Scenario(), current=dataclasses.replace(Scenario().current, vertical=0.1))
    with pytest.raises(UnsupportedError, match=r"current\.vertical \(set to 0\.1\)"):
        fast.check_supported(sc)


def test_engine_compiled_on_an_unsupported_mission_exits_2_with_one_line(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setitem(fast.SUPPORTED, "current", ("direction",))
    out = tmp_path / "o"
    rc = main(["simulate", "--scenario", "current", *SHORT, "--engine", "compiled", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["auv-sync simulate: error: --engine compiled: the compiled core does not support the "
                   "scenario key current.speed (set to 0.3); use --engine python"], err
    assert not out.exists()  # nothing written
    rc = main(["simulate", "--scenario", "current", *SHORT, "--out", str(out)])  # auto
    assert rc == 0
    assert "engine python (auto: the compiled core does not support the scenario key current.speed" in (
        capsys.readouterr().err
    )
