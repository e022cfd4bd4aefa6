"""Phase 2: predictive bang-off-bang guidance (Pontani et al. 2023, Section 4, Table 1).

Steps (1)-(7) at each sampling time t_k: predicted radial velocities (1)-(2), vertical alignment
r11 (3), eta_M (4), horizontal velocity relative to the ground (5), side-jet allocation (6 a-d) and
the hysteretic main-engine logic (7 a-d, Table 1). The commanded thrust axis is the local vertical
r_k. Vectors in pci components; SI units; altitudes are of the centre of mass above its height at
touchdown (the CoM rests ``touchdown_com_height_m`` above the surface on the pads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# jet-allocation cases of step (6)
CASE_ATTITUDE, CASE_HORIZONTAL, CASE_SPLIT, CASE_OFF = 1, 2, 3, 4  # (6a), (6b), (6c), (6d)
# main-engine rules of step (7)
RULE_7A, RULE_7B, RULE_7C, RULE_7D = 1, 2, 3, 4


def predicted_touchdown_velocity(h_m: float, v_r_mps: float, g_mps2: float, thrust_acc_mps2: float,
                                 dt_s: float, lag_s: float = 0.0) -> tuple[float, float]:
    """Steps (1)-(2): v_r,k+1^(E) after dt of unpowered vertical flight, then v_r,f^(E) at
    touchdown with the thrust on and vertical from t_k+1; +inf if the altitude starts increasing
    before touchdown. A touchdown already inside [t_k, t_k+1] gives the coasting speed at h = 0.

    ``lag_s`` (deviation, 0 as printed): a first-order thrust build-up of time constant lag_s loses
    the impulse of lag_s at full thrust, so the thrust is taken to act from t_k+1 + lag_s."""
    dt = dt_s + lag_s
    v1 = v_r_mps - g_mps2 * dt                                     # step (1)
    h1 = h_m + v_r_mps * dt - 0.5 * g_mps2 * dt * dt
    if h1 <= 0.0:
        return v1, -math.sqrt(max(v_r_mps * v_r_mps + 2.0 * g_mps2 * h_m, 0.0))
    a = thrust_acc_mps2 - g_mps2  # net upward acceleration with the thrust on, step (2)
    if v1 >= 0.0 and a >= 0.0:
        return v1, math.inf  # climbing, and braking only adds to it
    disc = v1 * v1 - 2.0 * a * h1
    if a > 0.0 and disc < 0.0:
        return v1, math.inf  # the descent stops above the ground, then the altitude increases
    return v1, -math.sqrt(max(disc, 0.0))


def main_engine(prev_on: bool, v_f: float, r11: float, eta_M: float, v_r_th: float, r11_L: float
                ) -> tuple[bool, int]:
    """Step (7), as Table 1 lists it: (on?, rule).

    Two places where the printed text of step (7) and Table 1 differ, resolved by the table:
    * rule (7d) reads 'v_f > 0 and r11 < r11_L' in the text, but Table 1 gives (7d) to the rows with
      r11 >= r11_L (with r11 < r11_L those rows are (7a)/(7b)); as printed, (7d) could never fire;
    * checked in the printed order, (7a)'s first clause would switch the engine off for 'thrust off
      before, v_th <= v_f <= 0, r11 < r11_L, eta_M < 0', which Table 1 gives ON (7b). The table is
      what one gets when the alignment clauses ((r11 < r11_L) and eta_M) are checked first."""
    if r11 < r11_L:
        return (False, RULE_7A) if eta_M >= 0.0 else (True, RULE_7B)
    if v_f < v_r_th:
        return True, RULE_7C
    if v_f > 0.0:
        return False, RULE_7D
    return (True, RULE_7B) if prev_on else (False, RULE_7A)  # hysteresis, v_th <= v_f <= 0


def jet_case(r11: float, v_hor_mps: float, r11_L: float, r11_U: float, v_hor_max: float) -> int:
    """Step (6), conditions checked in the printed order (a), (b), (c), (d)."""
    if r11 < r11_L or v_hor_mps < v_hor_max:
        return CASE_ATTITUDE                                            # (6a)
    if r11 > r11_U and v_hor_mps > v_hor_max:
        return CASE_HORIZONTAL                                          # (6b)
    if r11_L <= r11 <= r11_U and v_hor_mps > v_hor_max:
        return CASE_SPLIT                                               # (6c)
    if r11 > r11_U and v_hor_mps <= v_hor_max:
        return CASE_OFF                                                 # (6d)
    return CASE_ATTITUDE  # only |v_hor| == v_hor_max with r11 <= r11_U is left: attitude


def attitude_fraction(case: int, r11: float, r11_L: float, r11_U: float) -> float:
    """Share of the interval given to attitude maneuvering. (6c) says only that the split depends
    on r11; assumption: linear, 1 at r11_L, 0 at r11_U."""
    if case == CASE_ATTITUDE:
        return 1.0
    if case == CASE_SPLIT:
        return (r11_U - r11) / (r11_U - r11_L)
    return 0.0


@dataclass(frozen=True)
class Decision:
    main_on: bool
    rule: int
    case: int
    attitude_fraction: float
    iota_c_pci: np.ndarray  # commanded thrust axis: the local vertical r_k
    v_hor_pci_mps: np.ndarray  # step (5)
    r11: float
    eta_M: float
    v_r_f_expected_mps: float


def decide(r_pci_m: np.ndarray, v_pci_mps: np.ndarray, iota_pci: np.ndarray, prev_on: bool,
           mass_kg: float, *, mu: float, radius_m: float, rotation_radps: float, thrust_N: float,
           touchdown_com_height_m: float, dt_s: float, lag_s: float = 0.0, v_r_th: float,
           r11_L: float, r11_U: float, v_hor_max: float, pad_drop_m: float = 0.0) -> Decision:
    """Steps (1)-(7) at t_k.

    ``pad_drop_m`` (deviation, 0 as printed): how much lower than upright the lowest pad hangs;
    the predicted touchdown is then at that pad's contact, ``touchdown_com_height_m`` being the
    upright CoM height at contact."""
    r = float(np.linalg.norm(r_pci_m))
    r_hat = r_pci_m / r
    t_hat = np.array([-r_hat[1], r_hat[0], 0.0])
    t_hat /= np.linalg.norm(t_hat)  # parallel to the (c1, c2) plane, toward the motion (Sec. 2.1)
    v_r = float(v_pci_mps @ r_hat)
    g = mu / (r * r)
    h = r - radius_m - touchdown_com_height_m - pad_drop_m
    _, v_f = predicted_touchdown_velocity(h, v_r, g, thrust_N / mass_kg, dt_s, lag_s)  # (1)-(2)
    r11 = float(iota_pci @ r_hat)                                                # step (3)
    v_rel = v_pci_mps - rotation_radps * radius_m * t_hat
    eta = float(iota_pci @ v_rel)                                                # step (4)
    v_hor = v_rel - v_r * r_hat                                                  # step (5)
    vh = float(np.linalg.norm(v_hor))
    case = jet_case(r11, vh, r11_L, r11_U, v_hor_max)                            # step (6)
    on, rule = main_engine(prev_on, v_f, r11, eta, v_r_th, r11_L)                # step (7)
    return Decision(on, rule, case, attitude_fraction(case, r11, r11_L, r11_U), r_hat, v_hor,
                    r11, eta, v_f)
