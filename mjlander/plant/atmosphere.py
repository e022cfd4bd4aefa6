"""Atmosphere: exponential density, steady wind plus a seeded gust process, and the drag they give.

The plant evaluates the drag inside MuJoCo (`mjlander.plant.callbacks.kernels._apply_aero`, flag
FLAG_AERO) from the scenario's ``[environment.atmosphere]`` and ``[vehicle.aero]`` tables; this module
holds the same model in numpy (for flight-software-free checks and reports) and draws the gust
samples.

* Density: rho(h) = rho_0 exp(-h / H), h the height above the planet's surface sphere.
* Wind: a steady vector (ENU at the initial site) plus, on each ENU axis independently, a
  first-order Gauss-Markov gust w' = -w / tau + sigma sqrt(2 / tau) xi (stationary standard deviation
  sigma, correlation time tau), drawn exactly at the sample instants (w_k+1 = a w_k + sigma
  sqrt(1 - a^2) n_k, a = exp(-dt / tau), w_0 ~ N(0, sigma^2)) and interpolated linearly between them.
  The ENU basis is that of the initial site, held fixed over the flight (a few km: < 1e-3 rad).
* Drag: F = -1/2 rho C_D A |v_air| v_air with v_air = v_surface - wind, applied at the centre of
  pressure (no lift; an isotropic drag coefficient).
"""

from __future__ import annotations

import numpy as np

from mjlander.scenario import Aero, Atmosphere


def density(atm: Atmosphere, height_m: float | np.ndarray) -> float | np.ndarray:
    """Air density [kg/m^3] at a height above the surface sphere [m] (0 for ``model = "none"``)."""
    if atm.model == "none":
        return 0.0 * np.asarray(height_m)
    return atm.density0_kgpm3 * np.exp(-np.asarray(height_m) / atm.scale_height_m)


def gust_samples_enu(rng: np.random.Generator, atm: Atmosphere, duration_s: float) -> np.ndarray:
    """(3, n) gust samples [m/s], ENU, one every ``gust_sample_s`` from t = 0 past ``duration_s``."""
    n = int(np.ceil(duration_s / atm.gust_sample_s)) + 2
    a = np.exp(-atm.gust_sample_s / atm.gust_time_constant_s)
    out = np.empty((3, n))
    out[:, 0] = atm.gust_sigma_mps * rng.standard_normal(3)
    kick = atm.gust_sigma_mps * np.sqrt(1.0 - a * a) * rng.standard_normal((3, n - 1))
    for k in range(1, n):
        out[:, k] = a * out[:, k - 1] + kick[:, k - 1]
    return out


def interpolate(samples: np.ndarray, sample_s: float, t_s: float) -> np.ndarray:
    """Samples (rows, n), one every sample_s from t = 0, linearly interpolated at t (held at ends)."""
    s = t_s / sample_s
    if s <= 0.0:
        return samples[:, 0].copy()
    k = int(s)
    if k >= samples.shape[1] - 1:
        return samples[:, -1].copy()
    w = s - k
    return (1.0 - w) * samples[:, k] + w * samples[:, k + 1]


def drag_force(atm: Atmosphere, aero: Aero, height_m: float, v_surface_mps: np.ndarray,
               wind_mps: np.ndarray) -> np.ndarray:
    """Drag on the vehicle [N], same frame as the velocity and the wind."""
    v_air = np.asarray(v_surface_mps, float) - np.asarray(wind_mps, float)
    q = 0.5 * density(atm, height_m) * np.linalg.norm(v_air)
    return -q * aero.drag_coefficient * aero.reference_area_m2 * v_air
