"""Packaging: a wheel carries every asset and every flight-software subpackage, and no source imports
the bare name ``controllers`` (the folder installs as ``mjlander_controllers``)."""

from __future__ import annotations

import pytest

import ast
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


SOURCE_DIRS = ("mjlander", "controllers", "tests", "benchmarks", "docs")


def bare_controllers_imports(source: str, where: str = "<src>") -> list[str]:
    """Imports of ``controllers`` or ``controllers.*`` (absolute) in a Python source."""
    hits = []
    for node in ast.walk(ast.parse(source, where)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        else:
            continue
        hits += [f"{where}:{node.lineno}: {n}" for n in names
                 if n == "controllers" or n.startswith("controllers.")]
    return hits


def test_import_checker_finds_bare_controllers_imports():
    for src in ("import controllers.api", "from controllers import api", "import numpy, controllers",
                "from controllers.pontani2023 import Pontani2023", "def f():\n    import controllers"):
        assert bare_controllers_imports(src), src
    for src in ("import mjlander_controllers.api", "from .controllers import x",
                "from mjlander_controllers import controllers", "x = 'controllers'"):
        assert not bare_controllers_imports(src), src


@pytest.mark.slow
def test_no_source_imports_the_bare_name_controllers():
    """In a checkout ``import controllers`` works from the repository root and would hide a wheel
    without it; the installed name, the only one to import, is mjlander_controllers."""
    files = [p for d in SOURCE_DIRS for p in sorted((ROOT / d).rglob("*.py"))]
    assert ROOT / "controllers" / "api.py" in files and ROOT / "mjlander" / "sim" / "simulation.py" in files
    hits = [h for p in files for h in bare_controllers_imports(p.read_text(), str(p.relative_to(ROOT)))]
    assert not hits, hits


def _dotted(top: str, folder: Path, base: Path) -> str:
    return ".".join((top,) + folder.relative_to(base).parts)


def test_every_package_and_data_folder_is_listed():
    """Each folder under controllers/ or mjlander/ with an __init__.py, and each folder under
    assets/, is a package the wheel must carry (setuptools warns about, and may drop, an unlisted data folder)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"]["mjlander_controllers"] == "controllers"
    code = {_dotted(top, p.parent, ROOT / folder) for top, folder in (
        ("mjlander_controllers", "controllers"), ("mjlander", "mjlander"))
        for p in (ROOT / folder).rglob("__init__.py")}
    data = {_dotted("mjlander._assets", p, ROOT / "assets")
            for p in [ROOT / "assets", *(ROOT / "assets").rglob("*")] if p.is_dir()}
    assert {"mjlander_controllers.pontani2023", "mjlander._assets.scenarios"} <= code | data
    assert "mjlander.papers" in code
    assert sorted(config["packages"]) == sorted(code | data)
