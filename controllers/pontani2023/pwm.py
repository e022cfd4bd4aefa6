"""Pulse-width modulation of the side jets (Pontani et al. 2023, Section 5.4, Eq. 58, Table 2).

Jets are fired in pairs that make a pure couple about one body axis (Fig. 1); the pairs are found
from the vehicle's jet layout (`VehicleInfo.jet_torque_axes()`), never from jet numbers.
"""

from __future__ import annotations

import math

import numpy as np


def on_time(torque_Nm: float, t_max_Nm: float, duty_cycle_s: float, min_on_time_s: float) -> float:
    """Eq. (58): t_ON,i for one axis, T_min = T_max t_ON,min / DC."""
    t_min_Nm = t_max_Nm * min_on_time_s / duty_cycle_s
    mag = abs(torque_Nm)
    if mag >= t_max_Nm:
        return duty_cycle_s
    if mag > t_min_Nm:
        return mag / t_max_Nm * duty_cycle_s
    return 0.0


def jet_thrust(t_s: float, thrust0_N: float, blowdown_time_s: float) -> float:
    """Sec. 2: F(t) = F(t_0) exp(-(t - t_0) / t_car), t_0 = 0."""
    return thrust0_N * math.exp(-t_s / blowdown_time_s)


def torque_pairs(torque_axes: np.ndarray, tol: float = 1e-6) -> dict[tuple[int, int], tuple[int, ...]]:
    """(axis, sign) -> the jets whose torque is along sign * e_axis (Fig. 1 pairs).

    ``torque_axes``: (n_jets, 3) torque per newton of each jet [m]. A jet belongs to (i, s) when
    its torque has no component off axis i and the sign s on it."""
    pairs: dict[tuple[int, int], tuple[int, ...]] = {}
    for i in range(3):
        for s in (1, -1):
            off = [k for k in range(3) if k != i]
            jets = tuple(j for j in range(len(torque_axes))
                         if s * torque_axes[j, i] > tol and np.all(np.abs(torque_axes[j, off]) <= tol))
            if not jets:
                raise ValueError(f"no jet gives a {'+' if s > 0 else '-'} torque about body axis {i}")
            pairs[(i, s)] = jets
    return pairs


def force_pairs(directions: np.ndarray, torque_axes: np.ndarray, tol: float = 1e-6
                ) -> dict[tuple[int, int], tuple[int, int]]:
    """(axis, sign) -> two jets pushing along sign * e_axis whose torques cancel (Sec. 4: pairs 'on
    the same side of the descent vehicle', fired for horizontal velocity correction). Axes with no
    such pair are left out."""
    out: dict[tuple[int, int], tuple[int, int]] = {}
    n = len(directions)
    for i in range(3):
        for s in (1, -1):
            cand = [j for j in range(n) if s * directions[j, i] > 1.0 - tol]
            for a in range(len(cand)):
                for b in range(a + 1, len(cand)):
                    ja, jb = cand[a], cand[b]
                    if (i, s) not in out and np.all(np.abs(torque_axes[ja] + torque_axes[jb]) <= tol):
                        out[(i, s)] = (ja, jb)
    return out


def jet_on_times(torque_Nm: np.ndarray, pairs: dict, t_max_Nm: float, duty_cycle_s: float,
                 min_on_time_s: float, n_jets: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-jet on-times for one duty cycle from the commanded torque (Eq. 58 per axis), and the
    per-axis t_ON,i. The pair of the torque's sign fires (Fig. 1)."""
    on = np.zeros(n_jets)
    t_axis = np.zeros(3)
    for i in range(3):
        t_on = on_time(float(torque_Nm[i]), t_max_Nm, duty_cycle_s, min_on_time_s)
        if t_on > 0.0:
            t_axis[i] = t_on
            on[list(pairs[(i, 1 if torque_Nm[i] > 0.0 else -1)])] = t_on
    return on, t_axis


def jet_on_times_carry(torque_Nm: np.ndarray, carry_Nms: np.ndarray, pairs: dict, t_max_Nm: float,
                       duty_cycle_s: float, min_on_time_s: float, n_jets: int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Variant ``impulse_carry`` (not in the paper): Eq. (58) applied to the commanded impulse of
    this duty cycle plus the part of earlier ones that Eq. (58) did not realise (below T_min, or cut
    at T_max), so that torques under T_min are delivered on average instead of dropped. The carry
    is bounded by one duty cycle at T_max. Returns (per-jet on-times, per-axis t_ON, new carry)."""
    on = np.zeros(n_jets)
    t_axis = np.zeros(3)
    new_carry = np.zeros(3)
    bound = t_max_Nm * duty_cycle_s
    for i in range(3):
        wanted = float(torque_Nm[i]) * duty_cycle_s + float(carry_Nms[i])  # [N m s]
        t_on = on_time(wanted / duty_cycle_s, t_max_Nm, duty_cycle_s, min_on_time_s)
        sign = 1 if wanted > 0.0 else -1
        if t_on > 0.0:
            t_axis[i] = t_on
            on[list(pairs[(i, sign)])] = t_on
        new_carry[i] = min(max(wanted - sign * t_max_Nm * t_on, -bound), bound)
    return on, t_axis, new_carry
