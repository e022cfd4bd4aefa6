"""The compiled callback of this process (`mjlander.plant.callbacks`): built from the kernels once
per install and cached on disk by numba, keyed by every source it is compiled from
(`COMPILED_FROM`); installed as MuJoCo's ``mjcb_passive`` while any plant flies; and the byte
offsets of the MuJoCo build's struct fields it reads."""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import threading
from pathlib import Path
from typing import Iterator

import mujoco
import numpy as np
from numba import carray, cfunc, types

from mjlander.plant.callbacks.kernels import address_of, f64_ptr, forces, i64_ptr
from mjlander.plant.callbacks.slots import MARKER, N_F, N_I
from mjlander.plant.model import USERDATA_SLOTS


def _make_passive(build: tuple):
    """The ``mjcb_passive`` callback for this MuJoCo build: ``build`` is (byte offset of
    mjModel.nuserdata, of mjData.userdata, USERDATA_SLOTS, `_sources_stamp`). A closure over
    them, so that numba's on-disk cache, which keys a closure by its variables, keeps one entry
    per build and never hands one build, or one version of the sources, another's code."""

    def _passive(m, d):
        n = i64_ptr(address_of(m) + build[0])[0]
        if n < build[2]:
            return  # not an mjlander model
        head = carray(i64_ptr(i64_ptr(address_of(d) + build[1])[0] + 8 * (n - build[2])), 4)
        if head[0] != MARKER or head[1] != address_of(d):
            return  # no plant bound to this MjData (a compile's, a copy's, a user's)
        forces(carray(i64_ptr(head[2]), N_I), carray(f64_ptr(head[3]), N_F))

    return _passive


# The plant's modules the compiled callback is built from (named under mjlander.plant): this one
# (the callback), the kernels it calls and the slot layout they read as constants, the gravity
# kernels those call, and the modules these import from the plant (gravity_files' MAX_DEGREE sizes
# tables the kernels freeze; model's USERDATA_SLOTS is the userdata layout). numba's cache watches
# only the file of the function it caches (its modification time and size): the callback's cache
# key holds a hash of all of them (tests/plant/test_interleaving.py checks the list against the plant's
# numba modules and their imports).
COMPILED_FROM = ("callbacks.compiled", "callbacks.kernels", "callbacks.slots", "gravity",
                 "gravity_files", "model", "planets")


def _source_files() -> list[Path]:
    import importlib.util

    return [Path(importlib.util.find_spec(f"mjlander.plant.{name}").origin)
            for name in COMPILED_FROM]


def _sources_stamp(files: list[Path] | None = None) -> int:
    """A hash of what the compiled callback is built from: the text of each source file
    (`COMPILED_FROM`), and the versions of Python, MuJoCo (its struct layout and constants, e.g.
    mjNGAIN), numpy, numba and llvmlite. (The CPU and its features are in numba's own key.)"""
    import platform

    import llvmlite
    import numba

    h = hashlib.sha256()
    for path in _source_files() if files is None else files:
        data = path.read_bytes()
        h.update(f"{path.name} {len(data)}\n".encode() + data)
    versions = (platform.python_implementation(), platform.python_version(), mujoco.__version__,
                np.__version__, numba.__version__, llvmlite.__version__)
    h.update(" ".join(versions).encode())
    return int.from_bytes(h.digest()[:7], "little")


_COMPILE_LOCK = threading.Lock()
_CALLBACK: list = []  # the one compiled callback of this process, once built


def _compiled_passive():
    """The C callback: compiled on first use after an install or a change of any source or
    version it is built from (a second or more) and cached on disk by numba, loaded from that
    cache by every later process (``cache_hits`` 1). One per process, whichever thread asks
    first."""
    if not _CALLBACK:
        with _COMPILE_LOCK:
            if not _CALLBACK:
                offsets = struct_offsets()
                build = (offsets["nuserdata"], offsets["userdata"], USERDATA_SLOTS, _sources_stamp())
                _CALLBACK.append(cfunc(types.void(types.voidptr, types.voidptr), cache=True)(
                    _make_passive(build)))
    return _CALLBACK[0]


def warm_up() -> None:
    """The compiled callback built now (loaded from numba's disk cache, or compiled) rather than
    when the first plant is installed: a campaign worker does it before its first run, so that no
    run's wall-clock limit pays for it."""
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

