"""Touchdown from the footpads' touch sensors: per-pad records, vehicle terms, verdict.

Touchdown is the first pad contact. Each pad's velocity is that of the pad at its own first contact,
as its touch sensor sees it; the run then settles with the engines off while the monitor keeps the
peak normal force, the impulse and the strut stroke of every pad. `terms` turns the records into the
terms of the verdict, `verdict` draws it against the scenario's thresholds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from mjlander.scenario import sites
from mjlander.scenario import TouchdownLimits as Thresholds
from mjlander.scenario.sites import Site

OUTCOMES = ("landed", "hard_landing", "tipped_over", "crashed")
STROKE_MARGIN_M = 1e-3  # a strut within this of its end stop has bottomed out
ON_GROUND_GAP_M = 0.05  # a pad this close to the ground counts in the support polygon


@dataclass
class PadRecord:
    name: str
    first_contact_t_s: float | None = None
    velocity_surface_mps: dict | None = None  # vertical, east, north
    peak_normal_force_N: float = 0.0
    impulse_Ns: float = 0.0
    max_stroke_m: float = 0.0


@dataclass
class TouchdownMonitor:
    """Fed once per physics step near the ground; keeps the first-contact records."""

    pad_names: list[str]
    target: Site | None = None  # the scenario's [target], for target_error_m
    radius_m: float = 0.0  # the planet's reference sphere
    pads: list[PadRecord] = field(init=False)
    snapshot: dict | None = None
    hull_contact: bool = False
    rock_pads: set = field(default_factory=set)  # pads that have touched a rock
    hull_rock_contact: bool = False  # a lander geom other than a pad has touched a rock

    def __post_init__(self) -> None:
        self.pads = [PadRecord(n) for n in self.pad_names]

    @property
    def touched(self) -> bool:
        return self.snapshot is not None

    def update(self, physics) -> bool:
        """Read the sensors at the current state; return True at the step of touchdown."""
        forces = physics.pad_touch_forces_N().tolist()  # floats: a handful of pads, every step
        strokes = physics.strut_strokes_m().tolist()
        dt = physics.model.opt.timestep
        self.hull_contact |= physics.hull_contact()
        pads_on_rock, hull_on_rock = physics.rock_contacts()
        self.rock_pads.update(pads_on_rock)
        self.hull_rock_contact |= hull_on_rock
        new = [i for i, f in enumerate(forces) if f > 0.0 and self.pads[i].first_contact_t_s is None]
        t = float(physics.data.time)
        if new:
            vel = physics.pad_velocities_pcpf_mps()
            pos = physics.pad_positions_pcpf_m()
            for i in new:
                e, n, u = physics.velocity_enu_mps(pos[i], vel[i])
                self.pads[i].first_contact_t_s = t
                self.pads[i].velocity_surface_mps = {"vertical": float(u), "east": float(e),
                                                     "north": float(n)}
        for i, pad in enumerate(self.pads):
            pad.peak_normal_force_N = max(pad.peak_normal_force_N, forces[i])
            pad.impulse_Ns += forces[i] * dt
            if strokes:
                pad.max_stroke_m = max(pad.max_stroke_m, strokes[i])
        first = self.snapshot is None and (bool(new) or self.hull_contact)
        if first:
            self.snapshot = vehicle_snapshot(physics)
            self.snapshot["target_error_m"] = (
                None if self.target is None
                else sites.target_error(self.target, physics.position_pcpf_m(), self.radius_m))
        return first


def vehicle_snapshot(physics) -> dict:
    """The vehicle's terms at touchdown (CoM velocity relative to the surface, tilt, rates, place)."""
    st = physics.state()
    r_f = physics.position_pcpf_m()
    e, n, u = physics.velocity_enu_mps(r_f, physics.velocity_pcpf_mps())
    lat, lon = physics.latlon_deg(r_f)
    return {
        "t_s": st.t_s,
        "mass_kg": st.mass_kg,
        "tilt_deg": physics.tilt_deg(),
        "com_velocity_surface_mps": {"vertical": float(u), "east": float(e), "north": float(n),
                                     "horizontal": float(np.hypot(e, n))},
        "omega_body_degps": np.degrees(st.omega_body_radps).tolist(),
        "r_pci_m": st.r_pci_m.tolist(),  # the CoM and the attitude at touchdown (pci)
        "q_pci_wxyz": st.q_pci_wxyz.tolist(),
        "latitude_deg": lat,
        "longitude_deg": lon,
    }


def support_margin(physics) -> float | None:
    """Signed distance [m] from the CoM's ground projection to the edge of the polygon spanned by
    the pads on the ground (touching, or within `ON_GROUND_GAP_M`: a vehicle rocking on two pads
    is still supported by the other two), positive inside; None with fewer than three such pads."""
    touching = ((physics.pad_touch_forces_N() > 0.0)
                | (physics.pad_ground_gaps_m() < ON_GROUND_GAP_M))
    if touching.sum() < 3:
        return None
    pads = physics.pad_positions_pcpf_m()[touching]
    com = physics.com_position_pcpf_m()
    normal = physics.ground_normal_pcpf(com)
    # project onto the plane through the contact points, normal to the local ground normal
    basis = np.linalg.svd(np.eye(3) - np.outer(normal, normal))[0][:, :2]
    pts, c = pads @ basis, com @ basis
    hull = _convex_hull(pts)
    margins = []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        edge = b - a
        inward = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)  # hull is counter-clockwise
        margins.append(float((c - a) @ inward))
    return min(margins)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (monotone chain)."""
    pts = sorted(map(tuple, points))

    def turn(o, a, b):  # z of (a - o) x (b - o)
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def terms(monitor: TouchdownMonitor, physics) -> dict:
    """Everything the verdict reads, at touchdown and after settling."""
    snap = monitor.snapshot
    vel = snap["com_velocity_surface_mps"]
    pad_down = [-p.velocity_surface_mps["vertical"] for p in monitor.pads if p.velocity_surface_mps]
    strokes = [p.max_stroke_m for p in monitor.pads]
    return {
        "vertical_speed_mps": max(0.0, -vel["vertical"]),
        "horizontal_speed_mps": vel["horizontal"],
        "tilt_deg": snap["tilt_deg"],
        "angular_rate_degps": float(np.linalg.norm(snap["omega_body_degps"])),
        "max_pad_vertical_speed_mps": max(pad_down) if pad_down else 0.0,
        "max_stroke_m": max(strokes) if strokes else 0.0,
        "stroke_limit_m": physics.strut_limit_m(),
        "final_tilt_deg": physics.tilt_deg(),
        "support_margin_m": support_margin(physics),
        "hull_contact": monitor.hull_contact,
        "hull_rock_contact": monitor.hull_rock_contact,
    }


def verdict(t: dict, limits: Thresholds) -> tuple[str, str]:
    """Outcome and reason from the terms, first match wins: crashed (impact speed), tipped_over,
    crashed (hull on the ground while upright), hard_landing, landed. A vehicle that tips over
    always ends on its hull, so the hull test comes after the tip-over tests."""
    if t["vertical_speed_mps"] > limits.crash_vertical_speed_mps:
        return "crashed", (f"vertical speed {t['vertical_speed_mps']:.2f} m/s > "
                           f"{limits.crash_vertical_speed_mps} m/s")
    if t["final_tilt_deg"] > limits.tipped_tilt_deg:
        return "tipped_over", (f"tilt after settling {t['final_tilt_deg']:.1f} deg > "
                               f"{limits.tipped_tilt_deg} deg")
    if t["support_margin_m"] is None or t["support_margin_m"] < 0.0:
        return "tipped_over", ("the centre of mass is outside the pads' support polygon"
                               if t["support_margin_m"] is not None
                               else "fewer than three pads on the ground after settling")
    if t["hull_contact"]:
        return "crashed", ("the hull touched a rock" if t.get("hull_rock_contact")
                           else "the hull touched the ground")
    reasons = []
    if t["vertical_speed_mps"] > limits.max_vertical_speed_mps:
        reasons.append(f"vertical speed {t['vertical_speed_mps']:.2f} m/s > "
                       f"{limits.max_vertical_speed_mps} m/s")
    if t["horizontal_speed_mps"] > limits.max_horizontal_speed_mps:
        reasons.append(f"horizontal speed {t['horizontal_speed_mps']:.2f} m/s > "
                       f"{limits.max_horizontal_speed_mps} m/s")
    if t["tilt_deg"] > limits.max_tilt_deg:
        reasons.append(f"tilt {t['tilt_deg']:.1f} deg > {limits.max_tilt_deg} deg")
    if t["stroke_limit_m"] > 0.0 and t["max_stroke_m"] >= t["stroke_limit_m"] - STROKE_MARGIN_M:
        reasons.append(f"a strut bottomed out ({t['max_stroke_m']:.3f} m of {t['stroke_limit_m']:.3f} m)")
    if reasons:
        return "hard_landing", "; ".join(reasons)
    return "landed", (f"vertical {t['vertical_speed_mps']:.2f} m/s, horizontal "
                      f"{t['horizontal_speed_mps']:.2f} m/s, tilt {t['tilt_deg']:.1f} deg within limits")


def report(monitor: TouchdownMonitor, term_values: dict | None, limits: Thresholds,
           rocks: bool = False) -> dict | None:
    """The report's ``touchdown`` entry: the snapshot (with the target error, null without a
    target), per-pad records, the rocks touched (null on ground without rocks), terms and
    thresholds."""
    if monitor.snapshot is None:
        return None
    out = dict(monitor.snapshot)
    out["pads"] = [dataclasses.asdict(p) for p in monitor.pads]
    out["hull_contact"] = monitor.hull_contact
    out["rock_contact"] = None if not rocks else {
        "pads": [monitor.pads[i].name for i in sorted(monitor.rock_pads)],
        "hull": monitor.hull_rock_contact}
    out["terms"] = term_values
    out["thresholds"] = dataclasses.asdict(limits)
    return out

