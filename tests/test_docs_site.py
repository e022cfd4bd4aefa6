"""The documentation site builds without a warning: `mkdocs build --strict` (broken links,
missing anchors, pages left out of the nav and a missing report section all fail it)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from mjlander.paths import project_root

pytestmark = pytest.mark.slow  # every test here: over ~1 s (a flight, a campaign or a process)

pytest.importorskip("mkdocs", reason="the documentation site needs the docs extra: "
                                     "pip install -e '.[docs]'")
pytest.importorskip("material", reason="the documentation site needs the docs extra (mkdocs-material): "
                                       "pip install -e '.[docs]'")


def test_mkdocs_build_strict(tmp_path):
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(site)], cwd=project_root(), capture_output=True, text=True,
                          timeout=300, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-4000:]
    for page in ("index.html", "scenario-keys/index.html", "validation/index.html",
                 "reports/pontani2023_mc/index.html", "search/search_index.json"):
        assert (site / page).is_file(), page
    keys = (site / "scenario-keys" / "index.html").read_text(encoding="utf-8")
    assert "coarse_steps_per_period" in keys and "crash_vertical_speed_mps" in keys
    validation = (site / "validation" / "index.html").read_text(encoding="utf-8")
    assert "647.8" in validation and "D3" in validation and "C7" in validation
