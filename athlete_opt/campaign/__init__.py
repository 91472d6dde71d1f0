"""Campaigns: many closed-loop runs on Ray, with success rates a team can compare.

Typical use::

    import athlete_opt as ao
    spec = {"scenarios": [{"name": "boulder_field", "params": {"length": 6.0}}],
            "seeds": [0, 1, 2, 3], "executive": {"plan_trajectories": False}}
    res = ao.campaign.run_campaign(spec, out="out/field", num_cpus=2)
    res.summary()["overall"]["success_rate"]
    ao.campaign.compare_campaigns("out/field", "out/field_tuned").verdict

The runs go to warm workers (one Ray actor per CPU that imports athlete-opt and loads the robot
once, :mod:`athlete_opt.campaign.pool`); ``fresh_workers=True`` gives every run a new process.
Ray is an optional dependency (``pip install 'athlete-opt[campaign]'``); it is imported only
when a campaign runs, so the spec, summaries, comparisons and figures work without it.
"""

from __future__ import annotations

from athlete_opt.campaign.compare import Comparison, compare_campaigns, compare_rows
from athlete_opt.campaign.figure import plot_campaign
from athlete_opt.campaign.result import CampaignResult, load_campaign, read_rows
from athlete_opt.campaign.run import ROW_FIELDS, execute_run
from athlete_opt.campaign.runner import RayNotInstalled, RayStartFailed, run_campaign, start_ray
from athlete_opt.campaign.spec import CampaignSpec, RunSpec, ScenarioSpec, load_spec
from athlete_opt.campaign.summary import format_table, summarize, wilson_interval

__all__ = sorted(
    [
        "CampaignResult",
        "CampaignSpec",
        "Comparison",
        "ROW_FIELDS",
        "RayNotInstalled",
        "RayStartFailed",
        "RunSpec",
        "ScenarioSpec",
        "compare_campaigns",
        "compare_rows",
        "execute_run",
        "format_table",
        "load_campaign",
        "load_spec",
        "plot_campaign",
        "read_rows",
        "run_campaign",
        "start_ray",
        "summarize",
        "wilson_interval",
    ]
)
