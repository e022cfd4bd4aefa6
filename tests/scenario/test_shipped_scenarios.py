"""Every shipped scenario starts and flies: each assets/scenarios/*.toml for a few simulated seconds
through the command line, as a user would run it (the full runs are the golden cases)."""

from __future__ import annotations

import json

import pytest

from mjlander import cli
from mjlander.paths import asset_path

SHIPPED = sorted(p.stem for p in asset_path("scenarios").glob("*.toml"))
SHORT_S = 2.0  # [s] simulated: past the first control ticks of every stack


def test_the_scenario_folder_is_not_empty():
    assert len(SHIPPED) >= 12 and "hover50" in SHIPPED and "pontani2023" in SHIPPED


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_flies_a_few_seconds(name, tmp_path, capsys):
    out = tmp_path / f"{name}.json"
    rc = cli.main(["run", name, "--duration", str(SHORT_S), "--json", str(out)])
    if rc == 2 and "pip install 'mjlander[" in (err := capsys.readouterr().err):
        pytest.skip(f"{name}: its controller needs an optional extra: {err.strip().rsplit(': ', 1)[-1]}")
    assert rc == 0
    report = json.loads(out.read_text())
    assert report["scenario"] == name and report["outcome"] != "error", report["reason"]
    assert 0.0 < report["sim_time_s"] <= SHORT_S + report["settings"]["control_period_s"] + 5.0
    assert f"report: {out}" in capsys.readouterr().out
