"""Every JSON file the project writes is strict JSON (RFC 8259): a run report, a replay, a
campaign's campaign.json, runs/*.json and summary.json, the golden files. A non-finite number is
written as null; pontani2023's guidance reports its time-to-go as NaN in phase 2, so its report
has one."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import pytest

from mjlander import cli
from mjlander.analysis import golden
from mjlander.fileio import finite, strict_json


def _reject(constant: str):
    raise ValueError(f"not strict JSON: {constant}")


def strict_load(path: Path):
    """Python's json with NaN / Infinity refused, as JSON.parse and jq refuse them."""
    return json.loads(path.read_text(), parse_constant=_reject)


def test_strict_parser_refuses_what_json_dumps_writes_by_default():
    with pytest.raises(ValueError, match="NaN"):
        json.loads(json.dumps({"t_go_s": math.nan}), parse_constant=_reject)


def test_non_finite_numbers_become_null_at_any_depth():
    obj = {"a": math.nan, "b": [1.0, math.inf, (-math.inf, 2)], "c": {"d": "NaN", "e": True}}
    assert finite(obj) == {"a": None, "b": [1.0, None, [None, 2]], "c": {"d": "NaN", "e": True}}
    assert json.loads(strict_json(obj), parse_constant=_reject) == finite(obj)
    assert strict_json({"x": 0.1 + 0.2}) == json.dumps({"x": 0.1 + 0.2}, indent=2)  # exact floats


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[str, Path]:
    """A full pontani2023 run, a one-run campaign of it and that run replayed, through the CLI."""
    tmp = tmp_path_factory.mktemp("json")
    assert cli.main(["run", "pontani2023", "--json", str(tmp / "run.json")]) == 0
    assert cli.main(["mc", "pontani2023", "-n", "1", "--workers", "1", "--quiet",
                     "--out", str(tmp / "mc")]) == 0
    assert cli.main(["run", "pontani2023", "--campaign", str(tmp / "mc"), "--run", "0",
                     "--json", str(tmp / "replay.json")]) == 0
    return {p.relative_to(tmp).as_posix(): p for p in sorted(tmp.rglob("*.json"))}


@pytest.mark.slow
def test_every_json_a_run_and_a_campaign_write_parses_strictly(written):
    assert set(written) == {"run.json", "replay.json", "mc/campaign.json", "mc/summary.json",
                            "mc/runs/run_00000.json"}
    docs = {name: strict_load(path) for name, path in written.items()}
    # the NaN that made these files unreadable to strict parsers is there, as null
    for name in ("run.json", "replay.json", "mc/runs/run_00000.json"):
        assert docs[name]["outcome"] == "landed"
        tel = docs[name]["gnc"]["telemetry_final"]
        assert "t_go_s" in tel and tel["t_go_s"] is None, tel


@pytest.mark.skipif(shutil.which("jq") is None, reason="jq not installed")
def test_jq_reads_every_file(written):
    subprocess.run(["jq", "empty", *map(str, written.values())], check=True, capture_output=True)


def test_golden_files_parse_strictly():
    files = sorted(golden.SHIPPED_DIR.glob("*.json"))
    assert len(files) >= 13
    for path in files:
        strict_load(path)
