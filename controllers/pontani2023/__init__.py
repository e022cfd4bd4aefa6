"""Pontani, Celani & Carletta (2023), Acta Astronautica 212: two-phase explicit guidance,
quaternion-based reduced-attitude control and pulse-width-modulated side jets.

* `guidance_phase1`: locally-flat near-optimal guidance (Sec. 3, Appendix Eqs. 61-76)
* `guidance_phase2`: predictive bang-off-bang guidance (Sec. 4, Table 1)
* `attitude`: the reduced-attitude feedback law (Sec. 5, Eqs. 40-57)
* `pwm`: pulse-width modulation of the 12 side jets (Sec. 5.4, Eq. 58, Table 2)
* `controller`: the plugin (`Pontani2023`), built-in name ``pontani2023``
"""

from .controller import Pontani2023

__all__ = ["Pontani2023"]
