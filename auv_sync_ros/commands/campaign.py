"""``auv-sync campaign``: Monte Carlo and parameter sweeps over missions (docs/campaigns.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_sync_ros.errors import ConfigError

NAME = "campaign"
HELP = (
    "run a campaign of missions (Monte Carlo draws and grids of any --set key, several controllers) "
    "on all cores or a Dask cluster; writes runs.parquet, runs.csv, summary.md and figures"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "spec", metavar="SPEC.yaml", help="campaign spec (docs/campaigns.md, config/campaigns/)"
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="campaign directory; the same command again with the same DIR resumes",
    )
    parser.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: every core)"
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask cluster instead, e.g. tcp://host:8786 (dask scheduler / dask worker)",
    )
    parser.add_argument(
        "--export",
        metavar="RUN_ID[:CONTROLLER]",
        help="instead: write run RUN_ID (all controllers, or one) in full: trajectory, metrics, "
        "figures and report, under DIR/export/",
    )
    parser.add_argument("--yes", action="store_true", help="run a spec above the mission cap")


def _parse_export(text: str, controllers: tuple[str, ...]) -> tuple[int, tuple[str, ...]]:
    run, _, ctrl = text.partition(":")
    if not run.isdigit():
        raise ConfigError("--export", f"must be RUN_ID or RUN_ID:CONTROLLER, got {text!r}")
    if ctrl and ctrl not in controllers:
        raise ConfigError(
            "--export", f"controller {ctrl!r} is not in the campaign ({', '.join(controllers)})"
        )
    return int(run), (ctrl,) if ctrl else controllers


def run(args: argparse.Namespace) -> int:
    from auv_sync_ros.campaign import spec as specmod

    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise ConfigError("--workers", "applies to local runs; a Dask cluster has its own workers")
    plan = specmod.load_plan(args.spec)
    if args.export is not None:
        from auv_sync_ros.campaign.export import export_run

        run_id, ctrls = _parse_export(args.export, plan.controllers)
        plan.scenario(run_id)  # out of range or refused: one line before anything is written
        written = export_run(plan, run_id, ctrls, Path(args.out))
        for c in ctrls:
            print(f"run {run_id} {c}: {plan.simulate_command(run_id, c)}")
        print(f"auv-sync campaign: wrote {written}", file=sys.stderr)
        return 0
    specmod.check_cap(plan, args.yes)
    specmod.check_all_runs(plan)
    client = None
    if args.scheduler:
        from auv_sync_ros.campaign.runner import connect

        client = connect(args.scheduler)
    try:
        return _run(plan, args, client)
    finally:
        if client is not None:
            client.close()


def _run(plan: object, args: argparse.Namespace, client: object) -> int:
    from auv_sync_ros.campaign import _engine
    from auv_sync_ros.campaign.runner import run_campaign
    from auv_sync_ros.campaign.spec import CampaignPlan
    from auv_sync_ros.campaign.store import Store
    from auv_sync_ros.campaign.summary import write_summary
    from auv_sync_ros.progress import ProgressBar

    assert isinstance(plan, CampaignPlan)
    store = Store(args.out, plan, _engine.metric_columns(plan.scenario(0)))
    bar = ProgressBar(f"campaign {plan.n_runs} runs x {len(plan.controllers)}")
    first = [-1]

    def progress(done: int, total: int, elapsed: float) -> None:
        if first[0] < 0:
            first[0] = done
        new = done - first[0]
        rate = new / elapsed if elapsed > 0 else 0.0
        eta = f"ETA {(total - done) / rate:.0f} s" if rate > 0 else "ETA -"
        bar(done, total, f"{done}/{total} runs, {rate:.2f} runs/s, {eta}")

    where = (
        f"Dask scheduler {args.scheduler}"
        if client is not None
        else f"{args.workers} local worker(s)"
        if args.workers
        else "every core"
    )
    print(
        f"auv-sync campaign: {plan.n_runs} runs x {len(plan.controllers)} controllers of {plan.describe} "
        f"on {where}; out {args.out}",
        file=sys.stderr,
    )
    fallback = _engine.engine_note(plan.scenario(0))
    if fallback is not None:
        print(f"auv-sync campaign: {fallback}", file=sys.stderr)
    try:
        ran = run_campaign(
            plan,
            store,
            workers=args.workers,
            client=client,
            progress=progress,
            log=lambda m: print(f"auv-sync campaign: {m}", file=sys.stderr),
        )
    except KeyboardInterrupt:
        bar.close()
        n = len(store.done_runs())
        print(
            f"auv-sync campaign: stopped: {n} of {plan.n_runs} runs are done and kept in {args.out}; "
            "the same command again completes the rest",
            file=sys.stderr,
        )
        raise
    bar.close()
    table = store.assemble()
    files = write_summary(plan, table, Path(args.out))
    lost = table.column("status").to_pylist().count("lost")
    print(
        f"auv-sync campaign: {ran} runs run now, {plan.n_runs - ran} found done; {table.num_rows} rows "
        f"({lost} missions lost); wrote runs.parquet, runs.csv, {files[0].name} and {len(files) - 1} figures "
        f"in {args.out}",
        file=sys.stderr,
    )
    return 0
