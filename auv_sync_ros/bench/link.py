"""The acoustic link (core/link.py): its cost in the lockstep graph, and its effect offline.

``link_figures`` (a section of ``auv-sync bench``): the lockstep graph with the link node
(``master_knowledge: measured`` over the acoustic link, the ``acoustic`` scenario's levels) and the
nominal graph, run alternately in the same benchmark run so both see the same machine load; the
figure is the ratio of their real-time factors (target >= 0.8).

``python -m auv_sync_ros.bench.link`` prints the offline tables of ``docs/master-knowledge.md``:
the estimator's error against AUV-M's true acceleration, hold against predict, and both
controllers under each kind of knowledge (the paper's 200-s mission).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from auv_sync_ros.bench.graph import LockstepRuns, _clock_wall_s, _commands_sent
from auv_sync_ros.bench.results import Figure, figure, not_available, spread
from auv_sync_ros.core import CONTROLLERS, Scenario, compute_metrics, simulate
from auv_sync_ros.core.link import LinkParams, MasterChannel
from auv_sync_ros.core.vehicle import earth_terms, input_gain
from auv_sync_ros.errors import AuvSyncError
from auv_sync_ros.interface import topics

if TYPE_CHECKING:
    from auv_sync_ros.bench.budget import Budget

LINK_SPEED_TARGET = 0.8
_GROUP = "lockstep graph with the link node"
_NOMINAL = "real-time ratio without (same runs' nominal)"


def acoustic(sc: Scenario, **link: Any) -> Scenario:
    """``sc`` with AUV-M known only over the acoustic link (the ``acoustic`` scenario's levels)."""
    return dataclasses.replace(sc, master_knowledge="measured",
                               link=dataclasses.replace(LinkParams(), enabled=True, **link))  # fmt: skip


def _na(reason: str) -> list[Figure]:
    return [
        not_available("link.lockstep_rtf", _GROUP, "real-time ratio with the link", "x", reason),
        not_available("link.nominal_rtf", _GROUP, _NOMINAL, "x", reason),
        not_available("link.speed_ratio", _GROUP, "speed with the link / nominal", "x", reason,
                      target=(">=", LINK_SPEED_TARGET)),
        not_available("link.rss_mib", _GROUP, "peak memory (RSS) of the link node", "MiB", reason),
    ]  # fmt: skip


def link_figures(sc: Scenario, budget: Budget, domain_id: int | None, log: Callable[[str], None],
                 lockstep: LockstepRuns | None = None) -> list[Figure]:  # fmt: skip
    """The link graph's speed against the nominal graph's, measured alternately (or why not); the
    nominal run is ``lockstep``'s under ``budget.shared_nominal``."""
    lockstep = lockstep or LockstepRuns(budget, domain_id)
    mission = budget.lockstep_mission_s
    shared = False
    variants = (("nominal", sc), ("link", acoustic(sc)))
    rtf: dict[str, list[float]] = {"nominal": [], "link": []}
    cores: dict[str, dict[str, float]] = {}
    rss: list[float] = []
    try:
        for i in range(budget.lockstep_runs):
            for name, scen in variants:
                log(f"lockstep graph ({name}): {mission:.0f}-s mission, run {i + 1}/{budget.lockstep_runs}")
                r, _, reused = lockstep.run(scen, mission, 3.0 * mission + 60.0, reuse=name == "nominal")
                shared |= reused
                stats = r.graph.stats
                wall = _clock_wall_s(stats.get("clock"))
                n = _commands_sent(stats)
                if wall is None or n != round(mission / sc.dt) + 1:
                    return _na(f"{name} graph: the controller published {n} commands: the mission "
                               "did not run")
                rtf[name].append(mission / wall)
                cores[name] = r.cpu_cores()
                rss += [r.peaks[topics.LINK]] if topics.LINK in r.peaks else []
    except (AuvSyncError, OSError, RuntimeError) as exc:
        log(f"graph failed: {exc}")
        return _na(f"{type(exc).__name__}: {exc}")
    ratios = [lk / nom for lk, nom in zip(rtf["link"], rtf["nominal"], strict=True)]
    order = "link; nominal: the lockstep section's run" if shared else "nominal, link, alternately"
    cond = {"mission_s": mission, "runs": budget.lockstep_runs, "order": order,
            "link": dataclasses.asdict(acoustic(sc).link), "master_knowledge": "measured",
            "statistic": "median over runs; ratio per pair of neighbouring runs",
            "timed_by": "the clock node's stats (as lockstep.rtf)", "cpu_cores_by_node": cores}  # fmt: skip
    mem = (figure("link.rss_mib", _GROUP, "peak memory (RSS) of the link node", "MiB", max(rss),
                  spread_=spread(rss), conditions=cond) if rss else
           not_available("link.rss_mib", _GROUP, "peak memory (RSS) of the link node", "MiB",
                         "not sampled (the mission ended before the first sample)"))  # fmt: skip
    return [
        figure("link.lockstep_rtf", _GROUP, "real-time ratio with the link", "x",
               spread(rtf["link"])["median"], spread_=spread(rtf["link"]), conditions=cond),
        figure("link.nominal_rtf", _GROUP, _NOMINAL, "x",
               spread(rtf["nominal"])["median"], spread_=spread(rtf["nominal"]), conditions=cond),
        figure("link.speed_ratio", _GROUP, "speed with the link / nominal", "x", spread(ratios)["median"],
               spread_=spread(ratios), target=(">=", LINK_SPEED_TARGET), conditions=cond),
        mem,
    ]  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Offline tables (docs/master-knowledge.md).


def true_master_accel(sc: Scenario, x: Sequence[float]) -> tuple[float, ...]:
    """AUV-M's earth-frame acceleration from its model (only to score the estimate)."""
    a = earth_terms(x, sc.master)[1]
    b = input_gain(x, sc.master, sc.master_input)
    return tuple(p + q for p, q in zip(a, b, strict=True))


def estimator_error(sc: Scenario, noise: float = 0.0, seed: int = 1, after: float = 10.0) -> dict[str, float]:
    """RMS and max error of the estimate over AUV-M's trajectory in ``sc`` (open loop: AUV-M's
    motion does not depend on AUV-S), optionally with white noise of std ``noise`` (m/s, rad/s)
    on the velocities the link carries. Per DOF x, y, z, theta, psi, after ``after`` s."""
    traj = simulate(sc)
    xm = np.hstack([traj.eta_m, traj.nu_m])
    if noise > 0.0:
        xm[:, 5:] += np.random.default_rng(seed).normal(0.0, noise, size=xm[:, 5:].shape)
    true = np.array([true_master_accel(sc, x) for x in np.hstack([traj.eta_m, traj.nu_m])])
    ch = MasterChannel.for_config(dataclasses.replace(sc, master_knowledge="measured"))
    est = np.array([ch.step(k, tuple(x)).accel for k, x in enumerate(xm)])
    late = traj.t >= after
    err = est[late] - true[late]
    return {
        "rms": float(np.sqrt(np.mean(err**2))),
        "max": float(np.abs(err).max()),
        "true_rms": float(np.sqrt(np.mean(true[late] ** 2))),
    }


def _fmt(v: Any) -> str:
    if v is None:
        return "never"
    return f"{v:.3g}"


def _metrics_row(label: str, m: dict[str, Any]) -> str:
    st = [s for s in m["settling_time_s"]]
    settle = "never" if any(s is None for s in st) else f"{max(st):.2f}"
    return (f"| {label} | {m['controller']} | {settle} | {max(m['steady_state_abs_error']):.3g} | "
            f"{max(m['max_abs_wrench_s'][:3]):.0f} | {sum(m['total_variation_tau']):.0f} | "
            f"{m['envelope_violations']} |")  # fmt: skip


def offline_report(sc: Scenario | None = None) -> str:
    """Markdown tables: estimator error, hold vs predict, both controllers per knowledge."""
    sc = sc or Scenario()
    lines = ["## Estimator error (AUV-M's 200-s helix, after 10 s; m/s^2, rad/s^2 over all DOF)", "",
             "| link | tau (s) | velocity noise | RMS error | max error | RMS of the true acceleration |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for name, link in (("every sample (100 Hz, no delay)", {"rate": 100.0, "latency": 0.0, "loss": 0.0}),
                       ("acoustic (2 Hz, 0.3 s, 10 %)", {})):  # fmt: skip
        for tau in (0.0, 0.2, 0.5, 1.0, 2.0):
            for noise in (0.0, 0.01):
                s = acoustic(sc, **link)
                s = dataclasses.replace(s, master_estimator=dataclasses.replace(s.master_estimator, tau=tau))
                e = estimator_error(s, noise)
                lines.append(f"| {name} | {tau:g} | {noise:g} | {e['rms']:.3g} | {e['max']:.3g} | "
                             f"{e['true_rms']:.3g} |")  # fmt: skip
    lines += ["", "## Closed loop (paper's scenario, 200 s)", "",
              "settling: max over DOF of the time |E1_i| stays < 0.05; steady state: max over DOF of mean "
              "|E1_i| over the last 20 s; peak force: max |X|,|Y|,|Z| (N); TV: total variation of tau summed "
              "over DOF; envelope: samples with some |s_i| >= rho_i.", "",
              "| case | controller | settling (s) | steady-state error | peak force (N) | TV of tau "
              "| envelope |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    cases = [
        ("paper (model, no link)", sc),
        ("measured, no link", dataclasses.replace(sc, master_knowledge="measured")),
        ("model, acoustic, predict", dataclasses.replace(acoustic(sc), master_knowledge="model")),
        ("model, acoustic, hold",
         dataclasses.replace(acoustic(sc, between="hold"), master_knowledge="model")),
        ("measured, acoustic, predict (the acoustic scenario)", acoustic(sc)),
        ("measured, acoustic, hold", acoustic(sc, between="hold")),
    ]
    for label, s in cases:
        for c in CONTROLLERS:
            lines.append(_metrics_row(label, compute_metrics(simulate(s, c))))
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m auv_sync_ros.bench.link``: print the offline tables of docs/master-knowledge.md."""
    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.bench.link", description=main.__doc__)
    ap.parse_args(argv)
    sys.stdout.write(offline_report())
    return 0


if __name__ == "__main__":
    sys.exit(main())
