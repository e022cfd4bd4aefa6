"""Pulse-width modulation of the side jets (Pontani et al. 2023, Section 5.4, Eq. 58, Table 2).

Jets are fired in pairs that make a pure couple about one body axis (Fig. 1); the pairs are found
from the vehicle's jet layout (`VehicleInfo.jet_torque_axes()`), never from jet numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls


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


@dataclass(frozen=True)
class ForcePair:
    """Two jets fired together whose torques cancel: a pure force (Sec. 4: pairs 'on the same side
    of the descent vehicle', fired for horizontal velocity correction)."""

    jets: tuple[int, int]
    direction_body: np.ndarray  # unit vector of the pair's net force
    force_per_N: float  # |net force| per newton of jet thrust (2 for parallel jets, sqrt(2) diagonal)


def transverse_force_pairs(directions: np.ndarray, torque_axes: np.ndarray, tol: float = 1e-6
                           ) -> tuple[ForcePair, ...]:
    """Every jet pair with cancelling torques whose net force is normal to the thrust axis (body
    x): the pairs that can push the vehicle horizontally when it stands vertical."""
    out = []
    n = len(directions)
    for a in range(n):
        for b in range(a + 1, n):
            net = directions[a] + directions[b]
            mag = float(np.linalg.norm(net))
            if (mag > tol and abs(net[0]) <= tol
                    and np.all(np.abs(torque_axes[a] + torque_axes[b]) <= tol)):
                out.append(ForcePair((a, b), net / mag, mag))
    return tuple(out)


def horizontal_firing_times(dv_body_mps: np.ndarray, pairs: tuple[ForcePair, ...], mass_kg: float,
                            thrust_N: float) -> np.ndarray:
    """Seconds to fire each pair so that their impulses add up to m dv (dv in the body y-z plane):
    the non-negative least-squares mix (assumption: the paper does not say how the pairs are
    chosen; with pairs spanning the plane the mix is exact and uses at most two of them)."""
    if not pairs:
        return np.zeros(0)
    per_second = np.column_stack([p.direction_body * p.force_per_N * thrust_N / mass_kg for p in pairs])
    times, _ = nnls(per_second[1:], np.asarray(dv_body_mps, float)[1:])
    return times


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
