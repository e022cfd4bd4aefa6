"""Canuto, Molano-Jimenez, Perez-Montenegro, Malan & Martella (2013), J. Univ. Sci. Tech. China
43(1): planetary landing, modelling and control of the propulsion descent.

* `frames`: local and body frames, the {1,2,3} attitude and q, S, B_z (Eqs. 14-24)
* `dispatch`: the four-thruster assembly (Eq. 35) and the dispatching law (Theorem 1.3, Eq. 38)
* `emc`: horizontal Embedded Model Control (Eqs. 50-68) and our vertical controller
* `guidance`: the vertical and horizontal reference trajectories (ours)
* `controller`: the plugin (`Canuto2013`), built-in name ``canuto2013``
"""

from .controller import Canuto2013

__all__ = ["Canuto2013"]
