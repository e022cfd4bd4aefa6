"""The layout of the context block the compiled callback reads (`mjlander.plant.callbacks`): its
slots, its flags, and the marker that binds a block to its MjData."""

from __future__ import annotations

import enum
import itertools

import mujoco

# ---- the context block: a named record of integer slots (addresses, indices, counts, flags) and
# float slots (parameters), each laid out from the one table below: (name, length), in order ---------
MAX_BODIES = 16
MAX_ACT = 64
MAX_ENG_NOISE = 8

INT_SLOTS = (
    ("TIME", 1),  # address of MjData.time
    ("XIPOS", 1), ("XIMAT", 1), ("XPOS", 1), ("XMAT", 1), ("XFRC", 1), ("CVEL", 1),  # MjData arrays
    ("ACT", 1), ("NACT", 1), ("CTRL", 1), ("SUBCOM", 1),
    ("BMASS", 1), ("BINERTIA", 1), ("BSUBMASS", 1), ("GAINPRM", 1),  # MjModel arrays
    ("GC", 1), ("GS", 1), ("GJ", 1), ("GDEG", 1), ("GORD", 1), ("GSTRIDE", 1),  # the gravity field
    ("ROOT", 1), ("PROP_ACT", 1), ("NBODY", 1), ("NACTROLE", 1),
    ("NOISE", 1), ("NOISE_N", 1), ("NOISE_CH", 1),  # Eq. (60) jet-noise samples (ch, n)
    ("SCRATCH", 1),  # address of the module's scratch buffer
    ("FLAGS", 1),
    ("BODIES", MAX_BODIES),  # the lander's bodies
    # per actuator: 0 none, 1 throttled engine, ROLE_NOISY_ENGINE + k a throttled engine on
    # engine-noise channel k (k < MAX_ENG_NOISE), 10 + k a side jet on jet-noise channel k
    ("ROLE", MAX_ACT),
    ("ACTADR", MAX_ACT),  # act address of each actuator
    # aerodynamics and engine thrust noise (FLAG_AERO)
    ("GUST", 1), ("GUST_N", 1),  # wind-gust samples (3, n), planet-fixed components [m/s]
    ("ENG_NOISE", 1), ("ENG_NOISE_N", 1), ("ENG_NOISE_CH", 1),  # engine noise samples (ch, n) [-]
    # step profiles (multi-rate stepping, FLAG_STEP_MEANS): over a step from t0, each lag's
    # activation and each noise channel is a + b (t - t0), a and b matching the exact impulse and
    # first moment over the step (RK4, which integrates such a profile exactly), or b = 0 and a the
    # exact mean (Euler, one stage per step)
    ("STAGE", 1),  # stage counter within the current mj_step call (< 0: off)
    ("STAGES", 1),  # stages per step
    ("LAG", 1), ("LAG_TAU", 1),  # lag state (start of the next step), time constant [s] per actuator
    ("LAG_A", 1), ("LAG_B", 1),  # the activation's profile over the current step, per actuator
)
FLOAT_SLOTS = (
    ("MU", 1), ("RREF", 1),  # the gravity field [m^3/s^2], [m]
    ("MAIN_MASS0", 1), ("I0", 3), ("PROP_CAP", 1),  # root body at t = 0 [kg], [kg m^2]; propellant [kg]
    ("MAIN_THRUST", 1), ("C_MAIN", 1),  # each throttled engine at full throttle [N], exhaust [m/s]
    ("JET_F0", 1), ("JET_T0", 1), ("T_CAR", 1), ("C_JET", 1),  # side-jet blowdown (Sec. 2), exhaust
    ("NOISE_DT", 1), ("NOISE_FRAC", 1), ("NOISE_T0", 1),  # Eq. (60) sampling [s], fraction, start [s]
    ("SPIN", 1),  # planet rotation rate [rad/s]
    ("RHO0", 1), ("HSCALE", 1), ("CDA", 1), ("CP", 3),  # drag (FLAG_AERO); centre of pressure, body
    ("WIND", 3), ("GUST_DT", 1), ("SURFACE_R", 1),  # steady wind, planet-fixed [m/s]
    ("ENG_NOISE_DT", 1), ("ENG_NOISE_FRAC", 1),  # engine thrust noise (from t = 0, as the gusts)
    ("STEP_H", 1), ("STEP_T0", 1),  # the current mj_step call's step length, this step's start [s]
    ("NOISE_A", 3), ("NOISE_B", 3),  # Eq. (60) noise profile over the step, per jet set
    ("ENG_NOISE_A", MAX_ENG_NOISE), ("ENG_NOISE_B", MAX_ENG_NOISE),  # engine thrust noise profile
    ("THRUST_SCALE", MAX_ACT), ("LEAK", 1),  # faults: thrust scale per actuator, a leak [kg/s]
)


def _layout(name: str, table: tuple[tuple[str, int], ...]) -> tuple[type[enum.IntEnum], int]:
    """Each slot's index (the lengths before it summed) as an IntEnum (numba reads its members as
    constants), and the block's length."""
    offsets = list(itertools.accumulate((n for _, n in table), initial=0))
    return enum.IntEnum(name, [(s, k) for (s, _), k in zip(table, offsets)]), offsets[-1]


I, N_I = _layout("I", INT_SLOTS)
F, N_F = _layout("F", FLOAT_SLOTS)

FLAG_JDOT, FLAG_NOISE, FLAG_GG, FLAG_AERO, FLAG_STEP_MEANS = 2, 4, 8, 16, 32
ROLE_NOISY_ENGINE = 2  # roles 2 .. 9: a throttled engine whose thrust noise is channel role - 2
GAINPRM_STRIDE = mujoco.mjNGAIN

# Each plant's context (`mjlander.plant.callbacks.context.Context`) is found from its MjData: the last USERDATA_SLOTS of the data's
# ``userdata`` (the model reserves them, `mjlander.plant.model`) hold a marker, the address of the MjData
# they belong to (a copy of the data is bound to nothing), and the addresses of the plant's integer
# and float slots. So any number of plants fly in one process, each with its own context.
USERDATA_SLOTS = 4
MARKER = 0x6D6A6C616E646572  # "mjlander"
SCRATCH_LEN = 8
