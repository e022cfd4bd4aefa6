"""The package's rooms (docs/layout.md): the earlier flat module names still import, as the same
module objects, with a warning that names the new place; the documented import paths work; the
rooms depend on each other one way; and no module or class outgrows its room."""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
import warnings

import pytest

import mjlander
from mjlander.paths import project_root

ROOT = project_root()


_ALIASES = """
import importlib, json, sys, warnings
import mjlander
out = {}
for old, new in sorted(mjlander.MOVED.items()):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        a = importlib.import_module(old)
    out[old] = [a is importlib.import_module(new),
                [str(x.message) for x in w if x.category is DeprecationWarning]]
print(json.dumps(out))
"""


@pytest.mark.slow
def test_an_earlier_module_name_imports_the_moved_module_with_a_warning():
    """In a fresh process (where no earlier name was imported yet): each earlier name is the
    moved module itself, and importing it warns once, naming the new place."""
    proc = subprocess.run([sys.executable, "-c", _ALIASES], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout)
    assert set(seen) == set(mjlander.MOVED) and len(seen) >= 20
    want = {old: [True, [f"{old} moved to {new}"]] for old, new in mjlander.MOVED.items()}
    assert seen == want


DOCUMENTED = [  # (module, name) as README.md, docs/ and examples/ import them
    ("mjlander.sim", "Simulation"), ("mjlander.scenario", "load"), ("mjlander.scenario", "Scenario"),
    ("mjlander.campaign", "run_campaign"), ("mjlander.viz.recording", "RerunRecorder"),
    ("mjlander.plant.planets", "PLANETS"), ("mjlander.plant.gravity", "SphericalHarmonicGravity"),
    ("mjlander.envs.policy", "ControllerPolicy"), ("mjlander.envs.policy", "run_episode"),
    ("mjlander_controllers.api", "ActuatorCommand"), ("mjlander_controllers.api", "SensorPacket"),
    ("mjlander_controllers.api", "Controller"),
]


@pytest.mark.parametrize("module,name", DOCUMENTED, ids=lambda x: x)
def test_documented_import_paths_work(module, name):
    if module.startswith("mjlander.envs"):
        pytest.importorskip("gymnasium", reason="needs the 'gym' extra (pip install 'mjlander[gym]')")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        assert getattr(importlib.import_module(module), name) is not None


ROOMS = ("scenario", "plant", "sim", "campaign", "viz", "analysis")
# what a room may import of the others (besides the shared top-level modules)
MAY_IMPORT = {
    "scenario": {"plant"},  # the planets' table and the terrain kinds
    "plant": {"scenario"},
    "sim": {"scenario", "plant"},
    "campaign": {"scenario", "plant", "sim", "viz"},
    "viz": {"scenario", "plant", "sim"},
    "analysis": {"scenario", "plant", "sim", "campaign"},
}


def _project_imports(path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("mjlander.")}


def test_rooms_import_each_other_one_way():
    wrong = {}
    for room in ROOMS:
        for path in sorted((ROOT / "mjlander" / room).rglob("*.py")):
            for m in _project_imports(path):
                other = m.split(".")[1]
                if other in ROOMS and other != room and other not in MAY_IMPORT[room]:
                    wrong.setdefault(path.relative_to(ROOT).as_posix(), set()).add(m)
    assert wrong == {}


MAX_MODULE_LINES, MAX_CLASS_LINES = 600, 400


def test_no_module_over_600_lines_and_no_class_over_400():
    big = {}
    for path in sorted((ROOT / "mjlander").rglob("*.py")) + sorted((ROOT / "controllers").rglob("*.py")):
        text = path.read_text()
        name = path.relative_to(ROOT).as_posix()
        if text.count("\n") > MAX_MODULE_LINES:
            big[name] = text.count("\n")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES:
                big[f"{name}:{node.name}"] = node.end_lineno - node.lineno + 1
    assert big == {}
