"""Landing sites: the scenario's ``[target]`` (a named site from ``assets/planets/sites.toml`` or a
latitude and longitude, with an optional height of the aim point over the reference sphere) and the
target error of a touchdown.

The target error (`target_error`) is one record: the great-circle distance on the planet's reference
sphere from the site to the point beneath the CoM (``surface``), its east and north components in
the site's local horizontal plane (the distance along the initial bearing from the site,
d (sin a, cos a)), and the CoM less the aim point, planet-fixed (``pcpf``) and along the site's
vertical (``up``). Pure numpy; the frames are the planet-fixed ones (`mjlander.plant.planets`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache

import numpy as np

from mjlander_controllers import frames

from mjlander.paths import asset_path

SITES_FILE = ("planets", "sites.toml")


@dataclass(frozen=True)
class Site:
    name: str  # the table's key, or "" for a latitude and longitude given in the scenario
    planet: str
    latitude_deg: float  # planetocentric
    longitude_deg: float  # east
    description: str = ""
    height_m: float = 0.0  # the aim point over the reference sphere (e.g. the CoM's height on its pads)

    def unit_pcpf(self) -> np.ndarray:
        """The site's direction from the planet's centre, planet-fixed."""
        return unit_vector(self.latitude_deg, self.longitude_deg)

    def aim_point_pcpf_m(self, radius_m: float) -> np.ndarray:
        """The aim point, ``height_m`` over the site on the sphere of ``radius_m``, planet-fixed."""
        return (radius_m + self.height_m) * self.unit_pcpf()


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
            "longitude_deg": site.longitude_deg, "height_m": site.height_m}


def target_error(site: Site, com_pcpf_m, radius_m: float) -> dict:
    """The run report's ``touchdown.target_error_m`` for the CoM at ``com_pcpf_m`` [m]: the surface
    distance and its east, north parts (`surface_error`), the CoM less the aim point (``pcpf``) and
    its part along the site's vertical (``up``)."""
    d_m, east_m, north_m = surface_error(site, com_pcpf_m, radius_m)
    off = np.asarray(com_pcpf_m, float) - site.aim_point_pcpf_m(radius_m)
    return {"surface": d_m, "east": east_m, "north": north_m, "up": float(off @ site.unit_pcpf()),
            "pcpf": off.tolist()}


def surface_error(site: Site, r_pcpf_m, radius_m: float) -> tuple[float, float, float]:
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

