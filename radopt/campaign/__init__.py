"""Monte Carlo campaigns: one closed-loop scenario flown many times with its plant,
environment, sensors, initial state and failures dispersed, on Dask (docs/montecarlo.md).

``load_campaign(file)`` reads a campaign file, ``run_campaign(spec, out_dir)`` flies it (a
LocalCluster by default, any Dask scheduler when given) into ``out_dir/runs.parquet`` and a
report, ``replay(out_dir, run_id)`` re-flies one run exactly with full logs.
"""

from radopt.campaign.runner import CampaignResult, campaign_report, replay, run_campaign
from radopt.campaign.spec import CampaignSpec, Dispersion, Requirement, load_campaign

__all__ = [
    "CampaignResult",
    "CampaignSpec",
    "Dispersion",
    "Requirement",
    "campaign_report",
    "load_campaign",
    "replay",
    "run_campaign",
]
