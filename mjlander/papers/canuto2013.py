"""Canuto et al. (2013) read from the plant's truth: the term of Eq. (42) that its dispatching law
bounds (tests/controllers/test_canuto2013.py, benchmarks/canuto2013_nominal.py)."""

from __future__ import annotations

import numpy as np


def lateral_thrust_vertical_acceleration(physics) -> float:
    """|B_z a_bx| of Eq. (42): the vertical acceleration [m/s^2] of the thrusters' lateral force
    (its body y and z components), from the model's attitude, thrust and mass now."""
    x_body = physics.data.xmat[physics.index.root].reshape(3, 3)
    com = physics.com_position_pcpf_m()
    lateral = physics.engine_force_body_N() * np.array([0.0, 1.0, 1.0])
    return abs(float(com / np.linalg.norm(com) @ (x_body @ lateral))) / physics.mass_kg()
