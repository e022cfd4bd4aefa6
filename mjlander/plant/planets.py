"""Planet constants, rotation and the local surface frames (pure numpy; no MuJoCo).

Frames: ``pci`` planet-centred inertial (z along the spin axis, axes fixed at t = 0, coinciding
with the planet-fixed frame ``pcpf`` at t = 0); the local east-north-up basis is
`mjlander_controllers.frames.enu_basis`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Planet:
    name: str
    mu_m3ps2: float  # gravitational parameter [m^3/s^2]
    radius_m: float  # reference radius of the gravity field, used as the surface [m]
    rotation_radps: float  # sidereal spin rate about pci z [rad/s]


# Moon: GM and reference radius from the LP165P header (assets/gravity/LP165P.cof);
# spin 2.6617e-6 rad/s (sidereal, 27.32 d), as the plant issue states.
MOON = Planet("moon", 4.902801056e12, 1.738e6, 2.6617e-6)
# Mars: GM and radius from JGMRO_120D (assets/gravity/jgmro_120d.txt, mars_constants.txt);
# spin 7.088218e-5 rad/s (sidereal day 24.6229 h, NSSDC Mars fact sheet).
MARS = Planet("mars", 4.28283758157561e13, 3.396e6, 7.088218e-5)

PLANETS = {p.name: p for p in (MOON, MARS)}


def latlon(r_pcpf_m: np.ndarray) -> tuple[float, float]:
    """Planetocentric latitude and east longitude [rad] of a planet-fixed position."""
    x, y, z = r_pcpf_m
    return float(np.arctan2(z, np.hypot(x, y))), float(np.arctan2(y, x))


def surface_point(planet: Planet, lat_rad: float, lon_rad: float, altitude_m: float) -> np.ndarray:
    """Planet-fixed position of a point at the given planetocentric latitude, longitude, altitude."""
    r = planet.radius_m + altitude_m
    return r * np.array(
        [np.cos(lat_rad) * np.cos(lon_rad), np.cos(lat_rad) * np.sin(lon_rad), np.sin(lat_rad)]
    )
