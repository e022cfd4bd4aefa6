"""Monte Carlo campaigns: dispersions drawn per run, runs in worker processes or on Ray, results
appended as they finish, resumable after a kill, any run replayable alone.

A campaign is a folder::

    DIR/campaign.json        what was asked: scenario (path and content hash), seed, n, duration
    DIR/runs.csv             one row per finished run, appended at once (its columns: `runs`)
    DIR/runs/run_00042.json  each run's full report (a `mjlander.sim.run_report` with its "campaign" entry)
    DIR/summary.json         counts per outcome, mean/std/min/max of every terminal quantity
    DIR/runs.parquet         runs.csv as an Apache Parquet table with typed columns, written when
                             the campaign call ends (where pyarrow is installed: mjlander[parquet])
    DIR/.lock                held (flock) by the campaign running in DIR; names it (pid, host)

The modules: `runs` (one run: its seeds, draws and row; how runs are seeded, the columns of
runs.csv), `store` (the folder: campaign.json, `RunStore`, `FolderLock`, replay; crash safety),
`summary` (summary.json), `backends` (local workers and Ray), `workers` (the local worker pool),
`progress` (the status line), `runner` (`run_campaign`).
"""

from mjlander.campaign.backends import failed, local_results, ray_results
from mjlander.campaign.runner import CampaignInterrupted, run_campaign
from mjlander.campaign.runs import draw, run_one, run_seeds, terminal_columns
from mjlander.campaign.store import (CampaignError, RunStore, campaign_scenario, load_config,
                                     read_rows, replay, run_json_path, scenario_hash)
from mjlander.campaign.summary import NOT_QUANTITIES, summarize
from mjlander.scenario import ScenarioError

# not public, used as campaign.X: by mjlander.analysis.report (_stats) and the tests
from mjlander.campaign.backends import _failed_result
from mjlander.campaign.summary import _stats

__all__ = ["CampaignError", "CampaignInterrupted", "NOT_QUANTITIES", "RunStore", "ScenarioError",
           "campaign_scenario", "draw", "failed", "load_config", "local_results", "ray_results",
           "read_rows", "replay", "run_campaign", "run_json_path", "run_one", "run_seeds",
           "scenario_hash", "summarize", "terminal_columns"]
