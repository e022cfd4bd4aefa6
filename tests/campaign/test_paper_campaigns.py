"""Small seeded versions of the paper-scale campaigns (reports/*_mc.md): the first runs of each
campaign, drawn exactly as the 100- and 50-run campaigns draw them, through the campaign runner.
They hold the reports' headline claims for those runs: pontani2023 lands with the vertical speed
within v_r,th (Pontani 2023 Sec. 4); canuto2013 meets Tab. 1's cut-off targets and lands; the
cortes2021 law as printed does not land (reports/cortes2021_mc.md)."""

from __future__ import annotations

import pytest

import csv
import math

from mjlander import campaign

pytestmark = pytest.mark.slow  # every test here: over ~1 s (a flight, a campaign or a process)


def _rows(tmp_path, name: str, n: int) -> list[dict]:
    out = tmp_path / name
    summary = campaign.run_campaign(name, n, seed=0, out=out, workers=1, progress=False)
    assert sum(summary["outcomes"].values()) == n
    with open(out / "runs.csv", newline="") as fh:
        return sorted(csv.DictReader(fh), key=lambda r: int(r["run"]))


def test_pontani2023_first_runs_land_within_the_vertical_threshold(tmp_path):
    rows = _rows(tmp_path, "pontani2023", 3)
    for r in rows:
        assert r["outcome"] == "landed", r["reason"]
        assert -1.0 <= float(r["touchdown.com_velocity_surface_mps.vertical"]) < 0.0
        assert float(r["touchdown.com_velocity_surface_mps.horizontal"]) < 0.5
        assert float(r["touchdown.tilt_deg"]) < 5.0


def test_canuto2013_first_runs_meet_the_cutoff_targets_and_land(tmp_path):
    rows = _rows(tmp_path, "canuto2013", 3)
    for r in rows:
        assert r["outcome"] == "landed", r["reason"]
        assert math.radians(float(r["engine_cutoff.tilt_deg"])) <= 0.02  # Tab. 1 target
        assert float(r["engine_cutoff.com_velocity_surface_mps.horizontal"]) <= 0.5  # Tab. 1


def test_cortes2021_as_printed_does_not_land(tmp_path):
    (r,) = _rows(tmp_path, "cortes2021", 1)
    assert r["outcome"] == "crashed", r["reason"]
