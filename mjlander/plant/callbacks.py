"""Environment forces and engine models evaluated inside MuJoCo, at every integrator stage.

MuJoCo's ``mjcb_*`` callbacks are global to the process; the state they read is not. One compiled
C callback (a numba ``cfunc``) serves every plant: it finds the plant's `Context` (integer and
float slots) from the ``MjData`` it is called with, through the address the plant binds into the
data's ``userdata`` (`Context.bind`). A MuJoCo call on any other data (a model being compiled, a
copy, a user's own model) gets no force and touches no plant's memory, so any number of plants
fly in one process, in any order, from any thread (one call at a time per plant). The callback
holds no address of this process, so numba caches it on disk: it is compiled once per install
and every later process loads it (`_compiled_passive`), keyed by everything it is compiled from.
`installed()` puts it in place while any plant flies and restores what was there after the last.
No Python runs per physics step.

Per stage, in MuJoCo's order:

* ``mjcb_passive`` (in ``mj_fwdVelocity``), writing ``xfrc_applied`` of every lander body, which
  ``mj_fwdAcceleration`` of the same stage adds (so all of it is stage-evaluated):
  - mass and inertia from the propellant state (homogeneous depletion, Pontani 2023 Sec. 2.2);
  - gravity of the spherical-harmonic field at the lander's centre of mass (world = planet-fixed);
  - the rotating-frame terms: -m (2 W x v + W x (W x r)) on each body, and on the root body the
    torque that turns MuJoCo's Euler equations in relative rates w_r into the inertial ones,
    J w' + w x J w = tau with w = w_r + W (see `_apply_frame_terms`);
  - the ``-J'w`` torque of Eq. (11), w the inertial rate;
  - with FLAG_AERO, drag in an exponential atmosphere with wind and gusts (`_apply_aero`).
  - with ``FLAG_GG``, the gravity-gradient torque of a point-mass field (Cortes-Martinez 2021
    Eq. 11) on the composite lander.
  It first evaluates the engines: thrust of the main engine [N] and of each side jet, blowdown
  F0 exp(-(t - t0)/t_car) (Sec. 2) plus the piecewise-linear torque noise of Eq. (60), written
  to ``actuator_gainprm``, and the mass flow d(propellant used)/dt = sum of thrust / exhaust
  velocity (Eq. 1), written to the ``ctrl`` of the propellant integrator. ``mj_fwdActuation``
  of the same stage, which runs after the passive forces, uses both.

With ``FLAG_STEP_MEANS`` (multi-rate stepping, `mjlander.sim.stepping`) the first stage of every step
also advances each first-order lag (engine and valve build-up, gimbal input filters) over the step
in closed form and sets its activation to the lag's exact mean over the step, and takes the Eq. (60)
jet noise and the engine thrust noise as their exact means over the step (`_prepare_step`): the
impulse of every lagged, noisy thrust over a step is then exact whatever the step, instead of being
sampled at the integrator's stages.

Two deliberate approximations, both measured in tests/test_plant_physics.py:
* gravity is evaluated once, at the lander subtree's centre of mass, and applied to each lander
  body as m_b g: the centre-of-mass motion is exact to second order in (body size / radius); the
  gravity-gradient torque (< 1e-3 N m here) is left out unless ``FLAG_GG`` adds its point-mass
  part (environment.gravity_gradient_torque).
* the mass written by a stage's passive callback takes effect in the next stage's mass matrix
  (MuJoCo builds M before passive forces): a lag of one stage, a relative mass error ~ mdot dt / m.
  Under multi-rate stepping the flow is constant over each step, and the callback writes the mass
  the next stage will have at its own time instead: no lag.
"""

from __future__ import annotations

import contextlib
import ctypes
import enum
import functools
import hashlib
import itertools
import threading
import weakref
from pathlib import Path
from typing import Iterator

import mujoco
import numpy as np
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from mjlander.plant.gravity import sh_acceleration_bf, zonal_acceleration_bf
from mjlander.plant.model import USERDATA_SLOTS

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

# Each plant's context (`Context`) is found from its MjData: the last USERDATA_SLOTS of the data's
# ``userdata`` (the model reserves them, `mjlander.plant.model`) hold a marker, the address of the MjData
# they belong to (a copy of the data is bound to nothing), and the addresses of the plant's integer
# and float slots. So any number of plants fly in one process, each with its own context.
MARKER = 0x6D6A6C616E646572  # "mjlander"
SCRATCH_LEN = 8


def _pointer(dtype):
    """An intrinsic that turns an address (an int64 slot) into a pointer to ``dtype``."""
    @intrinsic
    def to_pointer(typingctx, addr):
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(dtype)))

        return sig, codegen

    return to_pointer


_f64_ptr = _pointer(types.float64)
_i64_ptr = _pointer(types.int64)


@intrinsic
def _address(typingctx, ptr):
    """A ``void*`` as an int64 address."""
    sig = types.int64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))

    return sig, codegen


@njit(inline="always")
def _view(ci, slot, n):
    return carray(_f64_ptr(ci[slot]), n)


@njit(inline="always")
def _bodies(ci):
    """The lander's body count, its root body, and the number of bodies up to its last one."""
    nb = ci[I.NBODY]
    return nb, ci[I.ROOT], ci[I.BODIES + nb - 1] + 1


@njit
def _propellant_used(ci):
    return _view(ci, I.ACT, ci[I.ACTADR + ci[I.PROP_ACT]] + 1)[ci[I.ACTADR + ci[I.PROP_ACT]]]


@njit
def _noise(ci, cf, channel, t):
    """Eq. (60): samples r_n,j every F.NOISE_DT, linearly interpolated; fraction of F0."""
    return _interpolate(ci[I.NOISE], ci[I.NOISE_CH], ci[I.NOISE_N], cf[F.NOISE_DT],
                        cf[F.NOISE_T0], channel, t)


@njit
def _interpolate(address, n_channels, n, dt, t0, channel, t):
    """Channel ``channel`` of an (n_channels, n) sample array (one sample every dt from t0) at
    time t, linearly interpolated and held at both ends; 0 without samples."""
    if n < 2:
        return 0.0
    buf = carray(_f64_ptr(address), (n_channels, n))
    s = (t - t0) / dt
    if s <= 0.0:
        return buf[channel, 0]
    k = int(s)
    if k >= n - 1:
        return buf[channel, n - 1]
    w = s - k
    return (1.0 - w) * buf[channel, k] + w * buf[channel, k + 1]


@njit
def _moments(address, n_channels, n, dt, t0, channel, a, b):
    """Exact integrals over [a, b] (a <= b) of the interpolant r(t) of `_interpolate` and of
    r(t) (t - a) [unit s, unit s^2]: piecewise, r linear between samples and held past both ends."""
    if n < 2:
        return 0.0, 0.0
    buf = carray(_f64_ptr(address), (n_channels, n))
    s, end, start = (a - t0) / dt, (b - t0) / dt, (a - t0) / dt
    m0 = 0.0
    m1 = 0.0
    while s < end:
        if s < 0.0 or int(s) >= n - 1:  # held at the first or the last sample
            e = min(end, 0.0) if s < 0.0 else end
            r = buf[channel, 0] if s < 0.0 else buf[channel, n - 1]
            m0 += (e - s) * r
            m1 += 0.5 * r * ((e - start) ** 2 - (s - start) ** 2)
        else:
            k = int(s)
            e = min(end, k + 1.0)
            w0, w1, o = s - k, e - k, k - start  # within [k, k + 1]; o: the knot from a
            rk, d = buf[channel, k], buf[channel, k + 1] - buf[channel, k]
            m0 += rk * (w1 - w0) + 0.5 * d * (w1 * w1 - w0 * w0)
            m1 += (rk * o * (w1 - w0) + 0.5 * (rk + d * o) * (w1 * w1 - w0 * w0)
                   + d * (w1 ** 3 - w0 ** 3) / 3.0)
        s = e
    return m0 * dt, m1 * dt * dt


@njit
def _profile(m0, m1, h, linear):
    """(a, b) of a + b s on [0, h] with mean m0 and first moment m1 = (1/h^2) int x s ds (linear),
    or (m0, 0)."""
    if not linear:
        return m0, 0.0
    return 4.0 * m0 - 6.0 * m1, 12.0 * (m1 - 0.5 * m0) / h


@njit
def _lag_moments(x, u, z):
    """Mean and first moment over [0, h] of x(s) = u + (x - u) exp(-s/tau), z = h/tau."""
    if z < 1e-3:  # series: the closed forms cancel
        f0 = 1.0 - z / 2.0 + z * z / 6.0 - z ** 3 / 24.0
        f1 = 0.5 - z / 3.0 + z * z / 8.0 - z ** 3 / 30.0
    else:
        f0 = -np.expm1(-z) / z
        f1 = (-np.expm1(-z) - z * np.exp(-z)) / (z * z)
    return u + (x - u) * f0, 0.5 * u + (x - u) * f1


@njit
def _prepare_step(ci, cf):
    """First stage of a step of length h = F.STEP_H from t0: each noise channel's profile over
    [t0, t0 + h] from its samples; each first-order lag x' = (u - x) / tau (u = ctrl, constant over
    the step: steps are cut at every switching edge) advanced in closed form,
    x(t0 + h) = u + (x - u) exp(-h/tau), and its profile over the step (MuJoCo does not integrate
    these activations, see `mjlander.sim.stepping`)."""
    t = _view(ci, I.TIME, 1)[0]
    h = cf[F.STEP_H]
    linear = ci[I.STAGES] == 4
    cf[F.STEP_T0] = t
    for c in range(min(ci[I.NOISE_CH], 3)):
        m0, m1 = _moments(ci[I.NOISE], ci[I.NOISE_CH], ci[I.NOISE_N], cf[F.NOISE_DT],
                          cf[F.NOISE_T0], c, t, t + h)
        cf[F.NOISE_A + c], cf[F.NOISE_B + c] = _profile(m0 / h, m1 / (h * h), h, linear)
    for c in range(min(ci[I.ENG_NOISE_CH], MAX_ENG_NOISE)):
        m0, m1 = _moments(ci[I.ENG_NOISE], ci[I.ENG_NOISE_CH], ci[I.ENG_NOISE_N],
                          cf[F.ENG_NOISE_DT], 0.0, c, t, t + h)
        cf[F.ENG_NOISE_A + c], cf[F.ENG_NOISE_B + c] = _profile(m0 / h, m1 / (h * h), h, linear)
    nu = ci[I.NACTROLE]
    lag, tau = _view(ci, I.LAG, nu), _view(ci, I.LAG_TAU, nu)
    lag_a, lag_b = _view(ci, I.LAG_A, nu), _view(ci, I.LAG_B, nu)
    ctrl = _view(ci, I.CTRL, nu)
    for a in range(nu):
        if tau[a] > 0.0:
            u, x, z = ctrl[a], lag[a], h / tau[a]
            m0, m1 = _lag_moments(x, u, z)
            lag_a[a], lag_b[a] = _profile(m0, m1, h, linear)
            lag[a] = u + (x - u) * np.exp(-z)


@njit
def _count_stage(ci, cf):
    """Stages of the current mj_step call: the first of every step prepares it; every stage sets
    the lags' activations from their profiles at its time."""
    k = ci[I.STAGE]
    if k < 0:
        return
    if k % ci[I.STAGES] == 0:
        _prepare_step(ci, cf)
    ci[I.STAGE] = k + 1
    nu = ci[I.NACTROLE]
    tau, lag_a, lag_b = _view(ci, I.LAG_TAU, nu), _view(ci, I.LAG_A, nu), _view(ci, I.LAG_B, nu)
    act = _view(ci, I.ACT, ci[I.NACT])
    s = _view(ci, I.TIME, 1)[0] - cf[F.STEP_T0]
    for a in range(nu):
        if tau[a] > 0.0:
            act[ci[I.ACTADR + a]] = lag_a[a] + lag_b[a] * s


@njit
def _noise_at(cf, slot_a, slot_b, channel, s):
    return cf[slot_a + channel] + cf[slot_b + channel] * s


@njit
def _engine_stage(ci, cf):
    """Thrust [N] at full command of every engine -> actuator_gainprm[:, 0], and the propellant
    mass flow [kg/s] (Eq. 1) -> ctrl of the propellant integrator."""
    nu = ci[I.NACTROLE]
    gainprm = _view(ci, I.GAINPRM, nu * GAINPRM_STRIDE)
    act = _view(ci, I.ACT, ci[I.NACT])
    ctrl = _view(ci, I.CTRL, nu)
    empty = _propellant_used(ci) >= cf[F.PROP_CAP]
    t = _view(ci, I.TIME, 1)[0]
    jet = cf[F.JET_F0] * np.exp(-(t - cf[F.JET_T0]) / cf[F.T_CAR])  # Sec. 2 blowdown
    noise_on = (ci[I.FLAGS] & FLAG_NOISE) != 0
    means = (ci[I.FLAGS] & FLAG_STEP_MEANS) != 0 and ci[I.STAGE] > 0
    s = t - cf[F.STEP_T0]  # into the step (step profiles)
    slope = _view(ci, I.LAG_B, nu)  # d(activation)/dt over the step (step profiles)
    flow = 0.0
    flow_rate = 0.0
    for a in range(nu):
        role = ci[I.ROLE + a]
        if role == 0:
            continue
        g = 0.0
        c = cf[F.C_MAIN]
        if empty:
            g = 0.0
        elif role == 1:
            g = cf[F.MAIN_THRUST]
        elif role < 10:  # a throttled engine with thrust noise
            k = role - ROLE_NOISY_ENGINE
            n = _noise_at(cf, F.ENG_NOISE_A, F.ENG_NOISE_B, k, s) if means else _interpolate(
                ci[I.ENG_NOISE], ci[I.ENG_NOISE_CH], ci[I.ENG_NOISE_N], cf[F.ENG_NOISE_DT],
                0.0, k, t)
            g = cf[F.MAIN_THRUST] * (1.0 + cf[F.ENG_NOISE_FRAC] * n)
        else:
            g = jet
            c = cf[F.C_JET]
            if noise_on and ctrl[a] > 0.0:  # Eq. (60): no noise on a jet commanded off
                n = _noise_at(cf, F.NOISE_A, F.NOISE_B, role - 10, s) if means else _noise(
                    ci, cf, role - 10, t)
                g += cf[F.JET_F0] * cf[F.NOISE_FRAC] * n
        if not empty:
            g *= cf[F.THRUST_SCALE + a]  # a fault's scale (1 nominal)
            flow += g * act[ci[I.ACTADR + a]] / c
            flow_rate += g * slope[a] / c
        gainprm[a * GAINPRM_STRIDE] = g
    if not empty:
        flow += cf[F.LEAK]  # a fault's leak: flow without thrust
    ctrl[ci[I.PROP_ACT]] = flow
    scratch = _view(ci, I.SCRATCH, 8)
    scratch[3] = flow
    scratch[4] = flow_rate if means else 0.0


@njit
def _update_mass(ci, cf, ahead_s):
    """Homogeneous depletion: root-body mass and inertia follow the propellant used, ``ahead_s``
    after this stage at this stage's mass flow (0: now)."""
    root = ci[I.ROOT]
    bmass = _view(ci, I.BMASS, root + 1)
    binertia = _view(ci, I.BINERTIA, 3 * root + 3)
    bsub = _view(ci, I.BSUBMASS, root + 1)
    scratch = _view(ci, I.SCRATCH, 8)  # this stage's flow and (step profiles) its rate of change
    used = min(_propellant_used(ci) + (scratch[3] + 0.5 * scratch[4] * ahead_s) * ahead_s,
               cf[F.PROP_CAP])
    m_new = cf[F.MAIN_MASS0] - used
    delta = m_new - bmass[root]
    bmass[root] = m_new
    scale = m_new / cf[F.MAIN_MASS0]
    binertia[3 * root + 0] = cf[F.I0] * scale
    binertia[3 * root + 1] = cf[F.I0 + 1] * scale
    binertia[3 * root + 2] = cf[F.I0 + 2] * scale
    bsub[root] += delta
    bsub[0] += delta


@njit
def _next_stage_ahead(ci, cf):
    """Time from this stage to the next one of the current mj_step call [s]: RK4's stages sit at
    0, h/2, h/2, h of each step (the next step's first at h), Euler's at 0 of each step."""
    if ci[I.STAGES] == 1:
        return cf[F.STEP_H]
    k = (ci[I.STAGE] - 1) % ci[I.STAGES]
    return 0.5 * cf[F.STEP_H] if k == 0 or k == 2 else 0.0


@njit
def _apply_gravity(ci, cf):
    """Spherical-harmonic gravity at the lander's centre of mass, as m_b g on every lander body.

    Sets (=) the force part of xfrc_applied for the lander bodies; later terms add (+=) to it."""
    nb, root, nbody_total = _bodies(ci)
    subcom = _view(ci, I.SUBCOM, 3 * root + 3)
    stride = ci[I.GSTRIDE]
    cnm = carray(_f64_ptr(ci[I.GC]), (stride, stride))
    snm = carray(_f64_ptr(ci[I.GS]), (stride, stride))
    out = _view(ci, I.SCRATCH, 3)
    x, y, z = subcom[3 * root], subcom[3 * root + 1], subcom[3 * root + 2]
    if ci[I.GORD] == 0:
        zonal_acceleration_bf(x, y, z, cf[F.MU], cf[F.RREF], _view(ci, I.GJ, stride), ci[I.GDEG], out)
    else:
        sh_acceleration_bf(x, y, z, cf[F.MU], cf[F.RREF], cnm, snm, ci[I.GDEG], ci[I.GORD], out)
    bmass = _view(ci, I.BMASS, nbody_total)
    xfrc = _view(ci, I.XFRC, 6 * nbody_total)
    for k in range(nb):
        b = ci[I.BODIES + k]
        for i in range(3):
            xfrc[6 * b + i] = bmass[b] * out[i]
            xfrc[6 * b + 3 + i] = 0.0


@njit(inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit
def _rates_world(ci, b):
    """Body b's angular velocity relative to the world (planet-fixed) frame, world components
    (the angular half of MuJoCo's com-based velocity cvel, computed before passive forces)."""
    cvel = _view(ci, I.CVEL, 6 * b + 6)
    return cvel[6 * b], cvel[6 * b + 1], cvel[6 * b + 2]


@njit
def _inertia_world_times(ci, b, vx, vy, vz):
    """J_b v for body b's inertia about its CoM (principal frame ximat), world components."""
    ximat = _view(ci, I.XIMAT, 9 * b + 9)
    binertia = _view(ci, I.BINERTIA, 3 * b + 3)
    r = 9 * b
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for k in range(3):  # sum over principal axes e_k (column k of ximat)
        ex, ey, ez = ximat[r + k], ximat[r + 3 + k], ximat[r + 6 + k]
        c = binertia[3 * b + k] * (ex * vx + ey * vy + ez * vz)
        out0 += c * ex
        out1 += c * ey
        out2 += c * ez
    return out0, out1, out2


@njit
def _apply_frame_terms(ci, cf):
    """Rotating-frame (planet-fixed world) terms, spin W along world z, on every lander body b.

    Force at the CoM: F = -m (2 W x v + W x (W x p)), v and p the CoM's velocity and position.
    Torque: MuJoCo integrates each body's Euler equations in its relative rate w_r; the inertial
    ones, J w' + w x J w = tau with w = w_r + W and w' = w_r' + w_r x W (world components, W
    constant), need the extra torque  -w_r x J W - W x J w_r - W x J W + J (w_r x W).
    """
    spin = cf[F.SPIN]
    nb, root, nbody_total = _bodies(ci)
    xipos = _view(ci, I.XIPOS, 3 * nbody_total)
    subcom = _view(ci, I.SUBCOM, 3 * nbody_total)
    cvel = _view(ci, I.CVEL, 6 * nbody_total)
    bmass = _view(ci, I.BMASS, nbody_total)
    xfrc = _view(ci, I.XFRC, 6 * nbody_total)
    for k in range(nb):
        b = ci[I.BODIES + k]
        wx, wy, wz = _rates_world(ci, b)
        px, py, pz = xipos[3 * b], xipos[3 * b + 1], xipos[3 * b + 2]
        ox, oy, oz = _cross(wx, wy, wz, px - subcom[3 * root], py - subcom[3 * root + 1],
                            pz - subcom[3 * root + 2])
        vx, vy = cvel[6 * b + 3] + ox, cvel[6 * b + 4] + oy
        # 2 W x v + W x (W x p) with W = (0, 0, spin)
        xfrc[6 * b] -= bmass[b] * (-2.0 * spin * vy - spin * spin * px)
        xfrc[6 * b + 1] -= bmass[b] * (2.0 * spin * vx - spin * spin * py)
        jwx, jwy, jwz = _inertia_world_times(ci, b, 0.0, 0.0, spin)
        jrx, jry, jrz = _inertia_world_times(ci, b, wx, wy, wz)
        t1 = _cross(wx, wy, wz, jwx, jwy, jwz)
        t2 = _cross(0.0, 0.0, spin, jrx, jry, jrz)
        t3 = _cross(0.0, 0.0, spin, jwx, jwy, jwz)
        cx, cy, cz = _cross(wx, wy, wz, 0.0, 0.0, spin)
        t4 = _inertia_world_times(ci, b, cx, cy, cz)
        for i in range(3):
            xfrc[6 * b + 3 + i] += -t1[i] - t2[i] - t3[i] + t4[i]


@njit
def _apply_jdot_torque(ci, cf):
    """-J'w of Pontani Eq. (11), J' = J mdot / m (homogeneous depletion), w the inertial rate."""
    root = ci[I.ROOT]
    bmass = _view(ci, I.BMASS, root + 1)
    rate = -_view(ci, I.SCRATCH, 8)[3] / bmass[root]  # dm/dt / m [1/s], <= 0
    wx, wy, wz = _rates_world(ci, root)
    jx, jy, jz = _inertia_world_times(ci, root, wx, wy, wz + cf[F.SPIN])
    xfrc = _view(ci, I.XFRC, 6 * root + 6)
    xfrc[6 * root + 3] -= rate * jx
    xfrc[6 * root + 4] -= rate * jy
    xfrc[6 * root + 5] -= rate * jz


@njit(inline="always")
def _arm_world(xpos, xipos, xmat, b, px, py, pz):
    """World components of the vector from body b's CoM to its body-frame point (px, py, pz)."""
    r = 9 * b
    return (xpos[3 * b] - xipos[3 * b] + xmat[r] * px + xmat[r + 1] * py + xmat[r + 2] * pz,
            xpos[3 * b + 1] - xipos[3 * b + 1] + xmat[r + 3] * px + xmat[r + 4] * py
            + xmat[r + 5] * pz,
            xpos[3 * b + 2] - xipos[3 * b + 2] + xmat[r + 6] * px + xmat[r + 7] * py
            + xmat[r + 8] * pz)


@njit
def _apply_aero(ci, cf):
    """Drag -1/2 rho C_D A |v_air| v_air on the lander's root body, applied at the centre of
    pressure: rho of the exponential atmosphere at the CoM's height above the surface sphere,
    v_air the CoM velocity relative to the ground minus the wind (steady + interpolated gust)."""
    nb, root, nbody_total = _bodies(ci)
    subcom = _view(ci, I.SUBCOM, 3 * nbody_total)
    cvel = _view(ci, I.CVEL, 6 * nbody_total)
    xpos = _view(ci, I.XPOS, 3 * nbody_total)
    xipos = _view(ci, I.XIPOS, 3 * nbody_total)
    xmat = _view(ci, I.XMAT, 9 * nbody_total)
    xfrc = _view(ci, I.XFRC, 6 * nbody_total)
    t = _view(ci, I.TIME, 1)[0]
    x, y, z = subcom[3 * root], subcom[3 * root + 1], subcom[3 * root + 2]
    h = np.sqrt(x * x + y * y + z * z) - cf[F.SURFACE_R]
    rho = cf[F.RHO0] * np.exp(-h / cf[F.HSCALE])
    v0, v1, v2 = cvel[6 * root + 3], cvel[6 * root + 4], cvel[6 * root + 5]
    n = ci[I.GUST_N]
    v0 -= cf[F.WIND] + _interpolate(ci[I.GUST], 3, n, cf[F.GUST_DT], 0.0, 0, t)
    v1 -= cf[F.WIND + 1] + _interpolate(ci[I.GUST], 3, n, cf[F.GUST_DT], 0.0, 1, t)
    v2 -= cf[F.WIND + 2] + _interpolate(ci[I.GUST], 3, n, cf[F.GUST_DT], 0.0, 2, t)
    k = -0.5 * rho * cf[F.CDA] * np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    f0, f1, f2 = k * v0, k * v1, k * v2
    a0, a1, a2 = _arm_world(xpos, xipos, xmat, root, cf[F.CP], cf[F.CP + 1], cf[F.CP + 2])
    t0, t1, t2 = _cross(a0, a1, a2, f0, f1, f2)
    xfrc[6 * root] += f0
    xfrc[6 * root + 1] += f1
    xfrc[6 * root + 2] += f2
    xfrc[6 * root + 3] += t0
    xfrc[6 * root + 4] += t1
    xfrc[6 * root + 5] += t2


@njit
def _apply_gravity_gradient(ci, cf):
    """Cortes-Martinez 2021 Eq. (11) (Hughes, Spacecraft Attitude Dynamics): tau = 3 mu / |p|^5
    p x (J p), p the lander's CoM from the planet's centre and J the composite inertia about it
    (each body's own inertia plus its parallel-axis term), world components; a free torque, added
    to the root body. It equals 3 mu / |p|^3 p_hat x (J p_hat)."""
    nb, root, nbody_total = _bodies(ci)
    subcom = _view(ci, I.SUBCOM, 3 * nbody_total)
    xipos = _view(ci, I.XIPOS, 3 * nbody_total)
    bmass = _view(ci, I.BMASS, nbody_total)
    xfrc = _view(ci, I.XFRC, 6 * nbody_total)
    px, py, pz = subcom[3 * root], subcom[3 * root + 1], subcom[3 * root + 2]
    jx, jy, jz = 0.0, 0.0, 0.0
    for k in range(nb):
        b = ci[I.BODIES + k]
        ax, ay, az = _inertia_world_times(ci, b, px, py, pz)
        dx, dy, dz = xipos[3 * b] - px, xipos[3 * b + 1] - py, xipos[3 * b + 2] - pz
        dd = dx * dx + dy * dy + dz * dz
        dp = dx * px + dy * py + dz * pz
        jx += ax + bmass[b] * (dd * px - dx * dp)
        jy += ay + bmass[b] * (dd * py - dy * dp)
        jz += az + bmass[b] * (dd * pz - dz * dp)
    r2 = px * px + py * py + pz * pz
    scale = 3.0 * cf[F.MU] / (r2 * r2 * np.sqrt(r2))
    tx, ty, tz = _cross(px, py, pz, jx, jy, jz)
    xfrc[6 * root + 3] += scale * tx
    xfrc[6 * root + 4] += scale * ty
    xfrc[6 * root + 5] += scale * tz


@njit
def _forces(ci, cf):
    """One stage's forces and engine state, from one plant's context."""
    if ci[I.FLAGS] & FLAG_STEP_MEANS:
        _count_stage(ci, cf)
    _engine_stage(ci, cf)
    _update_mass(ci, cf, 0.0)
    _apply_gravity(ci, cf)
    if cf[F.SPIN] != 0.0:
        _apply_frame_terms(ci, cf)
    if ci[I.FLAGS] & FLAG_JDOT:
        _apply_jdot_torque(ci, cf)
    if ci[I.FLAGS] & FLAG_AERO:
        _apply_aero(ci, cf)
    if ci[I.FLAGS] & FLAG_GG:
        _apply_gravity_gradient(ci, cf)
    if ci[I.FLAGS] & FLAG_STEP_MEANS and ci[I.STAGE] > 0:
        # MuJoCo builds the next stage's mass matrix before its passive forces: hand it the mass
        # at that stage's time (the flow is linear over a step: lags enter through their profiles)
        _update_mass(ci, cf, _next_stage_ahead(ci, cf))


def _make_passive(build: tuple):
    """The ``mjcb_passive`` callback for this MuJoCo build: ``build`` is (byte offset of
    mjModel.nuserdata, of mjData.userdata, USERDATA_SLOTS, `_sources_stamp`). A closure over
    them, so that numba's on-disk cache, which keys a closure by its variables, keeps one entry
    per build and never hands one build, or one version of the sources, another's code."""

    def _passive(m, d):
        n = _i64_ptr(_address(m) + build[0])[0]
        if n < build[2]:
            return  # not an mjlander model
        head = carray(_i64_ptr(_i64_ptr(_address(d) + build[1])[0] + 8 * (n - build[2])), 4)
        if head[0] != MARKER or head[1] != _address(d):
            return  # no plant bound to this MjData (a compile's, a copy's, a user's)
        _forces(carray(_i64_ptr(head[2]), N_I), carray(_f64_ptr(head[3]), N_F))

    return _passive


# The package's modules the compiled callback is built from: this one, the gravity kernels it calls,
# and the modules they import from the package (gravity_files' MAX_DEGREE sizes tables the kernels
# freeze; model's USERDATA_SLOTS is the userdata layout). numba's cache watches only the file of the
# function it caches (its modification time and size): the callback's cache key holds a hash of
# all of them (tests/test_interleaving.py checks the list against the package's numba modules and
# their imports).
COMPILED_FROM = ("callbacks", "gravity", "gravity_files", "model", "planets")


def _source_files() -> list[Path]:
    import importlib.util

    return [Path(importlib.util.find_spec(f"{__package__}.{name}").origin) for name in COMPILED_FROM]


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


# ---- one plant's context (the plant's side) --------------------------------------------------------

class Context:
    """The integer and float slots the callback reads for one plant (`mjlander.plant.physics.Physics`),
    bound to its MjData. It holds every array whose address a slot holds, so none is freed while
    the slots point at it; when it goes, its data is unbound."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        n = model.nuserdata
        if n < USERDATA_SLOTS:
            raise ValueError(f"the model reserves {n} userdata slots; the callbacks need "
                             f"{USERDATA_SLOTS} (`mjlander.plant.model.reserve_userdata`)")
        self.model, self.data = model, data
        self.ints = np.zeros(N_I, np.int64)
        self.floats = np.zeros(N_F, np.float64)
        self.scratch = np.zeros(SCRATCH_LEN, np.float64)
        self.head = data.userdata[n - USERDATA_SLOTS:].view(np.int64)
        self.kept: dict[int, np.ndarray] = {}  # slot -> the array whose address it holds
        weakref.finalize(self, _unbind, self.head)

    def bind(self) -> None:
        """From now the callback serves this plant's MjData (again after ``mj_resetData``, which
        zeroes ``userdata``)."""
        self.head[:] = (MARKER, self.data._address, self.ints.ctypes.data, self.floats.ctypes.data)

    def unbind(self) -> None:
        _unbind(self.head)

    @property
    def bound(self) -> bool:
        return int(self.head[0]) == MARKER and int(self.head[1]) == self.data._address

    def address(self, slot: int, array: np.ndarray) -> None:
        """Point integer slot ``slot`` at ``array`` (kept alive while it does)."""
        self.ints[slot] = array.ctypes.data
        self.kept[slot] = array

    def write_faults(self, ph) -> None:
        """The faults' thrust scale per actuator and leak flow (`mjlander.sim.faults`)."""
        self.floats[F.THRUST_SCALE:F.THRUST_SCALE + ph.model.nu] = ph.thrust_scale
        self.floats[F.LEAK] = ph.leak_kgps

    def write_jet_noise(self, samples: np.ndarray, t0_s: float) -> None:
        """Eq. (60) samples (channels, n), one every noise_sample_s from t0_s (used in place)."""
        self.address(I.NOISE, samples)
        self.ints[I.NOISE_N], self.ints[I.NOISE_CH] = samples.shape[1], samples.shape[0]
        self.write_jet_noise_start(t0_s)

    def write_jet_noise_start(self, t0_s: float) -> None:
        self.floats[F.NOISE_T0] = t0_s

    def write_integrator(self, integrator: int) -> None:
        """Integrator of the next steps (a mjtIntegrator): the stages each step calls back."""
        self.ints[I.STAGES] = _STAGES.get(integrator, 1)

    def write_step_length(self, timestep_s: float) -> None:
        self.floats[F.STEP_H] = timestep_s

    def step(self, model: mujoco.MjModel, n: int) -> None:
        """``mj_step(model, data, n)``, counting integrator stages while it steps (multi-rate: the
        first stage of each step prepares it, `_prepare_step`). A plain method, not a context
        manager: it runs at every step taken."""
        self.ints[I.STAGE] = 0
        try:
            mujoco.mj_step(model, self.data, n)
        finally:
            self.ints[I.STAGE] = -1


def _unbind(head: np.ndarray) -> None:
    head[:] = 0


_STAGES = {int(mujoco.mjtIntegrator.mjINT_RK4): 4}  # passive-callback calls per mj_step; others 1


def _write_aero(ph, ctx: Context) -> int:
    """Slots of the drag model and the engine noise; returns the flag bits they switch on."""
    d, sc, ci, cf = ph.data, ph.scenario, ctx.ints, ctx.floats
    atm, aero, eng = sc.environment.atmosphere, sc.vehicle.aero, sc.vehicle.main_engine
    ctx.address(I.ENG_NOISE, ph.engine_noise)
    ci[I.ENG_NOISE_N] = ph.engine_noise.shape[1]
    ci[I.ENG_NOISE_CH] = ph.engine_noise.shape[0]
    cf[F.ENG_NOISE_DT] = eng.noise_sample_s
    cf[F.ENG_NOISE_FRAC] = eng.noise_fraction
    if eng.noise_fraction > 0.0 and ph.engine_noise.shape[1] > 1:
        if len(ph.act_engines) > 8:
            raise ValueError("engine thrust noise supports at most 8 throttled engines")
        for k, a in enumerate(ph.act_engines):
            ci[I.ROLE + a] = ROLE_NOISY_ENGINE + k
    cda = aero.drag_coefficient * aero.reference_area_m2
    if atm.model == "none" or cda == 0.0:
        return 0
    ctx.address(I.GUST, ph.gust_pcpf_mps)
    ci[I.GUST_N] = ph.gust_pcpf_mps.shape[1]
    ci[I.XPOS] = d.xpos.ctypes.data
    ci[I.XMAT] = d.xmat.ctypes.data
    cf[F.RHO0] = atm.density0_kgpm3
    cf[F.HSCALE] = atm.scale_height_m
    cf[F.CDA] = cda
    cf[F.CP:F.CP + 3] = aero.center_of_pressure_body_m
    cf[F.WIND:F.WIND + 3] = ph.wind_pcpf_mps()
    cf[F.GUST_DT] = atm.gust_sample_s
    cf[F.SURFACE_R] = ph.planet.radius_m
    return FLAG_AERO

def write_context(ph) -> None:
    """Fill a `mjlander.plant.physics.Physics`'s context (``ph.context``) from its model, data,
    scenario and sample arrays."""
    m, d, sc, ctx = ph.model, ph.data, ph.scenario, ph.context
    ci, cf = ctx.ints, ctx.floats
    ci[:] = 0
    ctx.kept.clear()
    ctx.address(I.SCRATCH, ctx.scratch)
    ci[I.TIME] = d._address + struct_offsets()["time"]
    ci[I.XIPOS] = d.xipos.ctypes.data
    ci[I.XFRC] = d.xfrc_applied.ctypes.data
    ci[I.ACT] = d.act.ctypes.data
    ci[I.NACT] = m.na
    ci[I.CTRL] = d.ctrl.ctypes.data
    ci[I.SUBCOM] = d.subtree_com.ctypes.data
    ci[I.BMASS] = m.body_mass.ctypes.data
    ci[I.GAINPRM] = m.actuator_gainprm.ctypes.data
    ci[I.BINERTIA] = m.body_inertia.ctypes.data
    ci[I.BSUBMASS] = m.body_subtreemass.ctypes.data
    ctx.address(I.GC, ph.gravity_c_nm)
    ctx.address(I.GS, ph.gravity_s_nm)
    ctx.address(I.GJ, ph.gravity_j_n)
    ci[I.GDEG] = ph.gravity.degree
    ci[I.GORD] = ph.gravity.order
    ci[I.GSTRIDE] = ph.gravity_c_nm.shape[0]
    ci[I.XIMAT] = d.ximat.ctypes.data
    ci[I.CVEL] = d.cvel.ctypes.data
    ci[I.ROOT] = ph.root
    ci[I.PROP_ACT] = ph.act_prop
    ctx.address(I.NOISE, ph.jet_noise)
    ci[I.NOISE_N] = ph.jet_noise.shape[1]
    ci[I.NOISE_CH] = ph.jet_noise.shape[0]
    veh = sc.vehicle
    flags = FLAG_JDOT if veh.jdot_torque else 0
    flags |= FLAG_NOISE if (veh.jets.noise and ph.jet_noise.shape[1] > 1) else 0
    flags |= FLAG_GG if sc.environment.gravity_gradient_torque else 0
    flags |= FLAG_STEP_MEANS if sc.sim.stepping == "multirate" else 0
    ci[I.FLAGS] = flags
    ci[I.STAGE] = -1
    ci[I.STAGES] = _STAGES.get(int(m.opt.integrator), 1)
    ctx.address(I.LAG, ph.lag_state)
    ctx.address(I.LAG_TAU, ph.lag_tau_s)
    ctx.address(I.LAG_A, ph.lag_a)
    ctx.address(I.LAG_B, ph.lag_b)
    if len(ph.lander_bodies) > MAX_BODIES or m.nu > MAX_ACT:
        raise ValueError("model too large for the callback context")
    ci[I.NBODY] = len(ph.lander_bodies)
    ci[I.BODIES:I.BODIES + len(ph.lander_bodies)] = ph.lander_bodies
    ci[I.NACTROLE] = m.nu
    roles = np.zeros(m.nu, np.int64)
    roles[ph.act_engines] = 1
    for a, ch in zip(ph.act_jets, ph.jet_noise_channels()):
        roles[a] = 10 + ch
    ci[I.ROLE:I.ROLE + m.nu] = roles
    ci[I.ACTADR:I.ACTADR + m.nu] = m.actuator_actadr
    cf[:] = 0.0
    cf[F.MU] = ph.gravity.mu
    cf[F.RREF] = ph.gravity.r_ref
    cf[F.MAIN_MASS0] = ph.root_mass0_kg
    cf[F.I0:F.I0 + 3] = ph.root_inertia0_kgm2
    cf[F.PROP_CAP] = veh.propellant_kg
    cf[F.MAIN_THRUST] = veh.main_engine.thrust_N
    cf[F.C_MAIN] = veh.main_engine.exhaust_velocity_mps
    cf[F.JET_F0] = veh.jets.thrust0_N
    cf[F.JET_T0] = 0.0
    cf[F.T_CAR] = veh.jets.blowdown_time_s
    cf[F.C_JET] = veh.jets.exhaust_velocity_mps
    cf[F.NOISE_DT] = veh.jets.noise_sample_s
    cf[F.NOISE_FRAC] = veh.jets.noise_fraction
    cf[F.NOISE_T0] = ph.jet_noise_t0_s
    cf[F.SPIN] = ph.rotation_radps
    cf[F.STEP_H] = m.opt.timestep
    ci[I.FLAGS] |= _write_aero(ph, ctx)
    ctx.write_faults(ph)
