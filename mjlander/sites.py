"""Landing sites: the scenario's ``[target]`` (a named site from ``assets/planets/sites.toml`` or a
latitude and longitude) and the target error of a touchdown point.

The target error is the great-circle distance on the planet's reference sphere from the target to
the point beneath the touchdown, with its east and north components in the target's local
horizontal plane: the distance along the initial bearing from the target, d (sin a, cos a).
Pure numpy; the frames are the planet-fixed ones (`mjlander.planets`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache

import numpy as np

from mjlander_controllers import frames

from .paths import asset_path

SITES_FILE = ("planets", "sites.toml")


@dataclass(frozen=True)
class Site:
    name: str  # the table's key, or "" for a latitude and longitude given in the scenario
    planet: str
    latitude_deg: float  # planetocentric
    longitude_deg: float  # east
    description: str = ""

    def unit_pcpf(self) -> np.ndarray:
        """The site's direction from the planet's centre, planet-fixed."""
        return unit_vector(self.latitude_deg, self.longitude_deg)


def unit_vector(latitude_deg: float, longitude_deg: float) -> np.ndarray:
    """Planet-fixed direction of a planetocentric latitude and east longitude."""
    lat, lon = np.radians(latitude_deg), np.radians(longitude_deg)
    return np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])


@cache
def table() -> dict[str, Site]:
    """The shipped sites by name."""
    data = tomllib.loads(asset_path(*SITES_FILE).read_text(encoding="utf-8"))
    return {name: Site(name, row["planet"], float(row["latitude_deg"]), float(row["longitude_deg"]),
                       row.get("description", ""))
            for name, row in data.items()}


def report(site: Site) -> dict:
    """The run report's ``target`` entry."""
    return {"site": site.name or None, "latitude_deg": site.latitude_deg,
            "longitude_deg": site.longitude_deg}


def target_error(site: Site, r_pcpf_m, radius_m: float) -> tuple[float, float, float]:
    """(distance, east, north) [m] on the sphere of ``radius_m`` from the site to the point
    beneath ``r_pcpf_m``: the central angle times the radius, split along the initial bearing."""
    s = site.unit_pcpf()
    p = np.asarray(r_pcpf_m, float) / np.linalg.norm(r_pcpf_m)
    angle = float(np.arctan2(np.linalg.norm(np.cross(s, p)), s @ p))
    east, north, _ = frames.enu_basis(s)  # at a pole, east is +y (frames.enu_basis)
    toward = p - (s @ p) * s  # the great circle's initial direction from the site, unnormalised
    norm = float(np.linalg.norm(toward))
    if norm == 0.0:
        return 0.0, 0.0, 0.0
    d = radius_m * angle
    return d, d * float(east @ toward) / norm, d * float(north @ toward) / norm

