"""Touchdown from the footpads' touch sensors: per-pad first contact, vehicle snapshot, verdict.

Touchdown is the first pad contact. Each pad's velocity is that of the pad at its own first contact,
as seen by its touch sensor; the run settles a few seconds with the engines off, then the verdict is
drawn from the terms against the scenario's thresholds (`verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .scenario import Touchdown as Thresholds


@dataclass
class PadRecord:
    name: str
    first_contact_t_s: float | None = None
    velocity_surface_mps: dict | None = None  # vertical, east, north
    peak_normal_force_N: float = 0.0


@dataclass
class TouchdownMonitor:
    """Fed once per physics step near the ground; keeps the first-contact records."""

    pad_names: list[str]
    pads: list[PadRecord] = field(init=False)
    snapshot: dict | None = None
    hull_contact: bool = False

    def __post_init__(self) -> None:
        self.pads = [PadRecord(n) for n in self.pad_names]

    @property
    def touched(self) -> bool:
        return self.snapshot is not None

    def update(self, physics) -> bool:
        """Read the sensors at the current state; return True at the step of touchdown."""
        forces = physics.pad_touch_forces()
        self.hull_contact |= physics.hull_contact()
        new = [i for i, f in enumerate(forces) if f > 0.0 and self.pads[i].first_contact_t_s is None]
        t = float(physics.data.time)
        if new:
            vel = physics.pad_velocities()
            pos = physics.pad_positions()
            for i in new:
                e, n, u = physics.velocity_enu(pos[i], vel[i])
                self.pads[i].first_contact_t_s = t
                self.pads[i].velocity_surface_mps = {"vertical": float(u), "east": float(e),
                                                     "north": float(n)}
        for i, f in enumerate(forces):
            self.pads[i].peak_normal_force_N = max(self.pads[i].peak_normal_force_N, float(f))
        first = self.snapshot is None and (bool(new) or self.hull_contact)
        if first:
            self.snapshot = vehicle_snapshot(physics)
        return first


def vehicle_snapshot(physics) -> dict:
    """The vehicle's terms at touchdown (CoM velocity relative to the surface, tilt, rates, place)."""
    st = physics.state()
    r_f = physics.position_pcpf()
    e, n, u = physics.velocity_enu(r_f, physics.velocity_pcpf())
    lat, lon = physics.latlon_deg(r_f)
    return {
        "t_s": st.t_s,
        "mass_kg": st.mass_kg,
        "tilt_deg": physics.tilt_deg(),
        "com_velocity_surface_mps": {"vertical": float(u), "east": float(e), "north": float(n),
                                     "horizontal": float(np.hypot(e, n))},
        "omega_body_degps": np.degrees(st.omega_body_radps).tolist(),
        "latitude_deg": lat,
        "longitude_deg": lon,
        "target_error_m": None,
    }


def verdict(terms: dict, thresholds: Thresholds) -> tuple[str, str]:
    """Outcome and reason from the touchdown terms.

    ``terms``: vertical_speed_mps (>= 0, downward), horizontal_speed_mps, tilt_deg (at touchdown),
    final_tilt_deg (after settling), hull_contact (bool).
    """
    v, h = terms["vertical_speed_mps"], terms["horizontal_speed_mps"]
    if terms["hull_contact"]:
        return "crashed", "the hull touched the ground"
    if v > thresholds.crash_vertical_speed_mps:
        return "crashed", f"vertical speed {v:.2f} m/s > {thresholds.crash_vertical_speed_mps} m/s"
    if terms["final_tilt_deg"] > thresholds.tipped_tilt_deg:
        return "tipped_over", (f"tilt after settling {terms['final_tilt_deg']:.1f} deg > "
                               f"{thresholds.tipped_tilt_deg} deg")
    reasons = []
    if v > thresholds.max_vertical_speed_mps:
        reasons.append(f"vertical speed {v:.2f} m/s > {thresholds.max_vertical_speed_mps} m/s")
    if h > thresholds.max_horizontal_speed_mps:
        reasons.append(f"horizontal speed {h:.2f} m/s > {thresholds.max_horizontal_speed_mps} m/s")
    if terms["tilt_deg"] > thresholds.max_tilt_deg:
        reasons.append(f"tilt {terms['tilt_deg']:.1f} deg > {thresholds.max_tilt_deg} deg")
    if reasons:
        return "hard_landing", "; ".join(reasons)
    return "landed", (f"vertical {v:.2f} m/s, horizontal {h:.2f} m/s, tilt {terms['tilt_deg']:.1f} deg "
                      "within limits")


def terms_from(snapshot: dict, final_tilt_deg: float, hull_contact: bool) -> dict:
    vel = snapshot["com_velocity_surface_mps"]
    return {
        "vertical_speed_mps": max(0.0, -vel["vertical"]),
        "horizontal_speed_mps": vel["horizontal"],
        "tilt_deg": snapshot["tilt_deg"],
        "final_tilt_deg": final_tilt_deg,
        "hull_contact": hull_contact,
    }
