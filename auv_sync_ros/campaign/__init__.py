"""Campaigns: Monte Carlo draws and parameter sweeps over many missions (docs/campaigns.md).

``spec`` (the YAML spec -> :class:`CampaignPlan`: every run's values and scenario), ``_engine``
(the one call of the mission engine), ``runner`` (local processes or Dask, in chunks), ``store``
(chunk files, resume, the table), ``summary`` (statistics and figures), ``export`` (one run in full).
"""

from auv_sync_ros.campaign.spec import MAX_MISSIONS, CampaignPlan, load_plan, plan_from_dict

__all__ = ["MAX_MISSIONS", "CampaignPlan", "load_plan", "plan_from_dict"]
