"""The machine code of the plant's compiled functions, kept as object files and linked into each
process with llvmlite (MCJIT), so that a run imports neither numba nor its compiler.

numba compiles the kernels to LLVM IR once; llvmlite emits it as an object file for the platform's
baseline CPU (``x86-64`` on x86_64: no instruction the oldest CPU of the platform lacks, so that one
file serves every machine of it). The file is named by a key of everything the code is made from
(`Recipe`: the sources' hash, the values frozen into the code, numba's and llvmlite's versions and
the target); a process looks for it in the package's ``shipped/`` folder (a wheel carries the files
of the environment it was built for: ``python -m mjlander.plant.callbacks``), then in
the user's cache (``$MJLANDER_CACHE_DIR``, else ``$XDG_CACHE_HOME/mjlander``, else
``~/.cache/mjlander``), and only where neither has it compiles it and writes it to the cache.

The object's undefined symbols are resolved in the process: the C library's (``exp``) and Python's
(``PyErr_SetString``, the cfunc wrapper's error path) by the dynamic linker, numba's runtime helpers
by numba where it is loaded. The kernels are compiled with numba's ``error_model="numpy"`` and raise
nothing (`compile_object` checks that the module holds no exception constant), so numba's helpers
are on no path the code can take; where numba is not loaded they are bound to ``abort``, and
reaching one would stop the process rather than let it fly without its forces. The object files
are ELF (Linux); elsewhere numba compiles and caches the functions itself (`LINKABLE`).
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import os
import platform
import sys
from pathlib import Path

SHIPPED = Path(__file__).with_name("shipped")  # the object files a wheel carries
LINKABLE = sys.platform.startswith("linux")  # ELF object files, read by `_undefined`
TARGET_CPU = {"x86_64": "x86-64", "aarch64": "generic"}  # each Linux machine's baseline
# numba's runtime, referenced by the cfunc wrapper's error path only
_NUMBA_HELPERS = ("NRT_", "numba_")


@dataclasses.dataclass(frozen=True)
class Recipe:
    """Everything one object file is made from: what the code computes (the hash of its sources,
    the values frozen into it) and what turned it into machine code (numba's and llvmlite's
    versions, the target triple and CPU)."""

    name: str  # the symbol of the compiled function
    sources: str  # hex digest of the source files' texts
    frozen: tuple  # the values the code holds as constants (the MuJoCo build's struct offsets)
    numba: str
    llvmlite: str
    triple: str
    cpu: str

    def key(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def file_name(self) -> str:
        return f"{self.name}-{self.key()}.o"


def recipe(name: str, sources: list[Path], frozen: tuple) -> Recipe:
    """The recipe of ``name`` built from ``sources`` with this environment's compilers (their
    versions read from the installed distributions, without importing them)."""
    from importlib.metadata import version

    h = hashlib.sha256()
    for path in sources:
        data = path.read_bytes()
        h.update(f"{path.name} {len(data)}\n".encode() + data)
    machine = platform.machine()
    return Recipe(name, h.hexdigest(), tuple(frozen), version("numba"), version("llvmlite"),
                  f"{machine}-{sys.platform}", TARGET_CPU.get(machine, "generic"))


def cache_dir() -> Path:
    """Where compiled object files are kept for later processes."""
    if os.environ.get("MJLANDER_CACHE_DIR"):
        return Path(os.environ["MJLANDER_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mjlander"


@dataclasses.dataclass
class Linked:
    """One object file linked into this process: the function's address, where the file came
    from (``shipped``, ``cache`` or ``compiled``), and the engine that holds the code (kept alive
    with it)."""

    address: int
    origin: str
    engine: object


def find(rcp: Recipe) -> tuple[bytes, str] | None:
    """The object file of ``rcp`` and where it was found (``shipped``, ``cache``), or None."""
    for origin, folder in (("shipped", SHIPPED), ("cache", cache_dir())):
        path = folder / rcp.file_name()
        if path.is_file():
            return path.read_bytes(), origin
    return None


def make(rcp: Recipe, ir: str) -> bytes:
    """The object file of ``rcp`` compiled from its LLVM IR, and written to the cache."""
    obj = compile_object(ir, rcp.cpu)
    _write_atomic(cache_dir() / rcp.file_name(), obj)
    return obj


def compile_object(ir: str, cpu: str) -> bytes:
    """An object file of the LLVM IR module ``ir`` for ``cpu`` of this platform. A ValueError where
    the module holds an exception constant (numba's pickled exceptions: a path that raises)."""
    import llvmlite.binding as llvm

    if ".const.picklebuf" in ir:
        raise ValueError("the compiled module can raise (numba exception constants): build the "
                         'kernels with error_model="numpy" and no raise')
    _initialize(llvm)
    module = llvm.parse_assembly(ir)
    module.verify()
    return _target_machine(llvm, cpu).emit_object(module)


def _initialize(llvm) -> None:
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()


def _target_machine(llvm, cpu: str):
    target = llvm.Target.from_triple(llvm.get_process_triple())
    return target.create_target_machine(cpu=cpu, opt=3, reloc="default", codemodel="jitdefault")


def link(obj: bytes, name: str, origin: str) -> Linked:
    """The function ``name`` of the object file ``obj`` linked into this process."""
    import llvmlite.binding as llvm

    _initialize(llvm)
    for symbol in _undefined(obj):
        if llvm.address_of_symbol(symbol) is None:  # numba's helpers, where numba is loaded
            llvm.add_symbol(symbol, _resolve(symbol))
    engine = llvm.create_mcjit_compiler(llvm.parse_assembly(""), _target_machine(llvm, "generic"))
    engine.add_object_file(llvm.ObjectFileRef.from_data(obj))
    engine.finalize_object()
    address = engine.get_function_address(name)
    if not address:
        raise RuntimeError(f"the object file has no function {name!r}")
    return Linked(address, origin, engine)


def _resolve(symbol: str) -> int:
    """The address an undefined symbol of the code stands for in this process: a Python exception
    type is the object itself (as numba links it), anything else the process's symbol (the C
    library, libm, Python's C API); numba's helpers, where numba is not loaded, ``abort``."""
    import builtins

    process = ctypes.CDLL(None)
    if symbol.startswith("PyExc_") and isinstance(getattr(builtins, symbol[6:], None), type):
        return id(getattr(builtins, symbol[6:]))
    try:
        return ctypes.addressof(ctypes.c_char.in_dll(process, symbol))
    except ValueError:
        pass
    if symbol.startswith(_NUMBA_HELPERS):
        return ctypes.cast(process.abort, ctypes.c_void_p).value
    raise RuntimeError(f"the compiled callback needs the symbol {symbol!r}, which this process "
                       "does not have")


def _undefined(obj: bytes) -> list[str]:
    """The undefined symbols of an ELF64 object file (its symbol table's entries of section 0)."""
    import struct

    if obj[:4] != b"\x7fELF" or obj[4] != 2:
        raise RuntimeError("the compiled callback is not an ELF64 object file")
    shoff, = struct.unpack_from("<Q", obj, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + k * shentsize) for k in range(shnum)]
    names = []
    for sec in sections:
        if sec[1] != 2:  # SHT_SYMTAB
            continue
        strtab = sections[sec[6]]
        for off in range(sec[4], sec[4] + sec[5], 24):
            st_name, st_info, _, st_shndx = struct.unpack_from("<IBBH", obj, off)
            if st_name and st_shndx == 0:
                start = strtab[4] + st_name
                names.append(obj[start:obj.index(b"\0", start)].decode())
    return names


def _write_atomic(path: Path, data: bytes) -> None:
    """``data`` at ``path``, whole or not at all (processes may compile at once); a folder that
    cannot be written is skipped (the next process compiles again)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError:
        pass


def ship(made: dict[Recipe, str]) -> None:
    """Write the object files of ``made`` (recipe: its LLVM IR) into ``shipped/`` with their
    recipes, replacing those there, for the wheel to carry."""
    SHIPPED.mkdir(exist_ok=True)
    for old in SHIPPED.glob("*.o"):
        old.unlink()
    recipes = {}
    for rcp, ir in made.items():
        (SHIPPED / rcp.file_name()).write_bytes(compile_object(ir, rcp.cpu))
        recipes[rcp.file_name()] = dataclasses.asdict(rcp)
        print(SHIPPED / rcp.file_name())
    (SHIPPED / "recipes.json").write_text(json.dumps(recipes, indent=1) + "\n")
