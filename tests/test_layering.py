"""The layering: the plant (`mjlander`) reaches flight software only through the door
(`mjlander_controllers.api` and its frame maths, `mjlander_controllers.frames`); paper stacks and
paper models are named by registry strings and imported on use; no module imports itself back;
the plant proper (`mjlander.plant`) imports nothing of the loop (sim, campaign, viz, analysis)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from mjlander import registry
from mjlander.paths import project_root

ROOT = project_root()
PACKAGES = {"mjlander": ROOT / "mjlander", "mjlander_controllers": ROOT / "controllers"}
DOOR = {"mjlander_controllers", "mjlander_controllers.api", "mjlander_controllers.frames"}


def _module_name(package: str, path: Path, base: Path) -> str:
    parts = [package, *path.relative_to(base).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(pkg, p, base): p for pkg, base in PACKAGES.items() for p in base.rglob("*.py")}


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    """Project modules a module imports anywhere in its source (module level or in a function), its
    own parent packages left out (``from . import x`` runs the package first, by design)."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parent + ([node.module] if node.module else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name:
                out.add(name)
    ancestors = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1)}
    return out - ancestors - {module}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.slow
def test_no_import_cycle():
    graph = _graph()
    assert "mjlander.sim" in graph and "mjlander_controllers.cortes2021.controller" in graph
    assert _cycles(graph) == []


@pytest.mark.slow
def test_plant_sources_import_only_the_door():
    graph = _graph()
    hits = {m: sorted(d for d in deps if d.startswith("mjlander_controllers") and d not in DOOR)
            for m, deps in graph.items() if m.startswith("mjlander.")}
    assert {m: d for m, d in hits.items() if d} == {}
    assert "mjlander_controllers.api" in graph["mjlander.sim.simulation"]  # the checker sees the door


LOOP_ROOMS = ("mjlander.sim", "mjlander.campaign", "mjlander.viz", "mjlander.analysis")


def test_the_plant_imports_nothing_of_the_loop():
    """Imports go sim -> plant, never back: no module of the plant (`mjlander.plant`) imports the
    loop, the campaigns, the recordings or the analysis, at module level or in a function."""
    graph = _graph()
    hits = {m: sorted(d for d in deps if any(d == r or d.startswith(f"{r}.") for r in LOOP_ROOMS))
            for m, deps in graph.items() if m == "mjlander.plant" or m.startswith("mjlander.plant.")}
    assert "mjlander.plant.physics" in hits and "mjlander.plant.callbacks.kernels" in hits
    assert {m: d for m, d in hits.items() if d} == {}
    assert "mjlander.plant.physics" in graph["mjlander.sim.simulation"]  # the checker sees sim -> plant


_PROBE = """
import json, sys
import mjlander.sim, mjlander.cli, mjlander.campaign
before = sorted(m for m in sys.modules if m.startswith("mjlander_controllers"))
from mjlander import registry
registry.CONTROLLERS.load("pontani2023")
after = sorted(m for m in sys.modules if m.startswith("mjlander_controllers"))
print(json.dumps([before, after]))
"""


@pytest.mark.slow
def test_importing_the_plant_imports_no_paper_module():
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    before, after = json.loads(proc.stdout.splitlines()[-1])
    assert set(before) <= DOOR, before
    assert "mjlander_controllers.pontani2023" in after  # loaded on use, and the probe sees it


@pytest.mark.parametrize("reg", [registry.CONTROLLERS, registry.SENSOR_MODELS,
                                 registry.INITIAL_STATES], ids=lambda r: r.group)
def test_every_builtin_target_loads(reg):
    for name in reg.builtins:
        assert reg.is_builtin(name) and reg.origin(name) == "builtin" and name in reg
        obj = reg.load(name)
        assert callable(obj), name
        if reg is registry.CONTROLLERS:
            assert callable(obj.reset) and callable(obj.step), name


def test_origin_tells_user_code_from_builtins():
    ctl = registry.CONTROLLERS
    assert ctl.origin("pontani2023") == "builtin"
    for spec in ("examples/hover_descent.py:HoverDescent", "my_pkg.mod:Ctl", "no_such_name"):
        assert ctl.origin(spec) == "code" and not ctl.is_builtin(spec) and spec not in ctl
    with pytest.raises(registry.RegistryError, match="sensor model 'bogus': not one of ideal"):
        registry.SENSOR_MODELS.load("bogus")
