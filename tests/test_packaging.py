"""A wheel carries every asset: each file under assets/ matches a package-data pattern."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_asset_file_is_packaged():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"]["mjlander._assets"] == "assets"
    patterns = config["package-data"]["mjlander._assets"]
    files = [p.relative_to(ROOT / "assets").as_posix() for p in (ROOT / "assets").rglob("*")
             if p.is_file()]
    assert files
    missing = [f for f in files if not any(fnmatch.fnmatch(f, pat.replace("**/", "*"))
                                           or fnmatch.fnmatch(f, pat.replace("**/", ""))
                                           for pat in patterns)]
    assert not missing, f"not packaged: {missing}"
