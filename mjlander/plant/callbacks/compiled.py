"""The compiled callback of this process (`mjlander.plant.callbacks`): its machine code made from
the kernels once per install and linked into each process without numba
(`mjlander.plant.callbacks.machine_code`), keyed by every source it is compiled from
(`COMPILED_FROM`); installed as MuJoCo's ``mjcb_passive`` while any plant flies; and the byte
offsets of the MuJoCo build's struct fields it reads."""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib.util
import threading
from pathlib import Path
from typing import Iterator

import mujoco
import numpy as np

from mjlander.plant.callbacks import machine_code
from mjlander.plant.callbacks.slots import USERDATA_SLOTS

# The plant's modules the compiled functions are built from (named under mjlander.plant): this one
# (the values it freezes into the code, the functions' signatures), the kernels (the callback
# itself) and the slot layout they read as constants, the gravity kernels those call, the module
# these import from the plant (gravity_files' MAX_DEGREE sizes tables the kernels freeze), and the
# module that turns it all into machine code. Their key holds a hash of them all
# (tests/plant/test_interleaving.py checks the list against the plant's numba modules and their
# imports).
COMPILED_FROM = ("callbacks.compiled", "callbacks.kernels", "callbacks.machine_code",
                 "callbacks.slots", "gravity_kernels", "gravity_files")
PASSIVE, POTENTIAL = "mjlander_passive", "mjlander_potential"  # the compiled functions' symbols
FUNCTIONS = (PASSIVE, POTENTIAL)


def _source_files() -> list[Path]:
    return [Path(importlib.util.find_spec(f"mjlander.plant.{name}").origin)
            for name in COMPILED_FROM]


def _frozen(name: str) -> tuple:
    """The values a compiled function holds as constants: for the callback, the byte offsets of
    mjModel.nuserdata and of mjData.userdata in this MuJoCo build, and USERDATA_SLOTS."""
    if name != PASSIVE:
        return ()
    offsets = struct_offsets()
    return offsets["nuserdata"], offsets["userdata"], USERDATA_SLOTS


def recipe(name: str = PASSIVE, files: list[Path] | None = None) -> machine_code.Recipe:
    """What the object file of the compiled function ``name`` is made from, in this environment."""
    return machine_code.recipe(name, _source_files() if files is None else files, _frozen(name))


def _numba_cfunc(name: str, cache: bool = False):
    """The compiled function ``name`` as numba's ``cfunc`` of the kernels: the callback
    (`kernels.passive`), or the field's potential at a point (`kernels.potential`)."""
    from numba import cfunc, types

    from mjlander.plant.callbacks import kernels

    if name == PASSIVE:
        return cfunc(types.void(types.voidptr, types.voidptr), cache=cache)(
            kernels.passive(_frozen(name)))
    return cfunc(types.float64(*[types.float64] * 5, types.voidptr, types.voidptr,
                               *[types.int64] * 3), cache=cache)(kernels.potential)


def function_ir(name: str) -> str:
    """The compiled function ``name`` made by numba from the kernels, as LLVM IR with the C
    function under that name."""
    made = _numba_cfunc(name)
    ir = made.inspect_llvm()
    return ir.replace(f'@"{made.native_name}"', f"@{name}").replace(f"@{made.native_name}",
                                                                    f"@{name}")


class _Callback:
    """The linked callback: its address and a ctypes function pointer for MuJoCo."""

    def __init__(self, linked: machine_code.Linked):
        self.linked, self.address = linked, linked.address
        self.ctypes = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(linked.address)


_COMPILE_LOCK = threading.Lock()
_LINKED: dict[str, machine_code.Linked] = {}  # this process's compiled functions, once linked


def _linked(name: str) -> machine_code.Linked:
    """The compiled function ``name``, linked from the file the wheel ships or the cache (its
    ``origin``); where neither has it, every compiled function the cache lacks is compiled now
    (seconds, once after an install from source or a change of any source or version they are
    built from) and written there. Once per process, whichever thread asks first. Where object
    files cannot be linked here (`machine_code.LINKABLE`: ELF platforms), numba compiles the
    function and caches it on disk itself (``origin`` ``numba``)."""
    if name not in _LINKED:
        with _COMPILE_LOCK:
            if name not in _LINKED and not machine_code.LINKABLE:
                made = _numba_cfunc(name, cache=True)
                _LINKED[name] = machine_code.Linked(made.address, "numba", made)
            if name not in _LINKED:
                rcp = recipe(name)
                found = machine_code.find(rcp)
                if found is None:
                    found = machine_code.make(rcp, function_ir(name)), "compiled"
                    for other in FUNCTIONS:  # the others the cache lacks, while numba is loaded
                        if other != name and machine_code.find(other_rcp := recipe(other)) is None:
                            machine_code.make(other_rcp, function_ir(other))
                _LINKED[name] = machine_code.link(found[0], name, found[1])
    return _LINKED[name]


@functools.cache
def _compiled_passive() -> _Callback:
    """The C callback (``mjcb_passive``) of this process."""
    return _Callback(_linked(PASSIVE))


@functools.cache
def potential_function():
    """The field's potential at a point as a C function (`kernels.potential`'s arguments)."""
    proto = ctypes.CFUNCTYPE(ctypes.c_double, *[ctypes.c_double] * 5, ctypes.c_void_p,
                             ctypes.c_void_p, *[ctypes.c_int64] * 3)
    return proto(_linked(POTENTIAL).address)


def warm_up() -> None:
    """The compiled callback linked now (or compiled) rather than when the first plant is
    installed: a campaign worker does it before its first run, so that no run's wall-clock limit
    pays for it."""
    _compiled_passive()


# ---- the MuJoCo build's struct layout -------------------------------------------------------------
_PROBE_XML = """<mujoco><size nuserdata="{n}"/><worldbody><body><joint name="j" type="slide"/>
<geom size="0.1"/></body></worldbody><actuator><general joint="j" dyntype="filter"
dynprm="0.1"/></actuator></mujoco>"""


@functools.cache
def struct_offsets() -> dict[str, int]:
    """Byte offsets of ``mjModel.nuserdata`` (an int64), ``mjData.time`` and the
    ``mjData.userdata`` pointer in this MuJoCo's structs, found from probe models (sentinel
    values; version-proof). A RuntimeError where they cannot be told apart."""
    values = (7919, 104729, 1299709)
    models = [mujoco.MjModel.from_xml_string(_PROBE_XML.format(n=n)) for n in values]
    heads = [np.frombuffer(ctypes.string_at(m._address, 2048), np.int64) for m in models]
    found = set(np.flatnonzero(heads[0] == values[0]).tolist())
    for head, n in zip(heads[1:], values[1:]):
        found &= set(np.flatnonzero(head == n).tolist())
    data = mujoco.MjData(models[0])
    # read within the struct only: up to the end of mjData.energy (the binding's view into the
    # struct, the field after time), not a fixed span that can run past its allocation
    end = data.energy.ctypes.data + data.energy.nbytes - data._address
    saved = data.time
    raw = []
    for sentinel in (-7.123456789e30, 3.3219876e-29):  # the first place each shows up
        data.time = sentinel
        raw.append(ctypes.string_at(data._address, end).find(np.float64(sentinel).tobytes())
                   if 0 < end <= 1 << 20 else -1)
    data.time = saved
    time = raw[0] if raw[0] == raw[1] and raw[0] >= 0 and raw[0] % 8 == 0 else None
    userdata = -1  # the pointer follows time and the data's other header fields
    if time is not None:
        pointer = np.int64(data.userdata.ctypes.data).tobytes()
        for span in (512, 4096):  # the shorter first: the struct's end is not known here
            userdata = ctypes.string_at(data._address + time, span).find(pointer)
            if userdata >= 0:
                break
    if len(found) != 1 or time is None or userdata < 0 or userdata % 8:
        raise RuntimeError("cannot locate mjModel.nuserdata, mjData.time and mjData.userdata for "
                           "the compiled callbacks in this MuJoCo build")
    return {"nuserdata": 8 * found.pop(), "time": time, "userdata": time + userdata}


# ---- installing ----------------------------------------------------------------------------------
_LOCK = threading.Lock()
_holders = 0  # open `installed` blocks, all plants together
_before: tuple = (None, None)  # the callbacks installed before the first of them


def _ours_installed() -> bool:
    current = mujoco.get_mjcb_passive()
    return current is not None and ctypes.cast(current, ctypes.c_void_p).value == (
        _compiled_passive().address)


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """The compiled callback installed as MuJoCo's ``mjcb_passive`` while the block runs (no
    ``mjcb_act_dyn``: user-dynamics activations, the step means, are held); what was installed
    before the first of the open blocks is restored when the last one closes. Blocks may open
    and close in any order, from any thread: the callback serves every plant bound to its MjData
    (`Context.bind`) and leaves any other MjData alone."""
    global _holders, _before
    callback = _compiled_passive()
    with _LOCK:
        if _holders == 0:
            _before = mujoco.get_mjcb_passive(), mujoco.get_mjcb_act_dyn()
        _holders += 1
        mujoco.set_mjcb_passive(callback.ctypes)
        mujoco.set_mjcb_act_dyn(None)
    try:
        yield
    finally:
        with _LOCK:
            _holders -= 1
            if _holders == 0:
                mujoco.set_mjcb_passive(_before[0])
                mujoco.set_mjcb_act_dyn(_before[1])
                _before = (None, None)


def check_installed() -> None:
    """RuntimeError unless the callback is MuJoCo's ``mjcb_passive`` now (a bound plant stepped
    without it would fly without gravity or thrust)."""
    if not _ours_installed():
        raise RuntimeError("MuJoCo's mjcb_passive was replaced while an mjlander run was open: "
                           "its forces would be missing")

