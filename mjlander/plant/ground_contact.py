"""The lander against the ground: collision detection with the ground switched on and off, the
planet terrain's patch followed under the vehicle, and the contact scans. `GroundContact` is a
part of `mjlander.plant.physics.Physics` (its model, data, index and readouts); `near_ground` is
the reach test that the patch and the loop's stepping (`mjlander.sim.stepping`) both use."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjlander.plant.terrain import GROUND_GROUP


def near_ground(physics, reach_s: float, *clearances_m: float) -> list[bool]:
    """For each clearance: could a pad come within it of the ground in ``reach_s`` at the current
    speed?"""
    reach = reach_s * physics.speed_mps()
    above = physics.altitude_m() - physics.index.pad_depth_m - physics.ground.top_m
    lowest = None  # the pads' clearance, computed only when the cheap bound does not decide
    out = []
    for clearance in clearances_m:
        margin = clearance + reach
        if above >= margin:
            out.append(False)
            continue
        if lowest is None:
            lowest = physics.pad_clearance_m()
        out.append(lowest < margin)
    return out


class GroundContact:
    """The plant's ground (`mjlander.plant.terrain.Ground`, its patch) and its contacts with the
    lander, on `mjlander.plant.physics.Physics`'s model and data."""

    def _init_ground_contact(self) -> None:
        """The ground's collision bits as compiled, collision detection as compiled (on)."""
        m = self.model
        self._ground_bits = [(int(m.geom_contype[g]), int(m.geom_conaffinity[g]))
                             for g in self.index.ground_geoms]
        self._ground_contact: bool | None = None  # as compiled: on, collision detection on

    def set_ground_contact(self, enabled: bool) -> None:
        """Switch collision detection against the planet surface on or off. Far from the ground
        it finds nothing but still costs ~1.3 us a step (the planet sphere's bounding box holds
        the whole flight, and the broad phase runs over the lander's geoms regardless), so the
        loop switches it on only when the ground is within reach."""
        if enabled == self._ground_contact:
            return
        self._ground_contact = enabled
        for g, bits in zip(self.index.ground_geoms, self._ground_bits):
            self.model.geom_contype[g], self.model.geom_conaffinity[g] = bits if enabled else (0, 0)
        # when the lander's own geoms cannot collide with each other, without the ground there is
        # nothing to find: skip collision detection altogether (~1 us a step, measured)
        flag = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if enabled or self.index.self_collision:
            self.model.opt.disableflags &= ~flag
        else:
            self.model.opt.disableflags |= flag

    def follow_terrain(self, reach_s: float) -> bool:
        """Load the planet terrain's patch (`mjlander.plant.terrain.Patch`) under the vehicle once a pad
        could come within ``terrain.load_altitude_m`` of the ground in ``reach_s``, and again
        whenever the CoM's sub-point is more than a quarter of the patch from its centre and
        nothing touches the ground. True when it moved."""
        patch = self.patch
        if patch is None:
            return False
        com = self.position_pcpf_m()
        if patch.centre is None:
            if not near_ground(self, reach_s, self.config.terrain.load_altitude_m)[0]:
                return False
        elif (np.linalg.norm(com / np.linalg.norm(com) - patch.centre) * self.planet.radius_m
              <= 0.5 * patch.half_m or self._touches_ground()):
            return False
        if not patch.load(com):
            return False
        self.ground = dataclasses.replace(self.ground, top_m=patch.top_m)
        self._ground_bits = patch.contact_bits()
        if self._ground_contact is not False:  # collision detection on: the new bits now
            for g, bits in zip(self.index.ground_geoms, self._ground_bits):
                self.model.geom_contype[g], self.model.geom_conaffinity[g] = bits
        mujoco.mj_kinematics(self.model, self.data)
        return True

    def _touches_ground(self) -> bool:
        d, ground = self.data, self.index.ground_set
        return any(int(d.contact.geom1[i]) in ground or int(d.contact.geom2[i]) in ground
                   for i in range(d.ncon))

    def ground_normal_pcpf(self, point_pcpf_m: np.ndarray) -> np.ndarray:
        """Upward unit normal of the ground under a point: the slope's, else the local vertical."""
        if self.ground.normal_pcpf is not None:
            return self.ground.normal_pcpf
        return point_pcpf_m / np.linalg.norm(point_pcpf_m)

    def pad_ground_gaps_m(self) -> np.ndarray:
        """Distance [m] from each pad's lowest point to the ground along the ground normal (a ray
        from the pad centre; inf where the ray misses)."""
        groups = np.zeros(6, np.uint8)
        groups[GROUND_GROUP] = 1
        hit = np.array([-1], np.int32)
        out = np.empty(len(self.index.pad_geoms))
        for i, (g, p) in enumerate(zip(self.index.pad_geoms, self.pad_positions_pcpf_m())):
            dist = mujoco.mj_ray(self.model, self.data, p, -self.ground_normal_pcpf(p), groups, 1,
                                 self.model.geom_bodyid[g], hit)
            out[i] = dist - self.model.geom_size[g, 0] if dist >= 0 else np.inf
        return out

    def pad_clearance_m(self) -> float:
        """Lowest pad's height above the highest ground point (bottom of the pad sphere) [m]:
        a lower bound of the true clearance."""
        r = np.linalg.norm(self.pad_positions_pcpf_m(), axis=1)
        return float(r.min() - self.model.geom_size[self.index.pad_geoms[0], 0] - self.planet.radius_m
                     - self.ground.top_m)

    def rock_contacts(self) -> tuple[list[int], bool]:
        """Pads (their indices) and whether any other lander geom touch a rock now."""
        d, pads, rocks = self.data, self.index.pad_geoms, self.index.rock_geoms
        out, hull = [], False
        n = d.ncon if rocks else 0
        for g1, g2 in zip(d.contact.geom1[:n].tolist(), d.contact.geom2[:n].tolist()):
            other = g2 if g1 in rocks else g1 if g2 in rocks else -1
            if other in pads:
                out.append(pads.index(other))
            elif other >= 0:
                hull = True
        return out, hull

    def hull_contact(self) -> bool:
        """True if any lander geom other than a pad touches the ground."""
        d = self.data
        ix = self.index
        pads, ground = ix.pad_set, ix.ground_set
        n = d.ncon
        for g1, g2 in zip(d.contact.geom1[:n].tolist(), d.contact.geom2[:n].tolist()):
            other = g2 if g1 in ground else g1 if g2 in ground else -1
            if other >= 0 and other not in pads:
                return True
        return False

    def ground_contacts(self) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
        """Contacts between the lander and the ground now: (lander geom id, point [m], unit normal
        of the force on the lander, normal force [N]), planet-fixed."""
        m, d = self.model, self.data
        n = d.ncon
        if n == 0:
            return []
        ground = self.index.ground_set
        con = d.contact
        geom1, geom2, frame, pos = con.geom1[:n], con.geom2[:n], con.frame[:n], con.pos[:n]
        out, force = [], np.zeros(6)
        for i in range(n):
            g1, g2 = int(geom1[i]), int(geom2[i])
            if (g1 in ground) == (g2 in ground):
                continue
            mujoco.mj_contactForce(m, d, i, force)
            # the frame's normal points from geom1 to geom2: the force pushes geom2 along it
            sign = 1.0 if g1 in ground else -1.0
            out.append((g2 if g1 in ground else g1, pos[i].copy(), sign * frame[i, :3],
                        float(force[0])))
        return out
