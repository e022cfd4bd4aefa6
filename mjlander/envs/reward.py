"""The reward of `mjlander.envs`: shaping while flying, touchdown terms at the verdict.

Every step's reward is the sum of the terms below, each given in ``info["reward_terms"]`` (every
key at every step, 0 where it does not apply). ``W`` is `Weights` (defaults in brackets).

* ``shaping``: potential-based (Ng, Harada & Russell 1999), ``phi(s') - phi(s)`` with
  ``phi = -(d / distance_scale_m [100 m] + |v| / speed_scale_mps [10 m/s])``, ``d`` the distance
  of the centre of mass from the target point on the reference sphere and ``v`` its velocity
  relative to the ground (the true state, not the sensors'). Over an episode it sums to
  ``phi(end) - phi(start)``, so it changes no policy's ranking.
* ``propellant``: ``-propellant_per_mass0 [100] * dm / mass0_kg``, dm the propellant burnt in the
  step (main engine, throttled engines and side jets).
* at the verdict only:
  ``outcome``: ``W.outcome[outcome]`` (landed +100, hard_landing 0, tipped_over, crashed, timeout
  and error -100);
  ``touchdown_vertical``, ``touchdown_horizontal``, ``touchdown_tilt``: ``-touchdown_weight [10]``
  times the touchdown's vertical speed, horizontal speed and tilt, each over its ``[touchdown]``
  limit (``max_vertical_speed_mps``, ``max_horizontal_speed_mps``, ``max_tilt_deg``: 1 at the
  limit), from the report's ``touchdown.terms``;
  ``touchdown_distance``: ``-touchdown_weight * D / distance_scale_m``, D the great-circle distance
  from the first-contact point (``touchdown.latitude_deg``, ``longitude_deg``) to the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mjlander.plant.planets import surface_point
from mjlander.scenario.sites import Site, surface_error, unit_vector

@dataclass(frozen=True)
class Truth:
    """The true state at a tick, planet-fixed (what the reward reads; the packet may be noisy)."""

    t_s: float
    r_pcpf_m: np.ndarray  # centre of mass [m]
    v_pcpf_mps: np.ndarray  # centre-of-mass velocity relative to the ground [m/s]
    propellant_used_kg: float

    @classmethod
    def of(cls, physics) -> "Truth":
        return cls(float(physics.data.time), physics.position_pcpf_m(), physics.velocity_pcpf_mps(),
                   physics.propellant_used_kg())


TERMS = ("shaping", "propellant", "outcome", "touchdown_vertical", "touchdown_horizontal",
         "touchdown_tilt", "touchdown_distance")


def _outcomes() -> dict[str, float]:
    return {"landed": 100.0, "hard_landing": 0.0, "tipped_over": -100.0, "crashed": -100.0,
            "timeout": -100.0, "error": -100.0}


@dataclass(frozen=True)
class Weights:
    distance_scale_m: float = 100.0
    speed_scale_mps: float = 10.0
    propellant_per_mass0: float = 100.0
    touchdown_weight: float = 10.0
    outcome: dict[str, float] = field(default_factory=_outcomes)


class Reward:
    """The terms for one episode: a target, the vehicle's initial mass, the touchdown limits."""

    def __init__(self, planet, target_lat_deg: float, target_lon_deg: float, mass0_kg: float,
                 limits, weights: Weights = Weights()):
        self.planet, self.mass0_kg, self.limits, self.w = planet, mass0_kg, limits, weights
        self.site = Site("", planet.name, target_lat_deg, target_lon_deg)
        self.target_pcpf_m = surface_point(planet, math.radians(target_lat_deg),
                                           math.radians(target_lon_deg), 0.0)

    def potential(self, s: Truth) -> float:
        d = float(np.linalg.norm(s.r_pcpf_m - self.target_pcpf_m))
        v = float(np.linalg.norm(s.v_pcpf_mps))
        return -(d / self.w.distance_scale_m + v / self.w.speed_scale_mps)

    def step(self, before: Truth, after: Truth) -> dict[str, float]:
        terms = dict.fromkeys(TERMS, 0.0)
        terms["shaping"] = self.potential(after) - self.potential(before)
        burnt = after.propellant_used_kg - before.propellant_used_kg
        terms["propellant"] = -self.w.propellant_per_mass0 * burnt / self.mass0_kg
        return terms

    def final(self, before: Truth, after: Truth, report: dict) -> dict[str, float]:
        """The last step's terms: `step`'s and the verdict's."""
        terms = self.step(before, after)
        terms["outcome"] = self.w.outcome[report["outcome"]]
        td = report["touchdown"]
        if td is None or td["terms"] is None:
            return terms
        t, lim, k = td["terms"], self.limits, self.w.touchdown_weight
        terms["touchdown_vertical"] = -k * t["vertical_speed_mps"] / lim.max_vertical_speed_mps
        terms["touchdown_horizontal"] = -k * t["horizontal_speed_mps"] / lim.max_horizontal_speed_mps
        terms["touchdown_tilt"] = -k * t["tilt_deg"] / lim.max_tilt_deg
        terms["touchdown_distance"] = -k * self.distance_m(td) / self.w.distance_scale_m
        return terms

    def distance_m(self, touchdown: dict) -> float:
        """Great-circle distance from the first-contact point to the target [m]."""
        beneath = unit_vector(touchdown["latitude_deg"], touchdown["longitude_deg"])
        return surface_error(self.site, beneath, self.planet.radius_m)[0]
