"""Campaign throughput: N missions through the campaign runner on every core, beside simulate() one at a time.

Targets (issue 14): 1,000 missions of 200 s (the bench's scenario with random initial offsets of
AUV-S, OSM-ADP) in <= 60 s on this machine, and >= 20x the throughput of ``simulate()`` run one
mission at a time, measured in the same run. Each campaign runs in a fresh process (``--probe``),
so its peak RSS (the parent that writes the chunks, and the largest worker) is the campaign's own;
it is measured at two campaign sizes to show it flat in the number of runs. The serial figure times
``core.sim.simulate`` on the campaign's first missions in this process, right after the campaign.

``python -m auv_sync_ros.bench.campaign [--missions N | --quick]`` prints the figures as a table.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from auv_sync_ros.bench.budget import FULL, QUICK, Budget
from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.campaign import _engine
from auv_sync_ros.campaign.runner import run_campaign
from auv_sync_ros.campaign.spec import CampaignPlan, plan_from_dict
from auv_sync_ros.campaign.store import Store
from auv_sync_ros.config import scenario_to_dict
from auv_sync_ros.core import Scenario, simulate

GROUP = "campaign (Monte Carlo missions, all cores)"
MISSIONS = 1000
QUICK_MISSIONS = 8
SERIAL_MISSIONS, QUICK_SERIAL = 3, 1
TIME_TARGET_S = 60.0
RATIO_TARGET = 20.0
CONTROLLER = "osm_adp"
OFFSETS: dict[str, Any] = {
    "slave.eta0[0]": {"uniform": [-1.0, 3.0]},
    "slave.eta0[1]": {"uniform": [-1.0, 3.0]},
    "slave.eta0[2]": {"uniform": [-1.0, 3.0]},
    "slave.eta0[4]": {"uniform": [-0.3, 0.3]},
}
"""Random initial offsets of AUV-S (m, m, m, rad), as in config/campaigns/offsets.yaml."""


def bench_plan(sc: Scenario, missions: int, seed: int = 1) -> CampaignPlan:
    """The benchmark's campaign: ``missions`` runs of ``sc`` with random initial offsets, OSM-ADP."""
    spec = {"controllers": [CONTROLLER], "seed": seed, "samples": missions, "vary": OFFSETS}
    return plan_from_dict(spec, base=scenario_to_dict(sc))


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = [int(x) for x in Path(f"/proc/{p}/task/{p}/children").read_text().split()]
        except OSError:
            continue
        out += kids
        todo += kids
    return out


def _hwm_mib(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


class _WorkerPeak(threading.Thread):
    """Polls the peak RSS (VmHWM) of this process's descendants: the pool's workers are forked by the
    forkserver, so ``RUSAGE_CHILDREN`` never sees them."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.peak = 0.0
        self.stop = threading.Event()

    def run(self) -> None:
        me = os.getpid()
        while not self.stop.wait(0.1):
            for pid in _descendants(me):
                self.peak = max(self.peak, _hwm_mib(pid))


def _probe(sc_json: str, missions: int, workers: int) -> dict[str, Any]:
    """Run one campaign in this (fresh) process; wall time and peak RSS of this process and its workers."""
    sc_data = json.loads(sc_json)
    from auv_sync_ros.config import scenario_from_dict

    plan = bench_plan(scenario_from_dict(sc_data), missions)
    with tempfile.TemporaryDirectory(prefix="auv_sync_campaign_bench_") as d:
        store = Store(Path(d) / "out", plan, _engine.metric_columns())
        peak = _WorkerPeak()
        peak.start()
        t0 = time.perf_counter()
        run_campaign(plan, store, workers=workers)
        store.assemble()
        wall = time.perf_counter() - t0
        peak.stop.set()
        peak.join()
    return {
        "wall_s": wall,
        "missions": missions,
        "workers": workers,
        "rss_parent_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_worker_mib": peak.peak,
    }


def _run_probe(sc: Scenario, missions: int, workers: int) -> dict[str, Any]:
    cmd = [
        sys.executable,
        "-m",
        "auv_sync_ros.bench.campaign",
        "--probe",
        str(missions),
        "--workers",
        str(workers),
        "--scenario-json",
        json.dumps(scenario_to_dict(sc)),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise RuntimeError((r.stderr.strip().splitlines() or ["probe failed"])[-1])
    return dict(json.loads(r.stdout.strip().splitlines()[-1]))


def campaign_figures(sc: Scenario, budget: Budget, missions: int | None = None) -> list[Figure]:
    """Missions/s of the campaign runner and of serial simulate(), their ratio, RTF per core, peak RSS."""
    n = missions if missions is not None else (QUICK_MISSIONS if budget.quick else MISSIONS)
    n_serial = QUICK_SERIAL if budget.quick else SERIAL_MISSIONS
    cores = os.cpu_count() or 1
    cond = {
        "missions": n,
        "mission_s": sc.duration,
        "controller": CONTROLLER,
        "workers": cores,
        "scenario": "the bench's scenario + random initial offsets of AUV-S (config/campaigns/offsets.yaml)",
    }
    small_n = max(2, n // 10)
    try:
        small = _run_probe(sc, small_n, cores)
        big = _run_probe(sc, n, cores)
    except (RuntimeError, OSError, ValueError) as exc:
        return [
            not_available(
                "campaign.missions_per_s", GROUP, "campaign missions/s", "1/s", str(exc), conditions=cond
            )
        ]
    plan = bench_plan(sc, n)
    serial = []
    for i in range(n_serial):
        one = plan.scenario(i)
        t0 = time.perf_counter()
        simulate(one, CONTROLLER)
        serial.append(time.perf_counter() - t0)
    rate = n / big["wall_s"]
    serial_rate = 1.0 / (sum(serial) / len(serial))
    figs = [
        figure(
            "campaign.wall_s",
            GROUP,
            f"wall time of {n} missions",
            "s",
            big["wall_s"],
            target=("<=", TIME_TARGET_S) if n >= MISSIONS else None,
            conditions=cond,
        ),
        figure(
            "campaign.projected_1000_s",
            GROUP,
            "projected wall time of 1000 missions (from missions/s)",
            "s",
            MISSIONS / rate,
            target=("<=", TIME_TARGET_S),
            conditions=cond,
        ),
        figure("campaign.missions_per_s", GROUP, "campaign missions/s", "1/s", rate, conditions=cond),
        figure(
            "campaign.serial_missions_per_s",
            GROUP,
            "simulate() one at a time, missions/s",
            "1/s",
            serial_rate,
            spread_=spread(serial),
            conditions={**cond, "missions": n_serial, "workers": 1},
        ),
        figure(
            "campaign.ratio",
            GROUP,
            "throughput ratio campaign / serial simulate()",
            "x",
            rate / serial_rate,
            target=(">=", RATIO_TARGET),
            conditions=cond,
        ),
        figure(
            "campaign.rtf_per_core",
            GROUP,
            "real-time factor per core (simulated s / wall s / cores)",
            "x",
            rate * sc.duration / cores,
            conditions=cond,
        ),
    ]
    for label, probe in (("small", small), ("large", big)):
        c = {**cond, "missions": probe["missions"]}
        figs.append(
            figure(
                f"campaign.rss_parent_{label}",
                GROUP,
                f"peak RSS of the campaign process, {probe['missions']} missions",
                "MiB",
                probe["rss_parent_mib"],
                conditions=c,
            )
        )
        figs.append(
            figure(
                f"campaign.rss_worker_{label}",
                GROUP,
                f"peak RSS of the largest pool process (worker, forkserver), {probe['missions']} missions",
                "MiB",
                probe["rss_worker_mib"],
                conditions=c,
            )
        )
    figs.append(unreachable_scheduler_figure())
    return figs


SCHEDULER_TARGET_S = 10.0
CLOSED_PORT = "tcp://127.0.0.1:9"
"""A loopback port nothing listens on (discard): the client is refused and retries until it gives up."""


def unreachable_scheduler_figure() -> Figure:
    """Wall time of ``auv-sync campaign ... --scheduler`` against no scheduler, process start to exit 2."""
    label = "unreachable --scheduler: command start to exit 2"
    cond = {"address": CLOSED_PORT, "spec": "2 runs of 1 s (never run)"}
    with tempfile.TemporaryDirectory(prefix="auv_sync_bench_sched_") as tmp:
        spec = Path(tmp) / "spec.yaml"
        spec.write_text("duration: 1\nsamples: 2\nvary:\n  slave.eta0[0]: {uniform: [-1.0, 3.0]}\n")
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "auv_sync_ros", "campaign", str(spec), "--out",
                            str(Path(tmp) / "out"), "--scheduler", CLOSED_PORT],
                           capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
        wall = time.perf_counter() - t0
    if p.returncode != 2 or "--scheduler" not in p.stderr:
        return not_available("campaign.unreachable_scheduler_s", GROUP, label, "s",
                             f"exit {p.returncode}: {p.stderr.strip()[-200:]}", conditions=cond)  # fmt: skip
    return figure("campaign.unreachable_scheduler_s", GROUP, label, "s", wall,
                  target=("<=", SCHEDULER_TARGET_S), conditions=cond)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """``python -m auv_sync_ros.bench.campaign``: the campaign figures of the paper's scenario as a table."""
    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.bench.campaign", description=main.__doc__)
    ap.add_argument(
        "--missions",
        type=int,
        help=f"missions of the campaign (default {MISSIONS}; --quick {QUICK_MISSIONS})",
    )
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", metavar="FILE.json", help="also write the figures as JSON")
    ap.add_argument("--probe", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help=argparse.SUPPRESS)
    ap.add_argument("--scenario-json", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.probe is not None:
        print(json.dumps(_probe(args.scenario_json or "{}", args.probe, args.workers)))
        return 0
    figs = campaign_figures(Scenario(), QUICK if args.quick else FULL, args.missions)
    for f in figs:
        v = f["value"]
        tgt = f["target"]
        meets = (
            ""
            if tgt is None
            else f"  target {tgt['op']} {tgt['value']:g}: {'met' if f['meets_target'] else 'MISSED'}"
        )
        print(f"{f['label']:<62} {v if isinstance(v, str) else format(v, '.4g'):>10} {f['unit']}{meets}")
    if args.out:
        Path(args.out).write_text(json.dumps(figs, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
