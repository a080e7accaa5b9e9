"""The Markdown page of a report (the format of docs/performance.md)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from auv_sync_ros.bench.results import NOT_AVAILABLE

METHODS = """\
## How each figure is measured

- **controller step**: `make_controller(...).step` over states spread across a real closed-loop
  mission (transient and steady state), garbage collector off, one warm-up pass; the figure is the
  median over passes of the mean step time. *CPU time* counts only the time this thread ran, so
  it shows what the step costs when other processes compete for the cores.
- **offline mission**: `simulate()` of the scenario (200 s at dt = 0.01 s) after a 1-s warm-up
  mission; real-time ratio = simulated s / wall s.
- **lockstep graph**: the launcher's graph (clock, two plants, controller, monitor; no recorder) on
  a private loopback-only domain, with the launcher's scheduling (`scheduling`: the plants and the
  controller at SCHED_RR when permitted). No probe: a probe is one more reader on the loop's topics
  and slows every step, so the clock node times the mission itself. Wall time runs from t_0 on
  `/clock` to the end of the mission (the monitor's `/sync/progress` at the last step: every
  monitor output out and the controller's last status in); `cpu_ms_per_step` is the CPU
  of every node process summed, per 10-ms step.
- **realtime graph**: the same graph at real-time factor 1 with the recorder on. Jitter is
  |period - dt| between the commands answering consecutive samples; latency is the command's
  source timestamp minus the later of the two states it answers. Stale-input zero wrenches of the
  controller's watchdog are counted (`other_commands`), not timed. *Graph / bare timer*
  (`realtime.jitter_p99_timer_ratio`, `bench/jitter.py`): the same command period jitter p99 as an
  outside reader (the probe, at SCHED_RR above the graph) receives it from the graph without recorder
  and from a bare rclpy node publishing on `auv_s/wrench_cmd` from a 100 Hz timer at the
  controller's priority; graph and timer interleaved, the median over repetitions of the ratio.
- **recorder**: `auv_sync_ros.bench.recorder.recorder_max_rate`, a synthetic publisher at increasing
  rates, counts in the bag compared with the counts published; a "≥" value means every rate tried
  was loss-free (the publisher, not the recorder, set the limit).
- **auv-sync analyze**: `auv_sync_ros.bench.recorder.analyze_speed` on a bag written from an offline
  run: read + metrics + report (+ the figure set, the command's default).
- **peak memory**: `VmHWM` of `/proc/<pid>/status` of every node process, sampled about once a
  second while each graph runs.
- **live view and `auv-sync ctl`** (`bench/liveview.py`, full bench only: its graphs take ~40 s
  and more; the quick report lists the figures as not available). *Latency*: a realtime graph with
  `--foxglove` and a `foxglove.sdk.v1` WebSocket client subscribed to every channel; a publisher in
  a process of its own (default QoS) writes `auv_s/wrench_allocated` at 100 Hz for 8 s stamped with
  the wall-clock publication time; the client subtracts the stamp from its wall-clock receive
  time (p50, p99). *ctl*: `auv-sync ctl state` run 3 times as processes of their own in that graph;
  the service round trip each prints (p50). *Real-time factor ratio*: lockstep missions without /
  with the live view (and a client on every channel), alternately, timed by the clock node; the
  median of the on/off ratio of neighbouring runs.
"""


NOTES_HEADING = "## Measurement notes"
"""Start of the hand-written part of docs/performance.md (why the numbers are what they are);
:func:`keep_notes` carries it over when the page is regenerated."""


def keep_notes(page: str, old: str | None) -> str:
    """``page`` followed by the notes section of ``old`` (the previous page), if it had one."""
    if not old or NOTES_HEADING not in old:
        return page
    return page.rstrip("\n") + "\n\n" + old[old.index(NOTES_HEADING) :]


def _num(v: float) -> str:
    a = abs(v)
    if a == 0 or 0.01 <= a < 1e5:
        return f"{v:.3g}" if a < 100 else f"{v:.0f}"
    return f"{v:.2e}"


def _spread(f: Mapping[str, Any]) -> str:
    sp = f["spread"]
    if not sp:
        return ""
    n = int(sp["n"])
    if n == 1:
        return "1 run"
    return f"IQR {_num(sp['p25'])}–{_num(sp['p75'])}, range {_num(sp['min'])}–{_num(sp['max'])}, n={n}"


def _target(f: Mapping[str, Any]) -> str:
    t = f["target"]
    return "" if t is None else f"{t['op']} {_num(t['value'])}"


def _lower_bound(f: Mapping[str, Any]) -> bool:
    return str(f["conditions"].get("bound", "")).startswith("lower bound")


def _met(f: Mapping[str, Any]) -> str:
    m = f["meets_target"]
    if m is None:
        measured = f["target"] is not None and f["value"] != NOT_AVAILABLE
        return "undetermined (lower bound)" if measured and _lower_bound(f) else ""
    return "yes" if m else "**no**"


def _loads(v: list[float]) -> str:
    return " ".join(f"{x:.2f}" for x in v) or "unknown"


def render(report: Mapping[str, Any]) -> str:
    """The whole page: machine, conditions, and one table row per figure."""
    m = report["machine"]
    ros = ", ".join(f"{k} {v}" for k, v in m.get("ros", {}).items()) or "not installed"
    la = report["load_average"]
    lines = [
        "# Performance",
        "",
        f"Measured by `auv-sync bench{' --quick' if report['quick'] else ''}` on {report['date']} "
        f"({report['wall_time_s']:.0f} s for the whole suite). Regenerate this page with "
        "`auv-sync bench --out bench.json --markdown docs/performance.md`.",
        "",
        *(["**Quick run**: every figure from short runs, for CI (one lockstep run of the nominal graph, "
           "which the link and estimator graphs are compared with); not the numbers to choose a stack by.",
           ""]
          if report["quick"] else []),
        "| machine | |",
        "|---|---|",
        f"| CPU | {m['cpu_model']} |",
        f"| cores | {m['cores']} (usable by the suite: {m['cores_usable']}) |",
        f"| RAM | {m['ram_gib']} GiB |",
        f"| OS | {m['os']} |",
        f"| Python | {m['python']} |",
        f"| ROS 2 | {ros}; RMW {m['rmw_implementation']} |",
        f"| load average (1, 5, 15 min) at start / end | {_loads(la['start'])} / {_loads(la['end'])} |",
        "",
        report["noise_note"],
        "",
        "| group | figure | value | spread | target | met |",
        "|---|---|---|---|---|---|",
    ]
    for f in report["figures"]:
        if f["value"] == NOT_AVAILABLE:
            value = f"not available: {f['reason']}"
        else:
            value = f"{'≥ ' if _lower_bound(f) else ''}{_num(f['value'])} {f['unit']}"
        lines.append(f"| {f['group']} | {f['label']} | {value} | {_spread(f)} | {_target(f)} | {_met(f)} |")
    lines += ["", "Conditions of the figures (JSON `conditions`):", ""]
    # Figures measured together share their conditions: list each set once.
    shared: dict[str, list[str]] = {}
    for f in report["figures"]:
        if f["conditions"]:
            cond = ", ".join(f"{k}={v}" for k, v in f["conditions"].items())
            shared.setdefault(cond, []).append(f"`{f['id']}`")
    lines += [f"- {', '.join(ids)}: {cond}" for cond, ids in shared.items()]
    return "\n".join(lines) + "\n\n" + METHODS
