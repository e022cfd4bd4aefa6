"""Small things a first-time user meets on the command line: the version, a suggestion for a
misspelt name, a campaign flown by a named controller, the shipped scenarios listed and shown,
the help's scenario column, an output folder that does not exist yet, and the reason the default
run's final mass differs from the paper's."""

from __future__ import annotations

import importlib.metadata
import json
import re
import tomllib

import pytest

from mjlander import __version__, campaign, cli, scenario
from mjlander.paths import asset_path, project_root


def test_version_prints_the_distributions_version_and_exits_0(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"mjlander {importlib.metadata.version('mjlander')}\n"


def test_the_version_is_written_in_one_place():
    """pyproject.toml is the source; the package reads its installed metadata."""
    pyproject = tomllib.loads((project_root() / "pyproject.toml").read_text())
    assert __version__ == importlib.metadata.version("mjlander") == pyproject["project"]["version"]
    sources = [p for p in (project_root() / "mjlander").rglob("*.py")
               if f'"{__version__}"' in p.read_text(encoding="utf-8")]
    assert sources == [], f"a version string written out in {sources}"


@pytest.mark.parametrize("argv, suggestion", [
    (["run", "pontani2032"], "did you mean 'pontani2023'?"),
    (["mc", "canuto2031", "-n", "1"], "did you mean 'canuto2013'?"),
    (["run", "hover50", "--controller", "hover_desent"], "did you mean 'hover_descent'?"),
    (["mc", "hover50", "-n", "1", "--controller", "pontani2032"], "did you mean 'pontani2023'?"),
    (["scenario", "show", "droptest_slop"], "did you mean 'droptest_slope'?"),
])
def test_a_misspelt_name_gets_a_suggestion_in_one_line(argv, suggestion, capsys, tmp_path,
                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mjlander: error: ") and suggestion in err, err
    assert not (tmp_path / "out").exists()


def test_a_name_far_from_any_gets_no_suggestion(capsys):
    assert cli.main(["run", "zzzzzz"]) == 2
    assert "did you mean" not in capsys.readouterr().err


def test_scenario_list_names_every_shipped_scenario_with_its_description(capsys):
    assert cli.main(["scenario", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    shipped = scenario.shipped()
    assert [line.split()[0] for line in lines] == list(shipped)
    assert all(line.split(None, 1)[1] == text for line, (_, text) in zip(lines, shipped.items())
               if text)


def test_scenario_show_prints_the_shipped_toml(capsys):
    assert cli.main(["scenario", "show", "hover50"]) == 0
    out = capsys.readouterr().out
    assert out == asset_path("scenarios", "hover50.toml").read_text(encoding="utf-8")
    assert tomllib.loads(out)["scenario"]["name"] == "hover50"


def test_help_keeps_the_scenario_column_aligned_for_the_longest_name(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    rows = out.split("shipped scenarios:\n", 1)[1].splitlines()
    names = scenario.shipped()
    described = [r for r in rows if r.split()[0] in names and names[r.split()[0]]]
    assert len(described) == len([t for t in names.values() if t])
    columns = {len(r) - len(r.lstrip()[len(r.split()[0]):].lstrip()) for r in described}
    assert len(columns) == 1, f"descriptions start at columns {sorted(columns)}"
    longest = max(names, key=len)
    assert f"  {longest}  " in out  # at least two spaces after the longest name


def test_json_into_a_missing_folder_creates_it_and_help_says_so(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    assert "a missing folder is created" in " ".join(capsys.readouterr().out.split())
    target = tmp_path / "new" / "deeper" / "run.json"
    assert cli.main(["run", "hover50", "--controller", "none", "--duration", "0.2",
                     "--json", str(target)]) == 0
    assert json.loads(target.read_text())["outcome"] == "timeout"
    assert f"report: {target}" in capsys.readouterr().out


@pytest.mark.slow
def test_mc_flies_the_named_controller_and_keeps_it_for_resume_and_replay(tmp_path, capsys):
    out = tmp_path / "mc"
    assert cli.main(["mc", "hover50", "-n", "2", "--workers", "1", "--duration", "0.5",
                     "--controller", "none", "--out", str(out), "--quiet"]) == 0
    assert "hover50: 2 runs (timeout 2)" in capsys.readouterr().out
    config = campaign.load_config(out)
    assert config["controller"] == "none"
    reports = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("run_*.json"))]
    assert [r["controller"] for r in reports] == ["none", "none"]
    assert all(r["propellant_used_kg"] == 0.0 for r in reports)  # the engine never lit
    assert campaign.replay(config, 1)["controller"] == "none"
    # the scenario's own controller would burn propellant within 0.5 s of a 50-m hover
    own = campaign.run_one(scenario.load("hover50").with_duration(0.5), 0, 0)[0]
    assert own["controller"] == "hover_descent" and own["propellant_used_kg"] > 0.0
    # a resume with another controller is refused, naming the key
    assert cli.main(["mc", "hover50", "-n", "3", "--workers", "1", "--duration", "0.5",
                     "--out", str(out), "--resume", "--quiet"]) == 2
    assert "controller" in capsys.readouterr().err


def test_the_default_runs_final_mass_line_says_why_it_differs():
    sc = scenario.load("pontani2023")
    report = {"touchdown": {"t_s": 375.3, "mass_kg": 696.4}}
    line = cli.paper_line(sc, report)
    assert line.startswith("beside pontani2023's reference: t_f (s) 375.3 (paper 377.0 +/- 3.8), "
                           "m_f (kg) 696.4 (paper 647.8 +/- 6.6; side-jet propellant")
    assert "Validation" in line and len(line) < 200
    assert "side-jet propellant" in (project_root() / "docs" / "validation.md").read_text()


def test_the_scenario_folders_readme_lists_every_shipped_scenario():
    text = asset_path("scenarios", "README.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"^\| `([\w]+)\.toml` \|", text, re.M))
    assert listed == set(scenario.shipped())
