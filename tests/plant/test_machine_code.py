"""The plant's compiled functions as object files (`mjlander.plant.callbacks.machine_code`): the
files the wheel ships are those of today's sources and of the locked compilers, an object file's
undefined symbols are read correctly, a module that can raise is refused, and a linked function
computes what numba's own compile of it computes, bit for bit."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from mjlander.plant.callbacks import compiled, machine_code

LOCK = Path(__file__).parents[2] / "requirements" / "lock-py311-linux-x86_64.txt"


def _locked(package: str) -> str:
    return re.search(rf"^{package}==(\S+)", LOCK.read_text(), re.M).group(1)


def test_the_shipped_object_files_are_those_of_the_sources_and_the_locked_compilers():
    """Regenerate with ``python -m mjlander.plant.callbacks`` in the locked
    environment after a change to any module in ``compiled.COMPILED_FROM``."""
    recipes = json.loads((machine_code.SHIPPED / "recipes.json").read_text())
    assert sorted(r["name"] for r in recipes.values()) == sorted(compiled.FUNCTIONS)
    assert sorted(p.name for p in machine_code.SHIPPED.glob("*.o")) == sorted(recipes)
    for file_name, fields in recipes.items():
        shipped = machine_code.Recipe(**{**fields, "frozen": tuple(fields["frozen"])})
        assert shipped.file_name() == file_name
        today = compiled.recipe(shipped.name)
        assert shipped.sources == today.sources, (
            f"{file_name} was built from other sources: regenerate it "
            "(python -m mjlander.plant.callbacks)")
        assert (shipped.numba, shipped.llvmlite) == (_locked("numba"), _locked("llvmlite"))
        assert (shipped.triple, shipped.cpu) == ("x86_64-linux", "x86-64")
        import mujoco

        if mujoco.__version__ == _locked("mujoco"):  # the struct offsets of the locked MuJoCo
            assert shipped.frozen == today.frozen


def _declarations(ir: str) -> set[str]:
    """The external functions and globals an LLVM module declares (llvmlite's reading of it)."""
    import llvmlite.binding as llvm

    module = llvm.parse_assembly(ir)
    return ({f.name for f in module.functions if f.is_declaration}
            | {g.name for g in module.global_variables if g.is_declaration})


def test_an_object_file_s_undefined_symbols_are_its_module_s_declarations():
    from numba import cfunc, types

    @cfunc(types.float64(types.float64), error_model="numpy")
    def f(x):
        return math.expm1(x) / x

    ir = f.inspect_llvm()
    undefined = machine_code._undefined(machine_code.compile_object(ir, "x86-64"))
    assert "expm1" in undefined
    # LLVM's intrinsics (llvm.*) are lowered in the object file, not left to the linker
    assert set(undefined) == {d for d in _declarations(ir) if not d.startswith("llvm.")}


def test_a_module_that_can_raise_is_refused():
    from numba import cfunc, types

    @cfunc(types.float64(types.float64))  # python's error model: x / 0 raises
    def f(x):
        return 1.0 / x

    with pytest.raises(ValueError, match="can raise"):
        machine_code.compile_object(f.inspect_llvm(), "x86-64")


def test_the_linked_potential_is_numba_s_bit_for_bit():
    """The field's potential through the linked object file (what a run's energy watch calls)
    against numba's own compile of the same kernel, at points around the Moon."""
    from mjlander.plant.gravity import load_gravity
    from mjlander.plant.gravity_kernels import sh_potential_pcpf
    from mjlander.plant.planets import PLANETS

    field = load_gravity("LP165P", 60, 60, PLANETS["moon"])
    rng = np.random.default_rng(7)
    points = rng.normal(size=(50, 3))
    points *= (1.74e6 + rng.uniform(0.0, 2e5, 50))[:, None] / np.linalg.norm(points, axis=1)[:, None]
    linked = field.potential(points)
    ours = [sh_potential_pcpf(*p, field.mu, field.r_ref, field.c_nm, field.s_nm, 60, 60)
            for p in points]
    assert linked.tolist() == ours


def test_a_symbol_the_process_lacks_is_named_and_numba_s_helpers_stand_in_for_abort():
    import ctypes

    with pytest.raises(RuntimeError, match="no_such_symbol_of_mjlander"):
        machine_code._resolve("no_such_symbol_of_mjlander")
    abort = ctypes.cast(ctypes.CDLL(None).abort, ctypes.c_void_p).value
    assert machine_code._resolve("numba_no_such_helper") == abort
    assert machine_code._resolve("PyExc_RuntimeError") == id(RuntimeError)  # as numba links it
    assert machine_code._resolve("exp") == ctypes.addressof(ctypes.c_char.in_dll(ctypes.CDLL(None), "exp"))


def test_the_shipped_file_comes_first_and_an_unwritable_cache_is_skipped(tmp_path, monkeypatch):
    rcp = compiled.recipe(compiled.POTENTIAL)
    shipped, cache = tmp_path / "shipped", tmp_path / "cache"
    for folder, data in ((shipped, b"shipped"), (cache, b"cached")):
        folder.mkdir()
        (folder / rcp.file_name()).write_bytes(data)
    monkeypatch.setattr(machine_code, "SHIPPED", shipped)
    monkeypatch.setenv("MJLANDER_CACHE_DIR", str(cache))
    assert machine_code.find(rcp) == (b"shipped", "shipped")
    (shipped / rcp.file_name()).unlink()
    assert machine_code.find(rcp) == (b"cached", "cache")
    (cache / rcp.file_name()).unlink()
    assert machine_code.find(rcp) is None
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder")
    machine_code._write_atomic(blocked / "sub" / rcp.file_name(), b"x")  # no error: skipped
    assert blocked.read_text() == "not a folder"


@pytest.mark.slow
def test_numba_s_own_compile_flies_the_same_run_bit_for_bit(tmp_path):
    """Where object files cannot be linked (not ELF), numba compiles and caches the functions
    itself: the same run from there and from the shipped object files, every number equal."""
    import os
    import subprocess
    import sys

    run = ("import sys; from mjlander.plant.callbacks import compiled, machine_code; "
           "machine_code.LINKABLE = sys.argv[1] == 'linked'; "
           "from mjlander.cli import main; rc = main(sys.argv[2:]); "
           "print('origin', compiled._compiled_passive().linked.origin); sys.exit(rc)")
    reports = {}
    for how in ("linked", "numba"):
        out = tmp_path / f"{how}.json"
        r = subprocess.run([sys.executable, "-c", run, how, "run", "pontani2023", "--duration",
                            "3", "--quiet", "--json", str(out)], capture_output=True, text=True,
                           timeout=600, cwd=tmp_path,
                           env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba")))
        assert r.returncode == 0, r.stderr[-2000:]
        assert (r.stdout.split()[-1] == "numba") == (how == "numba"), r.stdout
        reports[how] = _numbers(json.loads(out.read_text()))
    assert reports["linked"] == reports["numba"]


def _numbers(report):
    """A report without its wall-clock times, timing and environment entries."""
    if isinstance(report, dict):
        return {k: _numbers(v) for k, v in report.items()
                if "wall" not in k and k not in ("environment", "timing")}
    if isinstance(report, list):
        return [_numbers(v) for v in report]
    return report
