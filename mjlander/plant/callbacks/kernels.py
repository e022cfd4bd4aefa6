"""The compiled callback's numba kernels (`mjlander.plant.callbacks`): the callback itself
(`passive`), one stage's forces and engine state (`forces`) from one plant's context slots
(`mjlander.plant.callbacks.slots`), and the intrinsics that turn the slots' addresses into
pointers. Every kernel uses numba's ``error_model="numpy"`` and raises nothing, so that the
compiled code needs none of numba's runtime (`mjlander.plant.callbacks.machine_code`)."""

from __future__ import annotations

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

from mjlander.plant.callbacks.slots import (FLAG_AERO, FLAG_GG, FLAG_JDOT, FLAG_NOISE,
                                            FLAG_STEP_MEANS, GAINPRM_STRIDE, MAX_ENG_NOISE,
                                            MARKER, N_F, N_I, ROLE_NOISY_ENGINE, F, I)
from mjlander.plant.gravity_kernels import (sh_acceleration_pcpf, sh_potential_pcpf,
                                           zonal_acceleration_pcpf)


def _pointer(dtype):
    """An intrinsic that turns an address (an int64 slot) into a pointer to ``dtype``."""
    @intrinsic
    def to_pointer(typingctx, addr):
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(dtype)))

        return sig, codegen

    return to_pointer


f64_ptr = _pointer(types.float64)
i64_ptr = _pointer(types.int64)


@intrinsic
def address_of(typingctx, ptr):
    """A ``void*`` as an int64 address."""
    sig = types.int64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))

    return sig, codegen


@njit(inline="always", error_model="numpy")
def _view(ci, slot, n):
    return carray(f64_ptr(ci[slot]), n)


@njit(inline="always", error_model="numpy")
def _bodies(ci):
    """The lander's body count, its root body, and the number of bodies up to its last one."""
    nb = ci[I.NBODY]
    return nb, ci[I.ROOT], ci[I.BODIES + nb - 1] + 1


@njit(error_model="numpy")
def _propellant_used(ci):
    return _view(ci, I.ACT, ci[I.ACTADR + ci[I.PROP_ACT]] + 1)[ci[I.ACTADR + ci[I.PROP_ACT]]]


@njit(error_model="numpy")
def _noise(ci, cf, channel, t):
    """Eq. (60): samples r_n,j every F.NOISE_DT, linearly interpolated; fraction of F0."""
    return _interpolate(ci[I.NOISE], ci[I.NOISE_CH], ci[I.NOISE_N], cf[F.NOISE_DT],
                        cf[F.NOISE_T0], channel, t)


@njit(error_model="numpy")
def _interpolate(address, n_channels, n, dt, t0, channel, t):
    """Channel ``channel`` of an (n_channels, n) sample array (one sample every dt from t0) at
    time t, linearly interpolated and held at both ends; 0 without samples."""
    if n < 2:
        return 0.0
    buf = carray(f64_ptr(address), (n_channels, n))
    s = (t - t0) / dt
    if s <= 0.0:
        return buf[channel, 0]
    k = int(s)
    if k >= n - 1:
        return buf[channel, n - 1]
    w = s - k
    return (1.0 - w) * buf[channel, k] + w * buf[channel, k + 1]


@njit(error_model="numpy")
def _moments(address, n_channels, n, dt, t0, channel, a, b):
    """Exact integrals over [a, b] (a <= b) of the interpolant r(t) of `_interpolate` and of
    r(t) (t - a) [unit s, unit s^2]: piecewise, r linear between samples and held past both ends."""
    if n < 2:
        return 0.0, 0.0
    buf = carray(f64_ptr(address), (n_channels, n))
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


@njit(error_model="numpy")
def _profile(m0, m1, h, linear):
    """(a, b) of a + b s on [0, h] with mean m0 and first moment m1 = (1/h^2) int x s ds (linear),
    or (m0, 0)."""
    if not linear:
        return m0, 0.0
    return 4.0 * m0 - 6.0 * m1, 12.0 * (m1 - 0.5 * m0) / h


@njit(error_model="numpy")
def _lag_moments(x, u, z):
    """Mean and first moment over [0, h] of x(s) = u + (x - u) exp(-s/tau), z = h/tau."""
    if z < 1e-3:  # series: the closed forms cancel
        f0 = 1.0 - z / 2.0 + z * z / 6.0 - z ** 3 / 24.0
        f1 = 0.5 - z / 3.0 + z * z / 8.0 - z ** 3 / 30.0
    else:
        f0 = -np.expm1(-z) / z
        f1 = (-np.expm1(-z) - z * np.exp(-z)) / (z * z)
    return u + (x - u) * f0, 0.5 * u + (x - u) * f1


@njit(error_model="numpy")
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


@njit(error_model="numpy")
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


@njit(error_model="numpy")
def _noise_at(cf, slot_a, slot_b, channel, s):
    return cf[slot_a + channel] + cf[slot_b + channel] * s


@njit(error_model="numpy")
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


@njit(error_model="numpy")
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


@njit(error_model="numpy")
def _next_stage_ahead(ci, cf):
    """Time from this stage to the next one of the current mj_step call [s]: RK4's stages sit at
    0, h/2, h/2, h of each step (the next step's first at h), Euler's at 0 of each step."""
    if ci[I.STAGES] == 1:
        return cf[F.STEP_H]
    k = (ci[I.STAGE] - 1) % ci[I.STAGES]
    return 0.5 * cf[F.STEP_H] if k == 0 or k == 2 else 0.0


@njit(error_model="numpy")
def _apply_gravity(ci, cf):
    """Spherical-harmonic gravity at the lander's centre of mass, as m_b g on every lander body.

    Sets (=) the force part of xfrc_applied for the lander bodies; later terms add (+=) to it."""
    nb, root, nbody_total = _bodies(ci)
    subcom = _view(ci, I.SUBCOM, 3 * root + 3)
    stride = ci[I.GSTRIDE]
    cnm = carray(f64_ptr(ci[I.GC]), (stride, stride))
    snm = carray(f64_ptr(ci[I.GS]), (stride, stride))
    out = _view(ci, I.SCRATCH, 3)
    x, y, z = subcom[3 * root], subcom[3 * root + 1], subcom[3 * root + 2]
    if ci[I.GORD] == 0:
        zonal_acceleration_pcpf(x, y, z, cf[F.MU], cf[F.RREF], _view(ci, I.GJ, stride), ci[I.GDEG], out)
    else:
        sh_acceleration_pcpf(x, y, z, cf[F.MU], cf[F.RREF], cnm, snm, ci[I.GDEG], ci[I.GORD], out)
    bmass = _view(ci, I.BMASS, nbody_total)
    xfrc = _view(ci, I.XFRC, 6 * nbody_total)
    for k in range(nb):
        b = ci[I.BODIES + k]
        for i in range(3):
            xfrc[6 * b + i] = bmass[b] * out[i]
            xfrc[6 * b + 3 + i] = 0.0


@njit(inline="always", error_model="numpy")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(error_model="numpy")
def _rates_world(ci, b):
    """Body b's angular velocity relative to the world (planet-fixed) frame, world components
    (the angular half of MuJoCo's com-based velocity cvel, computed before passive forces)."""
    cvel = _view(ci, I.CVEL, 6 * b + 6)
    return cvel[6 * b], cvel[6 * b + 1], cvel[6 * b + 2]


@njit(error_model="numpy")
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


@njit(error_model="numpy")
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


@njit(error_model="numpy")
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


@njit(inline="always", error_model="numpy")
def _arm_world(xpos, xipos, xmat, b, px, py, pz):
    """World components of the vector from body b's CoM to its body-frame point (px, py, pz)."""
    r = 9 * b
    return (xpos[3 * b] - xipos[3 * b] + xmat[r] * px + xmat[r + 1] * py + xmat[r + 2] * pz,
            xpos[3 * b + 1] - xipos[3 * b + 1] + xmat[r + 3] * px + xmat[r + 4] * py
            + xmat[r + 5] * pz,
            xpos[3 * b + 2] - xipos[3 * b + 2] + xmat[r + 6] * px + xmat[r + 7] * py
            + xmat[r + 8] * pz)


@njit(error_model="numpy")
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


@njit(error_model="numpy")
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


@njit(error_model="numpy")
def forces(ci, cf):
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


def passive(frozen: tuple):
    """The ``mjcb_passive`` callback, for numba's ``cfunc``: ``frozen`` is (byte offset of
    mjModel.nuserdata, of mjData.userdata, USERDATA_SLOTS), the values it holds as constants
    (`mjlander.plant.callbacks.compiled._frozen`). It finds its plant's context from the MjData
    it is called with, and leaves any MjData no plant is bound to alone."""

    def _passive(m, d):
        n = i64_ptr(address_of(m) + frozen[0])[0]
        if n < frozen[2]:
            return  # not an mjlander model
        head = carray(i64_ptr(i64_ptr(address_of(d) + frozen[1])[0] + 8 * (n - frozen[2])), 4)
        if head[0] != MARKER or head[1] != address_of(d):
            return  # no plant bound to this MjData (a compile's, a copy's, a user's)
        forces(carray(i64_ptr(head[2]), N_I), carray(f64_ptr(head[3]), N_F))

    return _passive


def potential(x, y, z, mu, r_ref, c_nm, s_nm, stride, degree, order):
    """`gravity_kernels.sh_potential_pcpf` for numba's ``cfunc``, the coefficient tables by their
    addresses (C-ordered float64, ``stride`` x ``stride``): the field's potential at a point for
    Python callers that do not load numba (`mjlander.plant.gravity.SphericalHarmonicGravity.potential`)."""
    return sh_potential_pcpf(x, y, z, mu, r_ref, carray(f64_ptr(address_of(c_nm)), (stride, stride)),
                             carray(f64_ptr(address_of(s_nm)), (stride, stride)), degree, order)
