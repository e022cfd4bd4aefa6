"""Sensor packets for flight software. Ideal for now: the true state at the control tick."""

from __future__ import annotations

from controllers.api import SensorPacket


def read(physics) -> SensorPacket:
    st = physics.state()
    return SensorPacket(
        t_s=st.t_s, r_pci_m=st.r_pci_m, v_pci_mps=st.v_pci_mps, q_pci_wxyz=st.q_pci_wxyz,
        omega_body_radps=st.omega_body_radps, mass_kg=st.mass_kg,
        pad_contact=tuple(bool(f > 0.0) for f in physics.pad_touch_forces()),
    )
