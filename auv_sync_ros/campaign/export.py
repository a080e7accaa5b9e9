"""``--export RUN_ID``: one run of a campaign in full, as ``auv-sync compare`` writes it.

The run's scenario is rebuilt from the spec (:meth:`CampaignPlan.scenario`), each controller
simulated with ``core.sim.simulate`` (the trajectory is the point here, so the scalar reference
engine), and the analysis layer writes the trajectories, metrics.json, report.md and the figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from auv_sync_ros.campaign.spec import CampaignPlan


def export_run(plan: CampaignPlan, run_id: int, controllers: Sequence[str], out: Path) -> Path:
    """Write run ``run_id`` of ``controllers`` to ``out/export/run-<id>/``; return that directory."""
    from auv_sync_ros.analysis.compare import write_comparison
    from auv_sync_ros.analysis.figures import check_out_dir
    from auv_sync_ros.core import compute_metrics, timed_simulate
    from auv_sync_ros.errors import ModelError

    sc = plan.scenario(run_id)
    target = check_out_dir(out / "export" / f"run-{run_id:07d}")
    target.mkdir(parents=True, exist_ok=True)
    runs, metrics, lost = {}, {}, []
    for c in controllers:
        try:
            traj, wall = timed_simulate(sc, c)
        except ModelError as exc:
            lost.append(f"{c}: MISSION LOST ({exc})")
            continue
        runs[c] = traj
        metrics[c] = compute_metrics(traj, wall, sc)
        traj.save_npz(target / f"trajectory_{c}.npz")
    values = ", ".join(f"{k} = {v!r}" for k, v in plan.values(run_id).items())
    source = (
        f"campaign run {run_id} of {plan.describe} ({values}); overrides "
        f"{' '.join(plan.overrides(run_id))}{'; ' + '; '.join(lost) if lost else ''}"
    )
    if runs:
        write_comparison(runs, metrics, target, source)
    else:
        (target / "lost.txt").write_text(source + "\n", encoding="utf-8")
    return target
