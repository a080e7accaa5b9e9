"""Campaigns (issue 14): spec expansion, the table, resume after Ctrl-C, a killed worker, Dask.

Missions are short (a few s simulated); the interrupt and worker-death tests size their campaign
from a measured mission, so they still interrupt a running campaign when the engine is 40x faster.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from auv_sync_ros.campaign import _engine, plan_from_dict
from auv_sync_ros.campaign.runner import run_campaign, run_chunk
from auv_sync_ros.campaign.spec import MAX_MISSIONS, format_value, load_plan
from auv_sync_ros.campaign.store import CHUNKS, Store, read_table
from auv_sync_ros.core import DOF_NAMES
from auv_sync_ros.errors import ConfigError

pytestmark = pytest.mark.usefixtures("compiled_core")  # one compile per machine and source version

ENV = {**os.environ, "MPLBACKEND": "Agg"}
SPEC: dict[str, Any] = {
    "scenario": "nominal",
    "duration": 3,
    "controllers": ["osm_adp", "adp"],
    "seed": 7,
    "samples": 3,
    "chunk": 2,
    "vary": {
        "slave.eta0[0]": {"uniform": [-1.0, 3.0]},
        "slave.eta0[2]": {"normal": [0.0, 0.5]},
        "osm_adp.mu": {"values": [0.5, 1.0]},
    },
}


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_sync_ros", *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENV,
    )


def write_spec(path: Path, spec: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return path


def local_table(spec: dict[str, Any], out: Path, workers: int = 2) -> pa.Table:
    plan = plan_from_dict(spec)
    store = Store(out, plan, _engine.metric_columns())
    run_campaign(plan, store, workers=workers)
    return store.assemble()


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pa.Table]:
    """The CLI's campaign of :data:`SPEC` (6 runs x 2 controllers) and its table."""
    d = tmp_path_factory.mktemp("small")
    spec = write_spec(d / "spec.yaml", SPEC)
    r = cli("campaign", str(spec), "--out", str(d / "out"), "--workers", "2")
    assert r.returncode == 0, r.stderr
    return d, read_table(d / "out")


def test_run_values_depend_only_on_spec_and_run_index() -> None:
    a = plan_from_dict(SPEC)
    b = plan_from_dict({**SPEC, "chunk": 5})
    assert a.fingerprint() == b.fingerprint()
    assert a.n_runs == 6 and a.columns == ("slave.eta0[0]", "slave.eta0[2]", "osm_adp.mu", "seed")
    assert [a.values(i) for i in range(6)] == [b.values(i) for i in reversed(range(6))][::-1]
    # Sample j sees the same draws (offsets and sea seed) at every grid point; the grid runs slowest.
    v0, v3 = a.values(0), a.values(3)
    assert v0["osm_adp.mu"] == 0.5 and v3["osm_adp.mu"] == 1.0
    assert {k: v for k, v in v0.items() if k != "osm_adp.mu"} == {
        k: v for k, v in v3.items() if k != "osm_adp.mu"
    }
    assert len({a.values(i)["seed"] for i in range(3)}) == 3  # the sea differs per sample
    assert plan_from_dict({**SPEC, "seed": 8}).values(0) != v0
    # The draws follow the spec's key order, so another order is another campaign.
    swapped = {**SPEC, "vary": dict(reversed(list(SPEC["vary"].items())))}
    assert plan_from_dict(swapped).fingerprint() != a.fingerprint()


def test_override_text_reads_back_to_the_same_value() -> None:
    for v in (1e-05, 0.1, -2.5e20, 3.0, 1234567.0, 7, True, "measured"):
        assert yaml.safe_load(format_value(v)) == v


def test_table_has_one_row_per_run_and_controller(small: tuple[Path, pa.Table]) -> None:
    d, table = small
    plan = load_plan(d / "spec.yaml")
    rows = table.to_pylist()
    assert [(r["run_id"], r["controller"]) for r in rows] == [
        (i, c) for i in range(6) for c in ("osm_adp", "adp")
    ]
    cols = table.column_names
    for key in (
        "slave.eta0[0]",
        "slave.eta0[2]",
        "osm_adp.mu",
        "seed",
        "envelope_kept",
        "settled",
        "saturated",
        "status",
        "max_sliding_ratio",
    ):
        assert key in cols
    for metric in ("settling_time_s", "steady_state_abs_error", "max_abs_wrench_s", "total_variation_tau"):
        assert [f"{metric}.{d}" for d in DOF_NAMES] == [c for c in cols if c.startswith(f"{metric}.")]
    for r in rows:
        assert r["status"] == "ok" and r["slave.eta0[0]"] == plan.values(r["run_id"])["slave.eta0[0]"]
        assert r["settled"] == all(r[f"settling_time_s.{d}"] is not None for d in DOF_NAMES)
        for c in cols:  # null, never NaN
            assert not (isinstance(r[c], float) and math.isnan(r[c])), c
    assert (d / "out" / "runs.csv").read_text().count("\n") == 13
    summary = (d / "out" / "summary.md").read_text()
    assert "Wilcoxon" in summary and "Clopper-Pearson" in summary
    assert (d / "out" / "figures" / "ecdf.png").stat().st_size > 10_000


def test_simulate_with_a_runs_values_gives_its_metrics(small: tuple[Path, pa.Table], tmp_path: Path) -> None:
    d, table = small
    plan = load_plan(d / "spec.yaml")
    rows = {(r["run_id"], r["controller"]): r for r in table.to_pylist()}
    for run_id, ctrl in ((1, "osm_adp"), (4, "adp")):
        sets = [a for o in plan.overrides(run_id) for a in ("--set", o)]
        r = cli(
            "simulate", "--scenario", "nominal", "--controller", ctrl, *sets, "--out", str(tmp_path / ctrl)
        )
        assert r.returncode == 0, r.stderr
        m = _engine.flatten(json.loads((tmp_path / ctrl / "metrics.json").read_text()))
        row = rows[(run_id, ctrl)]
        assert m == {k: row[k] for k in m}


def test_export_writes_the_run_in_full(small: tuple[Path, pa.Table]) -> None:
    d, table = small
    r = cli("campaign", str(d / "spec.yaml"), "--out", str(d / "out"), "--export", "4:adp")
    assert r.returncode == 0, r.stderr
    run = d / "out" / "export" / "run-0000004"
    assert (run / "trajectory_adp.npz").is_file() and (run / "report.md").is_file()
    assert len(list((run / "figures").glob("*.png"))) >= 5
    m = json.loads((run / "metrics.json").read_text())
    m = m.get("adp", m)
    row = next(x for x in table.to_pylist() if x["run_id"] == 4 and x["controller"] == "adp")
    assert m["max_abs_wrench_s"] == [row[f"max_abs_wrench_s.{d}"] for d in DOF_NAMES]


def test_a_lost_mission_is_a_row_not_a_crash(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from auv_sync_ros.errors import ModelError

    plan = plan_from_dict({**SPEC, "samples": 1, "vary": {}, "controllers": ["adp"]})
    columns = _engine.metric_columns()

    def lost(sc: Any, ctrl: str) -> Any:
        raise ModelError("slave: |theta| reached the model's limit at t = 1.23 s")

    monkeypatch.setattr(_engine, "ENGINE", lost)
    store = Store(tmp_path / "out", plan, columns)
    store.write_chunk([0], run_chunk(plan, [0]))  # in this process, where the engine is patched
    (row,) = store.assemble().to_pylist()
    assert row["status"] == "lost" and "theta" in row["message"] and row["settled"] is None
    assert row["max_sliding_ratio"] is None


def test_two_dimensional_grid_gets_heat_maps(tmp_path: Path) -> None:
    from auv_sync_ros.cli import main

    spec = {
        "duration": 2,
        "controllers": ["osm_adp"],
        "chunk": 4,
        "heatmap": "peak_force_N",
        "vary": {"osm_adp.k1": {"values": [0.5, 1.0]}, "osm_adp.mu": {"linspace": [0.5, 1.0, 3]}},
    }
    # In this process: the command end to end is the small fixture's (a process of its own each).
    assert main(["campaign", str(write_spec(tmp_path / "g.yaml", spec)), "--out", str(tmp_path / "o")]) == 0
    assert read_table(tmp_path / "o").num_rows == 6
    assert (tmp_path / "o" / "figures" / "heatmap_osm_adp.png").stat().st_size > 10_000


BAD = [
    ({"vary": {"slave.eta9[0]": {"uniform": [0, 1]}}}, "vary.slave.eta9[0]: unknown key"),
    ({"vary": {"slave.eta0[7]": {"uniform": [0, 1]}}}, "vary.slave.eta0[7]: index out of range"),
    ({"bogus": 1}, "bogus: unknown spec key"),
    ({"vary": {"slave.eta0[0]": {"uniform": [1.0, 1.0]}}}, "vary.slave.eta0[0].uniform: low must be < high"),
    ({"vary": {"slave.eta0[0]": {"normal": [0.0, -0.1]}}}, "vary.slave.eta0[0].normal: std must be > 0"),
    ({"vary": {"osm_adp.mu": {"values": []}}}, "vary.osm_adp.mu.values: must be a non-empty list"),
    ({"samples": 0}, "samples: the spec expands to zero runs"),
    ({"samples": MAX_MISSIONS}, "pass --yes"),
    ({"vary": {"osm_adp.mu": {"values": [0.5, -1.0]}}}, "vary.osm_adp.mu: value -1.0"),
    (
        {"samples": 40, "vary": {"osm_adp.mu": {"normal": [0.05, 0.2]}}},
        "error: run 3: osm_adp.mu[0]: must be > 0, got -",
    ),
    ({"controllers": ["osm_adp", "lqr"]}, "controllers: unknown controller 'lqr'"),
    ({"scenario": "no_such"}, "scenario: unknown scenario 'no_such'"),
]


def test_bad_specs_exit_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from auv_sync_ros.cli import main

    for k, (change, want) in enumerate(BAD):
        spec = write_spec(tmp_path / f"bad{k}.yaml", {**SPEC, "samples": 2, **change})
        assert main(["campaign", str(spec), "--out", str(tmp_path / f"o{k}")]) == 2, want
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and want in lines[0], (want, lines)
        assert not (tmp_path / f"o{k}").exists()  # nothing written for a refused spec
    # End to end (no traceback from the process), and an unreachable scheduler: a closed loopback
    # port refuses at once and the client retries until its timeout: the whole command within 10 s.
    spec = write_spec(tmp_path / "ok.yaml", SPEC)
    for args, want in (
        ([str(tmp_path / "bad0.yaml")], BAD[0][1]),
        (
            [str(spec), "--scheduler", "tcp://127.0.0.1:9"],
            "--scheduler: no Dask scheduler answered at tcp://127.0.0.1:9 within 7 s",
        ),
    ):
        t0 = time.monotonic()
        r = cli("campaign", *args, "--out", str(tmp_path / "o"))
        # The 10 s target is a bench figure (campaign.unreachable_scheduler_s), not a timed assert.
        assert r.returncode == 2 and time.monotonic() - t0 < 30
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and want in lines[0] and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "o").exists()


def test_refuses_a_directory_of_another_spec(small: tuple[Path, pa.Table], tmp_path: Path) -> None:
    d, _ = small
    other = write_spec(tmp_path / "other.yaml", {**SPEC, "seed": 8})
    r = cli("campaign", str(other), "--out", str(d / "out"))
    assert r.returncode == 2 and "holds a different campaign" in r.stderr, r.stderr


# -- interruption, a killed worker, Dask ---------------------------------------------------------


@pytest.fixture(scope="module")
def sized(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pa.Table]:
    """A spec sized to take ~4 s on one worker (whatever the engine's speed), and its reference table."""
    d = tmp_path_factory.mktemp("sized")
    plan = plan_from_dict({**SPEC, "duration": 5})
    _engine.run_mission(plan.scenario(0), "adp")  # warm-up (imports, a compiled engine's first call)
    t0 = time.perf_counter()
    for c in SPEC["controllers"]:
        _engine.run_mission(plan.scenario(0), c)
    per_run = time.perf_counter() - t0
    samples = max(6, math.ceil(4.0 / per_run / 2))  # two grid points
    spec = {**SPEC, "duration": 5, "samples": samples, "chunk": 1}
    write_spec(d / "spec.yaml", spec)
    return d, local_table(spec, d / "reference")


def _wait_for_chunks(out: Path, n: int, proc: subprocess.Popen[str], timeout: float = 60) -> None:
    t0 = time.monotonic()
    while len(list((out / CHUNKS).glob("runs-*.parquet"))) < n:
        assert proc.poll() is None, "the campaign ended before it could be interrupted"
        assert time.monotonic() - t0 < timeout
        time.sleep(0.02)


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_the_same_command_completes(sized: tuple[Path, pa.Table]) -> None:
    d, reference = sized
    out = d / "interrupted"
    args = _campaign_cmd(d / "spec.yaml", out, workers=1)
    p = subprocess.Popen(args, stderr=subprocess.PIPE, text=True, env=ENV)
    _wait_for_chunks(out, 2, p)
    workers = [w for c in _children(p.pid) for w in _children(c)]
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    t0 = time.monotonic()  # the workers are ended, not left to finish their chunk
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() - t0 < 5:
        time.sleep(0.05)
    assert workers and not any(Path(f"/proc/{w}").exists() for w in workers)
    assert "the same command again completes the rest" in err and "Traceback" not in err
    done = sum(pq.read_table(f).num_rows for f in (out / CHUNKS).glob("runs-*.parquet")) // 2
    assert 2 <= done < reference.num_rows // 2
    assert not (out / "runs.parquet").exists()
    again = [*args[:-2], "--workers", "2"]
    r = subprocess.run(again, check=False, capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"{done} found done" in r.stderr
    assert read_table(out).equals(reference)


class _Term(Exception):
    pass


def _raise_term(signum: int, frame: object) -> None:
    raise _Term


def test_a_stop_signal_inside_the_pool_wait_is_acted_on_after_it() -> None:
    """The local pool's wait for a chunk holds SIGINT and SIGTERM back to its end (runner._signals_held):
    a KeyboardInterrupt inside ``concurrent.futures.wait`` could leave futures' locks taken and the
    interpreter's exit hung. After the wait the handlers of before act, once, and are back."""
    from auv_sync_ros.campaign import runner

    before = signal.getsignal(signal.SIGINT)
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with runner._signals_held():
            signal.raise_signal(signal.SIGINT)
            reached.append("inside, after the signal")  # without the hold: never reached
    assert reached == ["inside, after the signal"]
    assert signal.getsignal(signal.SIGINT) is before
    old_term = signal.signal(signal.SIGTERM, _raise_term)
    try:
        with pytest.raises(_Term):
            with runner._signals_held():
                signal.raise_signal(signal.SIGTERM)
                signal.raise_signal(signal.SIGINT)  # a second one: only the first is acted on
                reached.append("term held")
        assert reached[-1] == "term held" and signal.getsignal(signal.SIGTERM) is _raise_term
    finally:
        signal.signal(signal.SIGTERM, old_term)


def _campaign_cmd(spec: Path, out: Path, *, workers: int) -> list[str]:
    return [sys.executable, "-m", "auv_sync_ros", "campaign", str(spec), "--out", str(out),
            "--workers", str(workers)]  # fmt: skip


def _children(pid: int) -> list[int]:
    text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    return [int(x) for x in text.split()]


@pytest.mark.slow
def test_a_killed_worker_has_its_chunk_rerun(sized: tuple[Path, pa.Table]) -> None:
    d, reference = sized
    out = d / "killed"
    p = subprocess.Popen(
        _campaign_cmd(d / "spec.yaml", out, workers=2),
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    _wait_for_chunks(out, 1, p)
    # The pool's workers are forked by the forkserver, a child of the campaign process.
    workers = [w for c in _children(p.pid) for w in _children(c)]
    assert workers, "no worker process"
    os.kill(workers[0], signal.SIGKILL)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "a worker process died" in err
    assert read_table(out).equals(reference)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    # 16 one-run tasks (~40 ms each): a worker killed at the second result dies mid-campaign, with
    # up to 14 tasks left. (Not :func:`sized`: that campaign is sized for a Ctrl-C's timing, 7x
    # larger; the scheduler's re-run and the table's equality do not depend on the size.)
    spec = {**SPEC, "duration": 5, "samples": 8, "chunk": 1}
    plan = load_plan(write_spec(tmp_path / "spec.yaml", spec))
    reference = local_table(spec, tmp_path / "reference")
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        ) as cluster,
        Client(cluster) as client,
    ):
        store = Store(tmp_path / "dask", plan, _engine.metric_columns())
        seen: list[int] = []
        killed = False

        def progress(done: int, total: int, elapsed: float) -> None:
            nonlocal killed
            seen.append(done)
            if done >= 2 and not killed:  # a worker dies mid-campaign: the scheduler re-runs its tasks
                killed = True
                nanny = next(iter(cluster.workers.values()))
                os.kill(nanny.process.pid, signal.SIGKILL)

        run_campaign(plan, store, client=client, progress=progress)
        assert killed and seen[-1] == plan.n_runs
        assert store.assemble().equals(reference)


def test_cli_errors_on_bad_options(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "s.yaml", SPEC)
    with pytest.raises(ConfigError, match="out of range"):
        load_plan(spec).values(99)
    r = cli("campaign", str(spec), "--out", str(tmp_path / "o"), "--export", "x")
    assert r.returncode == 2 and "--export: must be RUN_ID" in r.stderr


def test_bench_section_measures_every_figure() -> None:
    from auv_sync_ros.bench.budget import QUICK
    from auv_sync_ros.bench.campaign import campaign_figures
    from auv_sync_ros.bench.results import validate_report
    from auv_sync_ros.core import Scenario

    figs = {f["id"]: f for f in campaign_figures(Scenario(duration=2.0), QUICK, missions=4)}
    for fid in (
        "campaign.wall_s",
        "campaign.missions_per_s",
        "campaign.serial_missions_per_s",
        "campaign.ratio",
        "campaign.rtf_per_core",
        "campaign.rss_parent_small",
        "campaign.rss_worker_large",
        "campaign.unreachable_scheduler_s",
    ):
        assert isinstance(figs[fid]["value"], float) and figs[fid]["value"] > 0, (fid, figs[fid])
    ratio = figs["campaign.missions_per_s"]["value"] / figs["campaign.serial_missions_per_s"]["value"]
    assert figs["campaign.ratio"]["value"] == pytest.approx(ratio)
    assert figs["campaign.ratio"]["target"] == {"op": ">=", "value": 20.0}
    report = {
        "schema": "auv_sync_ros.bench/1",
        "quick": True,
        "date": "",
        "machine": {},
        "load_average": {},
        "noise_note": "",
        "figures": list(figs.values()),
        "wall_time_s": 0.0,
    }
    assert validate_report(report) == []
