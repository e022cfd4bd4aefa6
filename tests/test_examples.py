"""Every script in examples/ runs and its own assertions hold: each in this process (the plant's
compiled callback is compiled once for all of them), with its short ``--quick`` setting, from an
empty working folder. Scripts that need an optional extra are skipped naming it."""

from __future__ import annotations

import runpy
import sys

import pytest

from mjlander.paths import project_root

EXAMPLES = project_root() / "examples"

# script -> (its arguments in the test, the module an extra provides, that extra)
CASES = {
    "fly_and_plot.py": (["--quick"], "matplotlib", "plots"),
    "campaign_statistics.py": (["--quick"], None, None),
    "my_controller.py": (["--quick"], None, None),
    "fault_study.py": (["--quick"], None, None),
    "gym_baseline.py": (["--quick"], "gymnasium", "gym"),
    "read_recording.py": (["--quick"], None, None),
    "terrain_landing.py": (["--quick"], None, None),
    "train_ppo.py": (["--minutes", "0.05", "--episodes", "1"], "stable_baselines3", "sb3"),
}


def test_every_example_is_run_here():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(CASES)


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs(script, tmp_path, monkeypatch, capsys):
    args, module, extra = CASES[script]
    if module is not None:
        pytest.importorskip(module, reason=f"{script} needs the {extra} extra: "
                                           f"pip install -e '.[{extra}]'")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [script, *args])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(EXAMPLES / script), run_name="__main__")
    assert exit_.value.code == 0, capsys.readouterr()
    out = capsys.readouterr().out
    assert out.strip(), f"{script} printed nothing"


@pytest.mark.slow
def test_fly_and_plot_writes_its_plot(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib", reason="fly_and_plot.py needs the plots extra: "
                                             "pip install -e '.[plots]'")
    monkeypatch.chdir(tmp_path)
    module = runpy.run_path(str(EXAMPLES / "fly_and_plot.py"))
    assert module["main"](["hover50", "--out", "plot.png"]) == 0
    assert (tmp_path / "plot.png").read_bytes()[:4] == b"\x89PNG"
