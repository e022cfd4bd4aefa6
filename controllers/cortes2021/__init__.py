"""Cortes-Martinez, Kumar & Rodriguez-Cortes (2021), Acta Astronautica 183: precise powered descent of
a lunar lander with a single double-gimballed, throttled thruster.

* `frames`: cylindrical coordinates, the local frame and the Euler angles of Eq. (1)
* `reference`: the desired trajectory of Table 2
* `surface`: the LQR-based sliding surface (Secs. 3.3.1-3.3.2, Eqs. 25-42)
* `observers`: I&I mass observer (Eqs. 15-19), super-twisting rate observer (Eqs. 20-21)
* `law`: the high-order sliding-mode law (Eqs. 43-50)
* `controller`: the plugin (`Cortes2021`), built-in name ``cortes2021``
"""

from .controller import Cortes2021

__all__ = ["Cortes2021"]
