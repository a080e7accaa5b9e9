"""``auv-sync bench``: measure every performance figure on this machine; JSON report + Markdown table."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from auv_sync_ros.commands.common import scenario_from_args, write_json
from auv_sync_ros.errors import ConfigError

NAME = "bench"
HELP = "benchmark the controller, simulator, ROS graph, recorder and analysis; JSON + Markdown table"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="short runs of every figure (under a minute; for CI, not for the README)")
    parser.add_argument("--long", type=float, metavar="SECONDS",
                        help="instead: one lockstep mission of SECONDS with the recorder; RSS of every node "
                        "at 10 %% and 100 %%, rtf and CPU per step per tenth (e.g. --long 3600)")
    parser.add_argument("--crash-stop", type=int, metavar="N",
                        help="instead: N launches, each with the slave plant SIGKILLed mid-mission; the time "
                        "from the kill to the launcher's exit")
    parser.add_argument("--out", metavar="FILE.json", help="write the report as JSON")
    parser.add_argument("--markdown", metavar="FILE.md",
                        help="write the Markdown page (the format of docs/performance.md)")
    parser.add_argument("--domain-id", type=int, metavar="N",
                        help="ROS_DOMAIN_ID of the benchmark graphs (default: a free one)")
    parser.add_argument("--config", metavar="FILE", help="scenario YAML (default: the paper's scenario)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override one scenario value, e.g. --set dt=0.005 (repeatable); the full run's "
                        "missions are the scenario's duration")
    # The figures are defined on whole missions: the length comes from the scenario, not a flag.
    parser.set_defaults(duration=None)


def _check_file(option: str, value: str | None) -> Path | None:
    """Refuse an output path that cannot be written, before minutes of measuring."""
    if value is None:
        return None
    p = Path(value)
    if p.is_dir():
        raise ConfigError(option, f"{p} is a directory, expected a file")
    parent = p.absolute().parent
    if not parent.is_dir():
        raise ConfigError(option, f"directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(option, f"{parent} is not writable")
    return p


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.bench import FULL, QUICK, render, run_suite, validate_report

    out = _check_file("--out", args.out)
    md = _check_file("--markdown", args.markdown)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError("--domain-id", f"must be in [0, 232], got {args.domain_id}")
    scenario = scenario_from_args(args)
    if args.long is not None:
        return _long(args.long, scenario, args.domain_id, out)
    if args.crash_stop is not None:
        return _crash_stop(args.crash_stop, out)
    report = run_suite(QUICK if args.quick else FULL, scenario, args.domain_id)
    problems = validate_report(report)
    if problems:  # a bug in the suite; refuse to write a report that breaks its own schema
        raise ConfigError("bench", "report breaks its schema: " + "; ".join(problems))
    page = render(report)
    if out is not None:
        write_json(out, report)
        print(f"wrote {out}", file=sys.stderr)
    if md is not None:
        from auv_sync_ros.bench.markdown import keep_notes

        old = md.read_text(encoding="utf-8") if md.is_file() else None
        md.write_text(keep_notes(page, old), encoding="utf-8")
        print(f"wrote {md}", file=sys.stderr)
    print(page, end="")
    return 0


def _long(seconds: float, scenario: object, domain_id: int | None, out: Path | None) -> int:
    from auv_sync_ros.bench.long import long_mission, render
    from auv_sync_ros.core import Scenario

    if not (seconds > 0 and seconds <= 86400):
        raise ConfigError("--long", f"must be in (0, 86400] s, got {seconds:g}")
    assert isinstance(scenario, Scenario)
    result = long_mission(seconds, scenario, domain_id, log=lambda m: print(f"bench: {m}", file=sys.stderr))
    if out is not None:
        write_json(out, result)
        print(f"wrote {out}", file=sys.stderr)
    print(render(result))
    return 0


def _crash_stop(runs: int, out: Path | None) -> int:
    from auv_sync_ros.bench.crash import crash_stop

    if not 1 <= runs <= 100:
        raise ConfigError("--crash-stop", f"must be in [1, 100], got {runs}")
    results = crash_stop(runs, log=lambda m: print(f"bench: {m}", file=sys.stderr))
    if out is not None:
        write_json(out, results)
        print(f"wrote {out}", file=sys.stderr)
    print("stop after SIGKILL of auv_s_plant (s): " + ", ".join(f"{r['stop_s']:.2f}" for r in results))
    return 0
